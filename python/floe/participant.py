"""A lockstep participant over Zenoh, speaking exactly the protocol of the Rust participants
(the module doc of ``services/bus/src/zenoh_bus.rs`` is its specification):

1. **Join.** Declare the subscribers (every roster input and the clock's ``step``), then the
   liveliness token ``floe/<s>/<name>/alive``. Once the ``alive`` token of every roster member
   and of the clock has been seen, declare ``floe/<s>/<name>/ready`` (bounded by the join
   timeout; the error lists who is missing).
2. **Ticks.** Compute tick k once the clock's :class:`StepGrant` allows it and every input the
   roster prescribes for k has arrived; publish the outputs in an envelope keyed by tick, with
   congestion control *Block* and express delivery. (A Rust member of a local run's mesh also
   sends the clock its samples batched, on ``<name>/batch``, and keeps its single ``put``\ s from
   the clock's link; this helper does not: the clock reads them from the keys, the
   specification's other path.)
   A queryable on ``floe/<s>/<name>/status`` answers the clock's status query after a tick
   timeout: ``stepping tick k``, or ``waiting for tick k: …`` naming what is missing.
3. **End.** Exit cleanly on a ``Finished`` grant once past its ``through_tick``; with
   :class:`~floe.errors.ClockFailed` on a ``Failed`` grant; with :class:`~floe.errors.ClockLost`
   when the clock's ``alive`` token disappears; with ``ClockFailed`` when nothing at all is heard
   for join timeout + 4 × tick timeout.

Errors carry the Rust messages (``participant `controller` failed at tick 12: …``, ``bad sample
from `plant` on topic `truth` at tick 40: …``). :func:`serve` runs a step function as a
``floe run`` participant command: it prints ``floe: <name>: <error>`` and exits 1 on failure,
as ``floe service`` does, so the clock's report names the participant and the tick.

Usage::

    from floe.participant import serve

    def step(tick, sim_time_ns, inputs):
        estimate = inputs.require(0)      # roster order: estimator/estimate, …
        return {"command": make_command(estimate)}

    raise SystemExit(serve(step))         # parses --name --scenario --session … (floe run)
"""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, Sequence

import zenoh

from floe import codec
from floe.bus import (
    MESH_MAX_SAMPLE_BYTES,
    PARTICIPANT_JOIN_GRACE_S,
    BusOptions,
    EventQueue,
    mesh_too_large,
    open_session,
    options_from_args,
    participant_arguments,
)
from floe.errors import BusError, ClockFailed, JoinTimeout, ParticipantFailed, ZenohError
from floe.lockstep import SAMPLE, TOKEN, ParticipantEngine, ParticipantExit, Step
from floe.roster import Roster, mission_roster
from floe.scenario import Scenario, load_scenario

__all__ = ["Participant", "serve", "ParticipantExit"]


