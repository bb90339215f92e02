"""A read-only observer of a running session: every sample decoded, or whole ticks in order,
as flat numpy-friendly records.

The observer subscribes to ``floe/<s>/**`` and to the session's liveliness tokens; it publishes
nothing and declares no token, so the run does not wait for it and cannot be disturbed by it
(it sees the ticks from the moment its subscription reaches the publishers). Zenoh callbacks only
queue; decoding happens in the iterating thread.

Usage::

    from floe.bus import BusOptions
    from floe.observer import Observer, to_columns

    with Observer(BusOptions(session="demo", connect=["tcp/127.0.0.1:7447"])) as obs:
        rows = []
        for tick in obs.ticks():
            truth = tick["plant/truth"]
            rows.append(tick.flat())          # {"tick": …, "plant_truth_eta_0": …, …}
        print(obs.end)                        # "finished: last tick reached", "failed: …", …
    cols = to_columns(rows)                   # {name: numpy array}; pandas.DataFrame(cols)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator

import numpy as np

from floe import codec
from floe.bus import BusOptions, EventQueue, open_session
from floe.lockstep import BATCH_TOPIC, CLOCK, SAMPLE, Presence, split_key
from floe.roster import Roster, mission_roster

__all__ = ["Observer", "Record", "Tick", "flatten", "to_columns"]


def flatten(value: Any, prefix: str = "", type_name: str | None = None) -> dict[str, Any]:
    """A sample as flat scalar columns: nested fields joined with ``_``, fixed arrays expanded
    with an index suffix (``eta_0`` … ``eta_5``), enums as their variant name, a missing option
    as NaN (numbers) / "" (text) in every column it would have, and variable-length sequences as
    their length (``collisions_len``). The columns of a type are the same whatever the value."""
    name = type_name or getattr(value, "__floe_type__", None)
    if name is None:
        raise TypeError(f"{type(value).__name__} is not a schema type")
    out: dict[str, Any] = {}
    _flat(value, ("named", name), prefix, out)
    return out


def _flat(v: Any, ref: tuple, p: str, out: dict) -> None:
    k = ref[0]
    if k == "prim":
        if v is None:
            out[p] = "" if ref[1] == "string" else math.nan
        else:
            out[p] = v
    elif k == "array":
        for i in range(ref[1]):
            _flat(None if v is None else v[i], ref[2], f"{p}_{i}" if p else str(i), out)
    elif k == "vec":
        out[f"{p}_len"] = math.nan if v is None else len(v)
    elif k == "option":
        _flat(v, ref[1], p, out)
    elif codec.is_enum(ref[1]):
        out[p] = "" if v is None else v.wire_name
    else:
        for fname, fref, _ in codec.fields(ref[1]):
            _flat(None if v is None else getattr(v, fname), fref, f"{p}_{fname}" if p else fname, out)


def to_columns(rows: Iterable[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Flat records as numpy columns (float64 for numbers and bools, str for text; a column a
    row lacks is NaN / "" there)."""
    rows = list(rows)
    names: dict[str, None] = {}
    for r in rows:
        for n in r:
            names.setdefault(n, None)
    cols = {}
    for n in names:
        vals = [r.get(n) for r in rows]
        if any(isinstance(x, str) for x in vals):
            cols[n] = np.array(["" if x is None else str(x) for x in vals], dtype=str)
        else:
            cols[n] = np.array([math.nan if x is None else float(x) for x in vals], dtype=np.float64)
    return cols


@dataclass
class Record:
    """One sample as observed."""

    tick: int
    sim_time_ns: int
    sender: str
    topic: str
    flags: int
    #: The decoded sample (None when the topic has no schema type).
    value: Any
    payload: bytes

    @property
    def key(self) -> str:
        return f"{self.sender}/{self.topic}"

    @property
    def sim_time_s(self) -> float:
        return self.sim_time_ns * 1e-9

    def flat(self) -> dict[str, Any]:
        """``tick``, ``t_s``, ``sender``, ``topic`` and the sample's flat columns."""
        row = {"tick": self.tick, "t_s": self.sim_time_s, "sender": self.sender, "topic": self.topic}
        if self.value is not None:
            row.update(flatten(self.value))
        return row


