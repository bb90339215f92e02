"""Reaching floe's bus over Zenoh: session options and the command-line arguments ``floe run``
appends to a participant command (``--name NAME --scenario FILE --session S --join-timeout X
--tick-timeout Y --connect EP --listen EP``, see ``services/floe/src/run.rs``; a local run's
endpoints are Unix sockets, ``unixsock-stream/<dir>/<name>.sock``, with ``--loopback tcp``
there is no ``--listen`` and the participant listens on an ephemeral TCP port).

A session opens as the Rust side opens it (``open_session`` in ``services/bus/src/zenoh_bus.rs``):
peer mode on the loopback with multicast scouting off and gossip on, unless a standard Zenoh
JSON5 config file says otherwise. In a local run's mesh (``--mesh``, the default ``floe run``
over Unix sockets) gossip is off, ``--connect`` names the clock and every process started
before this one, and the links use Zenoh's low-latency transport (QoS off, no fragmentation:
a sample may be at most :data:`MESH_MAX_SAMPLE_BYTES`). Zenoh callbacks only put events on a
queue.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import queue
import threading
from dataclasses import dataclass, field
from typing import Any

import zenoh

from floe.errors import ZenohError
from floe.lockstep import SAMPLE, TOKEN

__all__ = [
    "BusOptions",
    "open_session",
    "participant_arguments",
    "options_from_args",
    "EventQueue",
    "MESH_MAX_SAMPLE_BYTES",
    "mesh_too_large",
    "ZENOH_RUNTIME_LAYOUT",
]

#: The largest sample (its whole envelope) a participant may publish in a mesh
#: (``MESH_MAX_SAMPLE_BYTES`` in ``services/bus/src/zenoh_bus.rs``; a test compares the two).
MESH_MAX_SAMPLE_BYTES: int = 60_000

#: How much longer than the join timeout a participant waits for the others
#: (``PARTICIPANT_JOIN_GRACE`` in ``services/bus/src/zenoh_bus.rs``; a test compares the two):
#: the clock, whose wait starts once every process is started, reports who is missing.
PARTICIPANT_JOIN_GRACE_S: float = 2.0


def mesh_too_large(topic: str, size: int) -> str:
    """Why a sample cannot go on a mesh, worded as ``mesh_too_large`` in ``zenoh_bus.rs``."""
    from floe.codec import MAX_SAMPLE_BYTES

    return (
        f"its `{topic}` sample is {size} bytes, over the {MESH_MAX_SAMPLE_BYTES} bytes a local "
        f"run's low-latency links carry (run with --loopback unix-batched or tcp for samples up "
        f"to {MAX_SAMPLE_BYTES} bytes)"
    )


@dataclass
class BusOptions:
    """How a process reaches the bus (``BusOptions`` in ``zenoh_bus.rs``)."""

    #: Session id: the second key segment; isolates concurrent runs.
    session: str
    #: Endpoints to connect to (normally the clock's, given by ``floe run``).
    connect: list[str] = field(default_factory=list)
    #: Endpoints to listen on (default: the loopback, an ephemeral port).
    listen: list[str] = field(default_factory=list)
    #: A standard Zenoh JSON5 config file; `listen`/`connect` then apply only when non-empty.
    zenoh_config: str | None = None
    #: Bound on the wait for every member before tick 0 [s].
    join_timeout_s: float = 15.0
    #: Bound on the wait for one tick [s] (the clock enforces it; participants use it to bound
    #: their idle wait).
    tick_timeout_s: float = 3.0
    #: First retry period [ms] of a connection that is not up yet (Zenoh's default is 1000 ms,
    #: doubling to 4000 ms); None keeps the default. An observer started before the run sets it
    #: low so that it is connected before tick 0.
    connect_retry_ms: int | None = None
    #: Part of a local run's explicit mesh (``BusOptions::mesh`` in ``zenoh_bus.rs``): gossip
    #: off, Zenoh's low-latency transport, a 20 ms connect retry. Ignored with `zenoh_config`.
    mesh: bool = False


#: How a process of a local run's mesh lays out Zenoh's runtimes (``ZENOH_RUNTIME_LAYOUT`` in
#: ``services/bus/src/zenoh_bus.rs``, where the reasons are; a test compares the two): the RX,
#: TX, accept and network runtimes handed over to the application runtime, one runtime on two
#: worker threads for all of them, which saves the wake-ups between Zenoh's own threads on
#: every sample (with one worker a process could hang at start-up: the second one turns the
#: I/O driver while the first waits on Zenoh's routing lock). Only for a
#: mesh session (its low-latency links write from the publishing thread); a ``ZENOH_RUNTIME``
#: already in the environment wins, and ``ZENOH_RUNTIME='()'`` restores Zenoh's defaults.
#: Zenoh reads the variable once, when the process opens its first session: a program that
#: opened a session of its own before keeps the layout that one had.
ZENOH_RUNTIME_LAYOUT: str = (
    "(rx: (handover: app), acc: (handover: app), tx: (handover: app), net: (handover: app), "
    "app: (worker_threads: 2))"
)


def open_session(opts: BusOptions) -> zenoh.Session:
    """Opens a Zenoh session as the Rust participants do (a mesh session with
    :data:`ZENOH_RUNTIME_LAYOUT` unless ``ZENOH_RUNTIME`` is set)."""
    if opts.mesh and not opts.zenoh_config:
        os.environ.setdefault("ZENOH_RUNTIME", ZENOH_RUNTIME_LAYOUT)
    try:
        if opts.zenoh_config:
            config = zenoh.Config.from_file(opts.zenoh_config)
            if opts.listen:
                config.insert_json5("listen/endpoints", json.dumps(list(opts.listen)))
        else:
            config = zenoh.Config()
            config.insert_json5("mode", json.dumps("peer"))
            config.insert_json5("scouting/multicast/enabled", "false")
            config.insert_json5("scouting/gossip/enabled", "false" if opts.mesh else "true")
            if opts.mesh:
                config.insert_json5("transport/unicast/lowlatency", "true")
                config.insert_json5("transport/unicast/qos/enabled", "false")
            listen = list(opts.listen) or ["tcp/127.0.0.1:0"]
            config.insert_json5("listen/endpoints", json.dumps(listen))
        if opts.connect:
            config.insert_json5("connect/endpoints", json.dumps(list(opts.connect)))
        retry_ms = opts.connect_retry_ms
        if retry_ms is None and opts.mesh and not opts.zenoh_config:
            retry_ms = 20  # a socket of the mesh not bound yet (as the Rust side)
        if retry_ms is not None:
            init = int(retry_ms)
            retry = {"period_init_ms": init, "period_max_ms": max(init, 500), "period_increase_factor": 2}
            config.insert_json5("connect/retry", json.dumps(retry))
        return zenoh.open(config)
    except zenoh.ZError as e:
        raise ZenohError(str(e)) from None


def _keep_thread_state() -> None:
    """Keeps the Python thread state of the calling (Zenoh) thread for the life of the process.

    A callback that runs on one of Zenoh's own threads enters Python through
    ``PyGILState_Ensure``, which creates a thread state when the thread has none, and
    ``PyGILState_Release`` then deletes it again: every sample paid for a new thread state and
    its frame stack, a 16 KiB ``mmap`` and ``munmap`` (the ``munmap`` flushes the TLB of every
    core the process runs on, an inter-processor interrupt on a virtual machine). One
    ``PyGILState_Ensure`` that is never released keeps the state: later callbacks find it and
    only take and drop the GIL."""
    ident = threading.get_ident()
    if ident not in _KEPT_THREADS:
        _KEPT_THREADS.add(ident)
        ctypes.pythonapi.PyGILState_Ensure()


#: The Zenoh threads whose thread state :func:`_keep_thread_state` keeps.
_KEPT_THREADS: set[int] = set()


def _direct(fn: Any) -> Any:
    """Runs a (queue-only) callback on Zenoh's receiving thread rather than through zenoh-python's
    default extra Python thread (`indirect=True`), saving one thread hand-off per sample; the
    callback does nothing but copy and enqueue, so it holds that thread only for that."""
    try:
        return zenoh.handlers.Callback(fn, indirect=False)
    except (AttributeError, TypeError):  # a zenoh-python without the (unstable) option
        return fn


class EventQueue:
    """The one queue every Zenoh callback of a process feeds: the callbacks copy the key and
    payload (or token state) and return; all protocol work happens on the owning thread."""

    def __init__(self) -> None:
        self.q: queue.SimpleQueue = queue.SimpleQueue()

    def sample_callback(self) -> Any:
        put = self.q.put
        keep = _keep_thread_state

        def on_sample(s: Any) -> None:
            keep()
            put((SAMPLE, str(s.key_expr), s.payload.to_bytes()))

        return _direct(on_sample)

    def token_callback(self) -> Any:
        put = self.q.put
        keep = _keep_thread_state
        kind_put = zenoh.SampleKind.PUT

        def on_token(s: Any) -> None:
            keep()
            put((TOKEN, str(s.key_expr), s.kind == kind_put))

        return _direct(on_token)

    def get(self, timeout_s: float) -> tuple | None:
        try:
            return self.q.get(timeout=max(timeout_s, 0.0))
        except queue.Empty:
            return None

    def get_nowait(self) -> tuple | None:
        try:
            return self.q.get_nowait()
        except queue.Empty:
            return None


def participant_arguments(description: str | None = None) -> argparse.ArgumentParser:
    """The arguments ``floe run`` passes to a participant command (and a few more for running one
    by hand: ``--listen``, ``--zenoh-config``, ``--seed``)."""
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--name", required=True, help="participant name in the roster (e.g. controller)")
    p.add_argument("--scenario", required=True, help="the scenario file (TOML)")
    p.add_argument("--session", required=True, help="session id (second key segment)")
    p.add_argument("--join-timeout", type=float, default=15.0, help="join timeout [s]")
    p.add_argument("--tick-timeout", type=float, default=3.0, help="tick timeout [s]")
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint to connect to")
    p.add_argument("--listen", action="append", default=[], help="Zenoh endpoint to listen on")
    p.add_argument("--zenoh-config", default=None, help="a Zenoh JSON5 config file")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument("--mesh", action="store_true", help="part of a local run's mesh (set by floe run)")
    # `floe run --no-recorder` tells every service so (a Rust service then does not wait for the
    # recorder's token); a Python participant never waits for observers, which send it nothing.
    p.add_argument("--no-recorder", action="store_true", help="the run has no recorder (set by floe run)")
    return p


def options_from_args(args: argparse.Namespace) -> BusOptions:
    return BusOptions(
        session=args.session,
        connect=list(args.connect),
        listen=list(args.listen),
        zenoh_config=args.zenoh_config,
        join_timeout_s=args.join_timeout,
        tick_timeout_s=args.tick_timeout,
        mesh=bool(getattr(args, "mesh", False)),
    )