class Participant:
    """One participant process on the bus. Construct it, then :meth:`run` a step function."""

    def __init__(self, name: str, options: BusOptions, dt_ns: int, roster: Roster | None = None):
        self.name = name
        self.options = options
        self.engine = ParticipantEngine(name, roster or mission_roster(), options.session, dt_ns)
        self._session: zenoh.Session | None = None
        self._publishers: dict[str, Any] = {}
        self._encodings: dict[str, Any] = {}

    # A publisher per output topic; the encoding carries the schema (`floe.<Type>.v<N>`).
    def _put(self, topic: str, data: bytes, type_name: str) -> None:
        enc = self._encodings.get(type_name)
        if enc is None:
            enc = zenoh.Encoding.APPLICATION_OCTET_STREAM.with_schema(codec.encoding_schema(type_name))
            self._encodings[type_name] = enc
        if self.options.mesh and not self.options.zenoh_config and len(data) > MESH_MAX_SAMPLE_BYTES:
            tick = self.engine.stepping if self.engine.stepping is not None else self.engine.next_k
            raise ParticipantFailed(self.name, tick, mesh_too_large(topic, len(data)))
        try:
            self._publishers[topic].put(data, encoding=enc)
        except zenoh.ZError as e:
            raise ZenohError(f"publishing {self.engine.output_key(topic)}: {e}") from None

    def publish_raw(self, topic: str, data: bytes) -> None:
        """Puts arbitrary bytes on one of this participant's output keys, bypassing the
        envelope (fault injection: what a broken implementation would send)."""
        self._publishers[topic].put(data)

    def run(self, step: Step) -> ParticipantExit:
        """Joins, computes every tick the clock grants, and returns when the clock ends the run.
        Raises a :class:`~floe.errors.BusError` naming what went wrong, where and why."""
        eng = self.engine
        opts = self.options
        events = EventQueue()
        session = open_session(opts)
        self._session = session
        declared: list[Any] = []
        try:
            on_sample = events.sample_callback()
            for k in eng.input_keys():
                declared.append(session.declare_subscriber(k, on_sample))
            declared.append(
                session.liveliness().declare_subscriber(
                    f"floe/{opts.session}/**", events.token_callback(), history=True
                )
            )
            for t in eng.spec.outputs:
                pub = session.declare_publisher(
                    eng.output_key(t),
                    congestion_control=zenoh.CongestionControl.BLOCK,
                    express=True,
                )
                self._publishers[t] = pub
                declared.append(pub)
            # The status queryable: what the clock asks after a tick timeout to tell a frozen
            # participant (no answer) from one blocked on another's output.
            status_key = eng.output_key("status")
            declared.append(
                session.declare_queryable(status_key, lambda q: q.reply(status_key, eng.status()))
            )
            declared.append(session.liveliness().declare_token(eng.output_key("alive")))

            # Join: wait for everyone's `alive`, then say `ready`.
            early: list[tuple] = []
            # Longer than the clock's wait, so that the clock reports who is missing.
            waits = opts.join_timeout_s + PARTICIPANT_JOIN_GRACE_S
            deadline = time.monotonic() + waits
            while not eng.joined():
                left = deadline - time.monotonic()
                if left <= 0:
                    missing = sorted(eng.needed_alive() - eng.presence.alive)
                    raise JoinTimeout(missing, [], waits)
                ev = events.get(left)
                if ev is None:
                    continue
                if ev[0] == TOKEN:
                    eng.presence.apply(opts.session, ev[1], ev[2])
                else:
                    early.append(ev)
            declared.append(session.liveliness().declare_token(eng.output_key("ready")))

            idle_limit = opts.join_timeout_s + 4 * opts.tick_timeout_s
            last_event = time.monotonic()
            pending = early
            while True:
                eng.compute(step, self._put)
                done = eng.finished()
                if done is not None:
                    return done
                if pending:
                    ev = pending.pop(0)
                else:
                    ev = events.get(0.5)
                    if ev is None:
                        if time.monotonic() - last_event > idle_limit:
                            raise ClockFailed(
                                f"nothing heard for {idle_limit:.0f} s while waiting for tick {eng.next_k}"
                            )
                        continue
                last_event = time.monotonic()
                eng.on_event(ev)
                # Drain what else is queued before computing (cheap: no blocking).
                while True:
                    ev = events.get_nowait()
                    if ev is None:
                        break
                    eng.on_event(ev)
        finally:
            for d in reversed(declared):
                try:
                    d.undeclare()
                except Exception:  # already gone with the session; nothing to report
                    pass
            self._publishers.clear()
            session.close()
            self._session = None


def serve(
    step_or_factory: Step | Callable[[Scenario, Any], Step],
    argv: Sequence[str] | None = None,
    *,
    roster: Roster | None = None,
    factory: bool = False,
    description: str | None = None,
) -> int:
    """Runs a participant as a ``floe run`` command and returns its exit code.

    Parses the arguments ``floe run`` appends (``--name --scenario --session --join-timeout
    --tick-timeout --connect --listen``, and ``--mesh`` or ``--no-recorder`` when they apply), loads the scenario (for Δt), and runs `step_or_factory` — a step
    function, or with ``factory=True`` a callable ``(scenario, args) -> step`` that builds one
    from the scenario. On failure prints ``floe: <name>: <error>`` to stderr and returns 1."""
    args = participant_arguments(description).parse_args(argv)
    name = args.name
    try:
        scenario = load_scenario(args.scenario, seed=args.seed)
        step = step_or_factory(scenario, args) if factory else step_or_factory  # type: ignore[call-arg]
        p = Participant(name, options_from_args(args), scenario.dt_ns, roster)
        p.run(step)  # type: ignore[arg-type]
    except BusError as e:
        print(f"floe: {name}: {e}", file=sys.stderr, flush=True)
        return 1
    except Exception as e:  # the process edge: a bad scenario, a component that cannot start
        print(f"floe: {name}: {type(e).__name__}: {e}", file=sys.stderr, flush=True)
        return 1
    return 0
