"""The Python bus layer on its own (``floe/bus.py``): how a process's Zenoh callbacks enter
Python. Each test opens two sessions in one process, linked over the loopback, so that a sample
published by one reaches the other's subscriber on a Zenoh receiving thread, as in a run."""

from __future__ import annotations

import threading
import time

from floe import bus
from floe.bus import BusOptions, EventQueue, open_session
from conftest import free_port


def linked_sessions():
    port = free_port()
    a = open_session(BusOptions(session="t", listen=[f"tcp/127.0.0.1:{port}"]))
    b = open_session(BusOptions(session="t", connect=[f"tcp/127.0.0.1:{port}"]))
    return a, b


def deliver(a, b, callback, arrived, n: int = 5) -> None:
    """Publishes `n` samples from session b to a subscriber of session a with `callback`, and
    waits (up to 10 s) until `arrived()` counts `n` of them: a fixed wait after the last put
    was once too short on a loaded CI machine (5 of 6 seen)."""
    sub = a.declare_subscriber("t/x", callback)
    pub = b.declare_publisher("t/x")
    deadline = time.monotonic() + 10
    while not pub.matching_status.matching and time.monotonic() < deadline:
        time.sleep(0.02)
    for _ in range(n):
        pub.put(b"x")
        time.sleep(0.02)
    deadline = time.monotonic() + 10
    while arrived() < n and time.monotonic() < deadline:
        time.sleep(0.02)
    pub.undeclare()
    sub.undeclare()


def test_a_zenoh_thread_keeps_its_python_thread_state():
    """A thread-local value set in one callback is still there in the next callback on the same
    Zenoh thread when the callback keeps its thread state (``_keep_thread_state``, as every
    EventQueue callback does): per thread the counter runs 1, 2, 3, … Without it each callback
    starts from a new thread state and the counter is always 1, the control that shows the
    probe works. (Zenoh's receiving runtime may run the callbacks on either of its threads.)"""
    a, b = linked_sessions()
    try:
        for keep in (False, True):
            local = threading.local()
            seen: list[tuple[int, int]] = []

            def probe(s, keep=keep, local=local, seen=seen):
                if keep:
                    bus._keep_thread_state()
                local.n = getattr(local, "n", 0) + 1
                seen.append((threading.get_ident(), local.n))

            deliver(a, b, bus._direct(probe), lambda: len(seen), n=6)
            assert len(seen) == 6, seen
            assert threading.main_thread().ident not in {t for t, _ in seen}, "callbacks on Zenoh's threads"
            per_thread: dict[int, list[int]] = {}
            for t, n in seen:
                per_thread.setdefault(t, []).append(n)
            # A thread an earlier test's EventQueue already kept cannot serve as the control.
            fresh = {t: ns for t, ns in per_thread.items() if keep or t not in bus._KEPT_THREADS}
            for t, ns in fresh.items():
                want = list(range(1, len(ns) + 1)) if keep else [1] * len(ns)
                assert ns == want, f"keep={keep}, thread {t}: {ns}"
            if not keep:
                assert any(len(ns) > 1 for ns in fresh.values()), f"no fresh thread ran twice: {seen}"
    finally:
        b.close()
        a.close()


def test_the_event_queue_callbacks_keep_their_thread_state():
    a, b = linked_sessions()
    try:
        events = EventQueue()
        deliver(a, b, events.sample_callback(), events.q.qsize, n=3)
        got = [events.get_nowait() for _ in range(3)]
        assert all(e is not None and e[1] == "t/x" and e[2] == b"x" for e in got), got
        assert bus._KEPT_THREADS, "no Zenoh thread kept its thread state"
        assert threading.main_thread().ident not in bus._KEPT_THREADS
    finally:
        b.close()
        a.close()
