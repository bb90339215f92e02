"""Errors of the bus layer, with the messages of the Rust ``BusError`` (``services/bus/src/
error.rs``): each fatal error names the participant (or sender and topic), the tick and the
reason, so a Python participant's failure reads exactly like a Rust one's in ``floe run``'s
report.
"""

from __future__ import annotations

__all__ = [
    "BusError",
    "JoinTimeout",
    "BadSample",
    "Conflict",
    "ParticipantFailed",
    "ClockFailed",
    "ClockLost",
    "ZenohError",
    "StepError",
    "BadInput",
    "MissingInput",
]


class BusError(RuntimeError):
    """A fatal bus error: the participant stops with it."""

    #: The participant (or sender) the error names, if any.
    participant: str | None = None


class JoinTimeout(BusError):
    def __init__(self, missing: list[str], waiting: list[str], timeout_s: float):
        msg = f"join timeout after {timeout_s:.1f} s: missing participant(s): {', '.join(missing)}"
        if waiting:
            msg += f" (present but not ready: {', '.join(waiting)})"
        super().__init__(msg)
        self.missing, self.waiting, self.timeout_s = missing, waiting, timeout_s


class BadSample(BusError):
    def __init__(self, sender: str, topic: str, tick: int, error: Exception):
        super().__init__(f"bad sample from `{sender}` on topic `{topic}` at tick {tick}: {error}")
        self.participant = sender
        self.sender, self.topic, self.tick, self.error = sender, topic, tick, error


class Conflict(BusError):
    def __init__(self, sender: str, topic: str, tick: int):
        super().__init__(
            f"conflicting samples from `{sender}` on topic `{topic}` for tick {tick}: "
            "two different payloads"
        )
        self.participant = sender
        self.sender, self.topic, self.tick = sender, topic, tick


class ParticipantFailed(BusError):
    def __init__(self, participant: str, tick: int, reason: str):
        super().__init__(f"participant `{participant}` failed at tick {tick}: {reason}")
        self.participant, self.tick, self.reason = participant, tick, reason


class ClockFailed(BusError):
    def __init__(self, reason: str):
        super().__init__(f"the clock ended the run: {reason}")
        self.reason = reason


class ClockLost(BusError):
    def __init__(self, tick: int):
        super().__init__(f"the clock disappeared at tick {tick}")
        self.tick = tick


class ZenohError(BusError):
    def __init__(self, detail: str):
        super().__init__(f"zenoh: {detail}")


class StepError(Exception):
    """What a step can fail with; the runtime adds the participant name and tick
    (``StepError`` in ``services/bus/src/error.rs``)."""


class BadInput(StepError):
    def __init__(self, sender: str, topic: str, error: Exception):
        super().__init__(f"input `{sender}/{topic}` does not decode: {error}")
        self.sender, self.topic, self.error = sender, topic, error


class MissingInput(StepError):
    def __init__(self, sender: str, topic: str):
        super().__init__(f"input `{sender}/{topic}` is missing")
        self.sender, self.topic = sender, topic
