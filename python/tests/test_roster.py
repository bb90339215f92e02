"""The roster and the sample store against their Rust definitions: the mission roster equals
`roster()` of services/floe/src/services.rs (participants in causal order, inputs in order,
delayed edges), input ticks follow roster.rs, and the store keys samples by tick."""

from __future__ import annotations

import re

import pytest

from floe.errors import Conflict
from floe.lockstep import Offer, SampleStore
from floe.roster import InputSpec, ParticipantSpec, Roster, RosterError, input_tick, mission_roster
from conftest import REPO


def rust_mission_roster() -> list[tuple[str, list[tuple[str, str, bool]], str]]:
    """(name, [(from, topic, delayed)], output) of each `p(…)` in services.rs `roster()`."""
    src = (REPO / "services" / "floe" / "src" / "services.rs").read_text()
    body = src[src.index("pub fn roster(") :]
    body = body[: body.index("\n}\n")]
    out = []
    for m in re.finditer(r'\bp\(\s*"(\w+)",\s*vec!\[(.*?)\],\s*"(\w+)",?\s*\)', body, re.S):
        inputs = [
            (a, b, c == "true")
            for a, b, c in re.findall(r'input\(\s*"(\w+)",\s*"(\w+)",\s*(true|false),?\s*\)', m.group(2))
        ]
        out.append((m.group(1), inputs, m.group(3)))
    return out


def test_mission_roster_is_the_rust_one():
    rust = rust_mission_roster()
    assert len(rust) == 5, f"could not read roster() of services.rs: {rust}"
    py = [
        (p.name, [(i.sender, i.topic, i.delayed) for i in p.inputs], p.outputs[0])
        for p in mission_roster().participants
    ]
    assert py == rust
    assert all(p.every == 1 and len(p.outputs) == 1 for p in mission_roster().participants)
    mission_roster().validate()


def test_input_ticks_follow_the_roster_rule():
    # (k, sender every, delayed) -> tick read: ⌊k/d⌋·d same-tick, ⌊(k−1)/d⌋·d delayed, none at 0.
    table = [
        (0, 1, False, 0), (5, 1, False, 5), (0, 1, True, None), (5, 1, True, 4),
        (7, 2, False, 6), (7, 2, True, 6), (8, 2, True, 6), (8, 4, False, 8), (1, 4, True, 0),
    ]
    for k, every, delayed, want in table:
        assert input_tick(k, every, delayed) == want, (k, every, delayed)


def test_invalid_rosters_name_the_problem():
    def roster(*ps: ParticipantSpec) -> Roster:
        return Roster(participants=ps)

    a = ParticipantSpec("a", (), ("x",))
    with pytest.raises(RosterError, match="within the tick"):
        roster(ParticipantSpec("b", (InputSpec("c", "y"),), ("x",)), ParticipantSpec("c", (), ("y",))).validate()
    with pytest.raises(RosterError, match="not in the roster"):
        roster(ParticipantSpec("b", (InputSpec("zz", "y"),), ("x",))).validate()
    with pytest.raises(RosterError, match="does not publish"):
        roster(a, ParticipantSpec("b", (InputSpec("a", "nope"),), ("x",))).validate()
    with pytest.raises(RosterError, match="declared twice"):
        roster(a, a).validate()
    with pytest.raises(RosterError, match="clock"):
        roster(ParticipantSpec("clock", (), ("x",))).validate()
    for t in ("alive", "ready", "status", "batch"):
        with pytest.raises(RosterError, match=f"topic name `{t}` is the bus's own"):
            roster(ParticipantSpec("a", (), (t,))).validate()
    roster(ParticipantSpec("b", (InputSpec("c", "y", delayed=True),), ("x",)), ParticipantSpec("c", (), ("y",))).validate()


def test_sample_store_keys_by_tick():
    s = SampleStore()
    assert s.offer("plant", "truth", 3, b"a") is Offer.KEPT
    assert s.offer("plant", "truth", 3, b"a") is Offer.DUPLICATE
    with pytest.raises(Conflict, match="conflicting samples from `plant` on topic `truth` for tick 3"):
        s.offer("plant", "truth", 3, b"b")
    r = mission_roster()
    sensors = r.get("sensors")
    assert s.gather(r, sensors.inputs, 3) == [b"a"]
    assert s.gather(r, sensors.inputs, 4) is None
    s.offer("plant", "truth", 4, b"c")
    s.prune_before(4)
    assert s.offer("plant", "truth", 2, b"old") is Offer.STALE
    # The latest sample at or before the pruned tick is kept (a delayed edge may still read it).
    assert s.gather(r, sensors.inputs, 4) == [b"c"]
    assert s.gather(r, sensors.inputs, 3) is None