@dataclass
class Tick:
    """Every sample of one complete tick, by ``sender/topic``."""

    tick: int
    sim_time_ns: int
    samples: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        return self.samples[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self.samples.get(key, default)

    @property
    def sim_time_s(self) -> float:
        return self.sim_time_ns * 1e-9

    def flat(self) -> dict[str, Any]:
        """``tick``, ``t_s`` and the flat columns of every sample, prefixed ``<sender>_<topic>_``."""
        row: dict[str, Any] = {"tick": self.tick, "t_s": self.sim_time_s}
        for key, value in self.samples.items():
            if value is not None:
                row.update(flatten(value, key.replace("/", "_")))
        return row


class Observer:
    """Watches one session. Use as a context manager, then iterate :meth:`records` or
    :meth:`ticks`; :attr:`end` says why the iteration stopped."""

    def __init__(self, options: BusOptions, roster: Roster | None = None):
        self.options = options
        self.roster = roster or mission_roster()
        self.session_id = options.session
        self.events = EventQueue()
        self.presence = Presence()
        #: Why the iteration ended: ``finished: <reason>``, ``failed: <reason>``, ``clock lost``,
        #: ``idle``; None while running.
        self.end: str | None = None
        #: Samples that were not usable (foreign session, mismatched key, undecodable).
        self.rejected = 0
        #: Ticks that could not be completed (joined late, or samples lost).
        self.missed_ticks = 0
        self.final_tick: int | None = None
        self._session: Any = None
        self._declared: list[Any] = []
        self._stash: list[tuple] = []  # samples queued while waiting for the clock

    def __enter__(self) -> "Observer":
        self.open()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def open(self) -> None:
        s = open_session(self.options)
        self._session = s
        self._declared.append(s.declare_subscriber(f"floe/{self.session_id}/**", self.events.sample_callback()))
        self._declared.append(
            s.liveliness().declare_subscriber(f"floe/{self.session_id}/**", self.events.token_callback(), history=True)
        )

    def close(self) -> None:
        for d in reversed(self._declared):
            try:
                d.undeclare()
            except Exception:  # already gone with the session
                pass
        self._declared.clear()
        if self._session is not None:
            self._session.close()
            self._session = None

    def wait_for_clock(self, timeout_s: float | None = None) -> bool:
        """Waits until the clock's ``alive`` token is seen (at most `timeout_s`, default the join
        timeout); samples that arrive meanwhile are kept for the iteration."""
        deadline = time.monotonic() + (self.options.join_timeout_s if timeout_s is None else timeout_s)
        while CLOCK not in self.presence.alive:
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            ev = self.events.get(min(left, 0.2))
            if ev is None:
                continue
            if ev[0] == SAMPLE:
                self._stash.append(ev)
            else:
                self.presence.apply(self.session_id, ev[1], ev[2])
        return True

    def records(self, idle_timeout_s: float | None = None) -> Iterator[Record]:
        """Every sample of the session as it arrives (the clock's included: grants decoded as
        StepGrant on ``clock/step``, and, when the run has observers such as the recorder, its
        TickJournal on ``clock/ticks``: every complete tick again, in batches, the last one
        with the end grant), until the clock finishes, fails or disappears, or nothing arrives for
        `idle_timeout_s` (default join timeout + 4 × tick timeout)."""
        o = self.options
        idle = o.join_timeout_s + 4 * o.tick_timeout_s if idle_timeout_s is None else idle_timeout_s
        stash, self._stash = self._stash, []
        last = time.monotonic()
        finish_at: float | None = None
        while True:
            if stash:
                ev = stash.pop(0)
            else:
                wait = 0.2 if finish_at is None else max(0.0, finish_at - time.monotonic())
                ev = self.events.get(wait)
            now = time.monotonic()
            if ev is None:
                if finish_at is not None and now >= finish_at:
                    return
                if now - last > idle:
                    self.end = "idle"
                    return
                continue
            last = now
            if ev[0] != SAMPLE:
                gone = self.presence.apply(self.session_id, ev[1], ev[2])
                if gone == CLOCK and self.end is None:
                    self.end = "clock lost"
                    return
                continue
            rec = self._record(ev[1], ev[2])
            if rec is None:
                continue
            if rec.sender == CLOCK and rec.topic == "step" and rec.value is not None:
                state = rec.value.state.wire_name
                if state == "Failed":
                    self.end = f"failed: {rec.value.reason}"
                    yield rec
                    return
                if state == "Finished" and finish_at is None:
                    self.end = f"finished: {rec.value.reason}"
                    self.final_tick = rec.value.through_tick
                    # Samples of the last ticks may still be in flight: drain briefly.
                    finish_at = now + 0.5
            yield rec

    def _record(self, key: str, data: bytes) -> Record | None:
        parts = split_key(key, self.session_id)
        if parts is None:
            self.rejected += 1
            return None
        sender, topic = parts
        if topic == BATCH_TOPIC and sender != CLOCK:
            return None  # a mesh member's batch for the clock: its samples came here already
        try:
            env = codec.decode_envelope(data)
        except codec.CodecError:
            self.rejected += 1
            return None
        if env.session != self.session_id or env.sender != sender or env.topic != topic:
            self.rejected += 1
            return None
        info = codec.sample_for(sender, topic)
        value = None
        if info is not None:
            try:
                value = codec.decode(info.name, env.payload)
            except codec.CodecError:
                self.rejected += 1
                return None
        return Record(env.tick, env.sim_time_ns, sender, topic, env.flags, value, env.payload)

    def ticks(self, idle_timeout_s: float | None = None, max_gap: int = 64) -> Iterator[Tick]:
        """Complete ticks in order (every output the roster expects for the tick). Ticks before
        the first complete one (the observer joined late) are skipped and counted in
        :attr:`missed_ticks`, as is a tick still incomplete when `max_gap` later ticks have
        samples (a lost sample: the clock would have failed the run)."""
        pending: dict[int, Tick] = {}
        next_tick: int | None = None
        for rec in self.records(idle_timeout_s):
            if rec.sender == CLOCK:
                continue
            if next_tick is not None and rec.tick < next_tick:
                continue
            t = pending.setdefault(rec.tick, Tick(rec.tick, rec.sim_time_ns))
            t.samples[rec.key] = rec.value
            if next_tick is None:
                done = [k for k, v in pending.items() if self._complete(v)]
                if not done:
                    continue
                next_tick = min(done)
                self.missed_ticks += next_tick  # ticks 0 … k−1 passed before we could see them
                for old in [j for j in pending if j < next_tick]:
                    del pending[old]
            while pending:
                head = pending.get(next_tick)
                if head is not None and self._complete(head):
                    yield pending.pop(next_tick)
                    if self.final_tick is not None and next_tick >= self.final_tick:
                        return
                    next_tick += 1
                elif max(pending) - next_tick > max_gap:
                    pending.pop(next_tick, None)
                    self.missed_ticks += 1
                    next_tick += 1
                else:
                    break

    def _complete(self, t: Tick) -> bool:
        return all(f"{s}/{p}" in t.samples for s, p in self.roster.expected_outputs(t.tick))
