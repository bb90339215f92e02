"""The roster: who takes part in a run, at what rate, reading what from whom.

A Python port of ``services/bus/src/roster.rs``. The roster order is the causal order within a
tick (plant → sensors → estimator → controller → supervisor). A same-tick input must come from
an earlier participant; an edge declared ``delayed`` reads the sender's output of the previous
tick it ran (the actuator command back to the plant), so the loop closes without a cycle.

Rates are whole multiples of the base step: a participant with ``every = d`` runs at ticks
k ≡ 0 (mod d). At tick k it reads, from an input with rate d_u, the sample of tick
⌊k/d_u⌋·d_u (same-tick) or ⌊(k−1)/d_u⌋·d_u (delayed; none at k = 0).

:func:`mission_roster` is the roster of a mission run, as ``roster()`` in
``services/floe/src/services.rs`` builds it (a test compares the two).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

__all__ = [
    "InputSpec",
    "ParticipantSpec",
    "Roster",
    "RosterError",
    "input_tick",
    "mission_roster",
    "valid_name",
    "RESERVED",
    "RESERVED_TOPICS",
    "SERVICES",
]

#: Names the bus reserves for itself.
RESERVED = ("clock", "floe")
#: Topic names the bus uses on a participant's own keys (as the Rust roster's RESERVED_TOPICS).
RESERVED_TOPICS = ("alive", "ready", "status", "batch")
#: The mission's services in causal order.
SERVICES = ("plant", "sensors", "estimator", "controller", "supervisor")


class RosterError(ValueError):
    """An invalid roster (the message says which participant and why)."""

    def __str__(self) -> str:
        return f"invalid roster: {self.args[0]}"


@dataclass(frozen=True)
class InputSpec:
    """One input edge: the sending participant, its topic, and whether it crosses a tick."""

    sender: str
    topic: str
    delayed: bool = False

    @property
    def key(self) -> str:
        return f"{self.sender}/{self.topic}"


@dataclass(frozen=True)
class ParticipantSpec:
    """A participant that computes every `every` ticks, with its inputs (in the order its step
    receives them) and the topics it publishes at every tick it runs."""

    name: str
    inputs: tuple[InputSpec, ...]
    outputs: tuple[str, ...]
    every: int = 1


def input_tick(k: int, sender_every: int, delayed: bool) -> int | None:
    """The tick of the sample a participant reads from an input at tick `k`, if any."""
    if delayed:
        if k == 0:
            return None
        return (k - 1) // sender_every * sender_every
    return k // sender_every * sender_every


_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")


def valid_name(name: str) -> bool:
    """A name usable as a key-expression chunk: 1–64 characters of [A-Za-z0-9_-]."""
    return bool(_NAME.fullmatch(name))


@dataclass(frozen=True)
class Roster:
    """Participants in causal order, and read-only observers that must be present before tick 0."""

    participants: tuple[ParticipantSpec, ...]
    observers: tuple[str, ...] = field(default=())

    def validate(self) -> None:
        """Checks names, rates and the causal order of every same-tick edge."""
        seen: list[str] = []
        by_name = {p.name: p for p in self.participants}
        for p in self.participants:
            if not valid_name(p.name) or p.name in RESERVED:
                raise RosterError(
                    f"participant name `{p.name}`: expected 1-64 characters of [A-Za-z0-9_-], "
                    "not `clock`/`floe`"
                )
            if p.name in seen:
                raise RosterError(f"participant `{p.name}` is declared twice")
            if p.every < 1:
                raise RosterError(f"participant `{p.name}`: rate `every` must be ≥ 1 tick")
            if not p.outputs:
                raise RosterError(f"participant `{p.name}` declares no output topic")
            for t in p.outputs:
                if not valid_name(t):
                    raise RosterError(f"participant `{p.name}`: bad topic name `{t}`")
                if t in RESERVED_TOPICS:
                    raise RosterError(
                        f"participant `{p.name}`: topic name `{t}` is the bus's own "
                        f"(reserved: {', '.join(RESERVED_TOPICS)})"
                    )
            for i in p.inputs:
                src = by_name.get(i.sender)
                if src is None:
                    raise RosterError(
                        f"participant `{p.name}` reads from `{i.sender}`, which is not in the roster"
                    )
                if i.topic not in src.outputs:
                    raise RosterError(
                        f"participant `{p.name}` reads topic `{i.topic}` that `{i.sender}` does not publish"
                    )
                if not i.delayed and i.sender not in seen:
                    raise RosterError(
                        f"participant `{p.name}` reads `{i.sender}/{i.topic}` within the tick, but "
                        f"`{i.sender}` does not come before it in the causal order: declare the edge "
                        "delayed or reorder the roster"
                    )
            seen.append(p.name)
        for o in self.observers:
            if not valid_name(o) or o in seen:
                raise RosterError(f"observer name `{o}` is invalid or taken")

    def get(self, name: str) -> ParticipantSpec | None:
        for p in self.participants:
            if p.name == name:
                return p
        return None

    def members(self) -> list[str]:
        """Everyone the clock waits for before tick 0 (participants, then observers)."""
        return [p.name for p in self.participants] + list(self.observers)

    def scheduled(self, k: int) -> list[ParticipantSpec]:
        """Participants that run at tick `k`, in causal order."""
        return [p for p in self.participants if k % p.every == 0]

    def expected_outputs(self, k: int) -> list[tuple[str, str]]:
        """The (sender, topic) pairs a complete tick `k` must contain, in causal order."""
        return [(p.name, t) for p in self.scheduled(k) for t in p.outputs]


def mission_roster(observers: tuple[str, ...] = ()) -> Roster:
    """The roster of a mission run (``roster()`` in ``services/floe/src/services.rs``). The
    actuator command (controller → plant) and the mission command (supervisor → controller)
    are the delayed edges."""

    def p(name: str, inputs: list[InputSpec], out: str) -> ParticipantSpec:
        return ParticipantSpec(name=name, inputs=tuple(inputs), outputs=(out,), every=1)

    return Roster(
        participants=(
            p("plant", [InputSpec("controller", "command", True)], "truth"),
            p("sensors", [InputSpec("plant", "truth")], "measurements"),
            p(
                "estimator",
                [InputSpec("sensors", "measurements"), InputSpec("plant", "truth")],
                "estimate",
            ),
            p(
                "controller",
                [
                    InputSpec("estimator", "estimate"),
                    InputSpec("sensors", "measurements"),
                    InputSpec("supervisor", "mission", True),
                ],
                "command",
            ),
            p(
                "supervisor",
                [
                    InputSpec("plant", "truth"),
                    InputSpec("sensors", "measurements"),
                    InputSpec("estimator", "estimate"),
                    InputSpec("controller", "command"),
                ],
                "mission",
            ),
        ),
        observers=tuple(observers),
    )
