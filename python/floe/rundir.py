"""Reading a run directory written by ``floe run`` (README "What a run produces"):

* ``report.json`` — outcome, digest, error, mission metrics (a dict);
* ``timeseries.csv`` — one row per tick, as numpy columns (numbers as float64 with NaN for
  empty cells, ``tick`` as int64, the text columns ``controller_mode``, ``mpc_status`` and
  ``phase`` as str arrays): ``pandas.DataFrame(run.timeseries)`` makes a frame of it;
* ``events.jsonl`` — one dict per event (``tick, t_s, source, kind, severity, message,
  position_ned_m, values``);
* ``bus.log`` — every sample: the magic ``FLOEBUS1``, then per sample ``tick`` (u64 LE), key,
  Zenoh encoding and payload, each as a u64 LE length and bytes; :meth:`Run.bus_log` iterates it
  and :meth:`Run.samples` decodes one topic.

Usage::

    from floe.rundir import load_run
    run = load_run("runs/uhi-general-42-1a2b3c4d")
    print(run.outcome, run.digest)
    depth = run.timeseries["depth_m"]
    for tick, cmd in run.samples("controller/command"):
        ...
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from floe import codec

__all__ = ["Run", "BusLogEntry", "load_run", "read_bus_log", "read_timeseries", "read_events", "BUS_LOG_MAGIC"]

#: The first eight bytes of a bus log.
BUS_LOG_MAGIC = b"FLOEBUS1"

#: Columns of timeseries.csv that hold text.
TEXT_COLUMNS = ("controller_mode", "mpc_status", "phase")


@dataclass(frozen=True)
class BusLogEntry:
    """One sample of a complete tick as the clock recorded it."""

    tick: int
    #: ``sender/topic``, e.g. ``controller/command``.
    key: str
    #: Zenoh encoding (``application/octet-stream;floe.ControlOutput.v1``), or the type name
    #: in an in-process run.
    encoding: str
    #: The encoded sample (the envelope's payload).
    payload: bytes

    @property
    def sender(self) -> str:
        return self.key.split("/", 1)[0]

    @property
    def topic(self) -> str:
        return self.key.split("/", 1)[1]

    @property
    def type_name(self) -> str | None:
        info = codec.sample_for(self.sender, self.topic)
        return info.name if info else None

    def decode(self) -> Any:
        """The sample as its schema type."""
        t = self.type_name
        if t is None:
            raise ValueError(f"bus log tick {self.tick}: no schema type for `{self.key}`")
        return codec.decode(t, self.payload)


def read_bus_log(path: str | Path) -> Iterator[BusLogEntry]:
    """Iterates a bus log; a truncated last record (a run killed mid-write) ends the iteration
    with a ValueError naming the byte offset."""
    p = Path(path)
    with p.open("rb") as f:
        magic = f.read(8)
        if magic != BUS_LOG_MAGIC:
            raise ValueError(f"{p}: not a floe bus log (starts with {magic!r}, expected {BUS_LOG_MAGIC!r})")
        offset = 8
        while True:
            head = f.read(8)
            if not head:
                return
            if len(head) < 8:
                raise ValueError(f"{p}: truncated record at byte {offset}")
            tick = int.from_bytes(head, "little")
            parts = []
            pos = offset + 8
            for _ in range(3):
                n_raw = f.read(8)
                if len(n_raw) < 8:
                    raise ValueError(f"{p}: truncated record at byte {offset}")
                n = int.from_bytes(n_raw, "little")
                data = f.read(n)
                if len(data) < n:
                    raise ValueError(f"{p}: truncated record at byte {offset}")
                parts.append(data)
                pos += 8 + n
            offset = pos
            yield BusLogEntry(tick, parts[0].decode("utf-8"), parts[1].decode("utf-8"), parts[2])


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    """timeseries.csv as numpy columns (empty numeric cells are NaN)."""
    p = Path(path)
    with p.open(newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ValueError(f"{p}: empty (no header)") from None
        rows = list(reader)
    cols: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        cells = [r[j] if j < len(r) else "" for r in rows]
        if name in TEXT_COLUMNS:
            cols[name] = np.array(cells, dtype=str)
        elif name in ("tick", "active_waypoint"):
            cols[name] = np.array([int(c) if c else -1 for c in cells], dtype=np.int64)
        else:
            cols[name] = np.array([float(c) if c else math.nan for c in cells], dtype=np.float64)
    return cols


def read_events(path: str | Path) -> list[dict[str, Any]]:
    p = Path(path)
    out = []
    with p.open() as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if line:
                try:
                    out.append(json.loads(line))
                except json.JSONDecodeError as e:
                    raise ValueError(f"{p}:{n}: {e}") from None
    return out


@dataclass
class Run:
    """A run directory, loaded."""

    path: Path
    report: dict[str, Any]
    timeseries: dict[str, np.ndarray]
    events: list[dict[str, Any]]

    @property
    def outcome(self) -> str:
        return self.report.get("outcome", "")

    @property
    def digest(self) -> str:
        return self.report.get("digest", "")

    @property
    def error(self) -> str | None:
        return self.report.get("error")

    @property
    def ticks(self) -> int:
        return int(self.report.get("ticks", 0))

    def bus_log(self) -> Iterator[BusLogEntry]:
        return read_bus_log(self.path / "bus.log")

    def samples(self, key: str) -> Iterator[tuple[int, Any]]:
        """(tick, decoded sample) of one ``sender/topic`` from the bus log, in tick order."""
        for e in self.bus_log():
            if e.key == key:
                yield e.tick, e.decode()


def load_run(path: str | Path) -> Run:
    """Loads report.json, timeseries.csv and events.jsonl of a run directory (the bus log is
    read lazily)."""
    p = Path(path)
    if not p.is_dir():
        raise FileNotFoundError(f"{p}: not a run directory")
    report = json.loads((p / "report.json").read_text())
    return Run(p, report, read_timeseries(p / "timeseries.csv"), read_events(p / "events.jsonl"))
