"""The participant's side of the lockstep protocol without a transport: the engine fed with the
events Zenoh would queue (samples and liveliness tokens), checked against the rules of
services/bus/src/zenoh_bus.rs — when a tick is computed, what is published, how the run ends,
and the named errors for bad input."""

from __future__ import annotations

import pytest

from floe import codec
from floe import types as T
from floe.errors import BadSample, ClockFailed, ClockLost, Conflict, ParticipantFailed
from floe.lockstep import SAMPLE, TOKEN, Output, ParticipantEngine
from floe.roster import InputSpec, ParticipantSpec, Roster

S = "sess"
DT_NS = 40_000_000

# A two-participant roster: `src` publishes a ChainValue every tick; `dst` reads it within the
# tick and its own previous output (delayed), and publishes `value`.
ROSTER = Roster(
    participants=(
        ParticipantSpec("src", (InputSpec("dst", "value", delayed=True),), ("value",)),
        ParticipantSpec("dst", (InputSpec("src", "value"),), ("value",)),
    )
)


def env_bytes(sender: str, topic: str, tick: int, payload: bytes, session: str = S) -> bytes:
    return codec.encode_envelope(codec.Envelope(codec.SCHEMA_VERSION, session, sender, topic, tick, tick * DT_NS, 0, payload))


def chain(state: int) -> bytes:
    return codec.encode(T.ChainValue(state, [], float(state)))


def grant(through: int, state: str = "Running", reason: str = "") -> tuple:
    g = codec.encode(T.StepGrant(through, T.ClockState.from_wire(state), reason))
    return (SAMPLE, f"floe/{S}/clock/step", env_bytes("clock", "step", through, g))


def sample(sender: str, tick: int, state: int) -> tuple:
    return (SAMPLE, f"floe/{S}/{sender}/value", env_bytes(sender, "value", tick, chain(state)))


class Recorder:
    def __init__(self) -> None:
        self.published: list[tuple[str, object]] = []
        self.seen: list[tuple[int, int, object]] = []

    def step(self, tick, sim_time_ns, inputs):
        v = inputs.require(0)
        self.seen.append((tick, sim_time_ns, v.state))
        return {"value": T.ChainValue(v.state + 1000, [v.state], 0.5)}

    def publish(self, topic, data, type_name):
        env = codec.decode_envelope(data)
        self.published.append((topic, env))
        assert type_name == "ChainValue"


def engine() -> ParticipantEngine:
    return ParticipantEngine("dst", ROSTER, S, DT_NS)


def test_subscribes_to_its_inputs_and_the_clock():
    assert engine().input_keys() == [f"floe/{S}/clock/step", f"floe/{S}/src/value"]
    assert engine().needed_alive() == {"src", "dst", "clock"}


def test_a_tick_runs_once_granted_and_its_inputs_arrived():
    e, r = engine(), Recorder()
    e.on_event(sample("src", 0, 7))
    assert e.compute(r.step, r.publish) == 0, "no grant yet"
    e.on_event(grant(1))
    assert e.compute(r.step, r.publish) == 1
    assert e.compute(r.step, r.publish) == 0, "tick 1's input has not arrived"
    e.on_event(sample("src", 2, 9))
    e.on_event(sample("src", 1, 8))
    assert e.compute(r.step, r.publish) == 1, "tick 2 is not granted"
    e.on_event(grant(5))
    assert e.compute(r.step, r.publish) == 1
    assert r.seen == [(0, 0, 7), (1, DT_NS, 8), (2, 2 * DT_NS, 9)]
    envs = [env for _, env in r.published]
    assert [(x.sender, x.topic, x.tick, x.sim_time_ns) for x in envs] == [
        ("dst", "value", k, k * DT_NS) for k in range(3)
    ]
    assert codec.decode("ChainValue", envs[2].payload).state == 1009
    assert e.next_k == 3 and e.ticks == 3


def test_repeats_are_harmless_and_foreign_samples_are_ignored():
    e, r = engine(), Recorder()
    e.on_event(grant(3))
    e.on_event(sample("src", 0, 7))
    e.on_event(sample("src", 0, 7))  # the same bytes again
    e.on_event((SAMPLE, f"floe/{S}/src/value", env_bytes("src", "value", 1, chain(1), session="other")))
    e.on_event((SAMPLE, f"floe/{S}/src/value", env_bytes("intruder", "value", 1, chain(1))))
    e.on_event(grant(2))  # an older grant does not shrink the window
    assert e.grant.through_tick == 3
    assert e.compute(r.step, r.publish) == 1
    assert e.ignored == 3


def test_end_of_run():
    e, r = engine(), Recorder()
    e.on_event(grant(0, "Finished", "last tick reached"))
    assert e.finished() is None, "tick 0 is still to compute"
    e.on_event(sample("src", 0, 1))
    e.compute(r.step, r.publish)
    done = e.finished()
    assert done is not None and done.ticks == 1 and done.reason == "last tick reached"
    f = engine()
    f.on_event(grant(4, "Failed", "participant `src` lost liveliness at tick 3"))
    with pytest.raises(ClockFailed, match="the clock ended the run: participant `src` lost liveliness"):
        f.finished()


def test_the_clock_disappearing_is_named():
    e = engine()
    e.on_event((TOKEN, f"floe/{S}/clock/alive", True))
    e.on_event((TOKEN, f"floe/{S}/src/alive", False))  # another member: the clock's business
    with pytest.raises(ClockLost, match="the clock disappeared at tick 0"):
        e.on_event((TOKEN, f"floe/{S}/clock/alive", False))


def test_bad_bytes_name_sender_topic_and_tick():
    e, r = engine(), Recorder()
    e.on_event(grant(9))
    for k in range(3):
        e.on_event(sample("src", k, k))
    e.compute(r.step, r.publish)
    with pytest.raises(BadSample, match=r"bad sample from `src` on topic `value` at tick 3: truncated"):
        e.on_event((SAMPLE, f"floe/{S}/src/value", env_bytes("src", "value", 3, chain(3))[:-5]))
    with pytest.raises(BadSample, match=r"bad sample from `src` on topic `value` at tick 3: schema version 9"):
        e.on_event((SAMPLE, f"floe/{S}/src/value", b"\x09\x00\x00\x00" + b"\x00" * 40))
    with pytest.raises(BadSample, match=r"bad sample from `clock` on topic `step` at tick 3"):
        e.on_event((SAMPLE, f"floe/{S}/clock/step", env_bytes("clock", "step", 3, b"\x01\x02")))
    with pytest.raises(Conflict, match="conflicting samples from `src` on topic `value` for tick 5"):
        e.on_event(sample("src", 5, 1))
        e.on_event(sample("src", 5, 2))


def test_a_payload_that_does_not_decode_fails_the_reader_naming_the_input():
    e, r = engine(), Recorder()
    e.on_event(grant(0))
    e.on_event((SAMPLE, f"floe/{S}/src/value", env_bytes("src", "value", 0, b"\x00" * 3)))
    with pytest.raises(ParticipantFailed, match=r"participant `dst` failed at tick 0: input `src/value` does not decode: truncated"):
        e.compute(r.step, r.publish)


def test_step_failures_name_participant_and_tick():
    def raising(tick, t, inputs):
        raise RuntimeError("boom")

    def undeclared(tick, t, inputs):
        return [Output("other", T.ChainValue(1, [], 0.0))]

    def silent(tick, t, inputs):
        return {}

    for step, want in [
        (raising, r"participant `dst` failed at tick 0: RuntimeError: boom"),
        (undeclared, r"participant `dst` failed at tick 0: produced undeclared topic `other`"),
        (silent, r"participant `dst` failed at tick 0: missing output `value`"),
    ]:
        e = engine()
        e.on_event(grant(0))
        e.on_event(sample("src", 0, 1))
        with pytest.raises(ParticipantFailed, match=want):
            e.compute(step, Recorder().publish)


def test_a_delayed_edge_has_no_sample_at_tick_zero():
    e = ParticipantEngine("src", ROSTER, S, DT_NS)
    seen = []

    def step(tick, t, inputs):
        seen.append(inputs.get(0))
        return {"value": T.ChainValue(tick, [], 0.0)}

    e.on_event(grant(1))
    e.compute(step, lambda *a: None)
    assert seen == [None], "tick 0 runs without the delayed input"
    assert e.compute(step, lambda *a: None) == 0, "tick 1 waits for dst's tick-0 output"
    e.on_event((SAMPLE, f"floe/{S}/dst/value", env_bytes("dst", "value", 0, chain(5))))
    e.compute(step, lambda *a: None)
    assert seen[1].state == 5


def test_the_envelope_fast_path_reads_what_the_decoder_reads_and_nothing_else():
    """On a subscribed key, an envelope of this session from the key's own sender and topic is
    read without decoding its strings; every other byte string goes to the full decoder (which
    names the error or rejects it), so the two paths cannot disagree."""
    e = engine()
    key = f"floe/{S}/src/value"
    good = env_bytes("src", "value", 12, chain(5))
    env = codec.decode_envelope(good)
    assert e._fast_envelope(key, good) == ("src", "value", 12, env.payload)
    assert e._fast_envelope(f"floe/{S}/clock/step", grant(3)[2])[:3] == ("clock", "step", 3)
    for other in [
        env_bytes("src", "value", 12, chain(5), session="sesx"),  # another session
        env_bytes("dst", "value", 12, chain(5)),  # another sender on src's key
        good + b"\x00",  # trailing bytes
        good[:-1],  # truncated payload
        good[:40],  # truncated inside the header
        b"",
    ]:
        assert e._fast_envelope(key, other) is None
    assert e._fast_envelope(f"floe/{S}/nobody/value", good) is None, "not a subscribed key"


def test_inputs_are_decoded_on_arrival_and_the_cache_is_pruned_with_the_store():
    """An input is decoded when it arrives (off the tick's critical path); a payload that does
    not decode still fails only the step that reads it; decoded values go with their samples."""
    e, r = engine(), Recorder()
    e.on_event(grant(200))
    for k in range(150):
        e.on_event(sample("src", k, k))
        assert e.compute(r.step, r.publish) == 1
    assert [s for _, _, s in r.seen] == list(range(150))
    assert len(e._decoded) <= 2, e._decoded
    e.on_event(sample("src", 150, 150))
    e.on_event(sample("src", 151, 151))
    assert e.compute(r.step, r.publish) == 2, "two ticks in one call are counted as two"
    e.on_event((SAMPLE, f"floe/{S}/src/value", env_bytes("src", "value", 152, b"\x01")))
    assert len(e._decoded) <= 2
    raw_only = lambda tick, t, inputs: {"value": T.ChainValue(len(inputs.raw(0)), [], 0.0)}
    assert e.compute(raw_only, r.publish) == 1, "a step that does not decode it does not fail"
    e.on_event((SAMPLE, f"floe/{S}/src/value", env_bytes("src", "value", 153, b"\x01")))
    with pytest.raises(ParticipantFailed, match=r"failed at tick 153: input `src/value` does not decode"):
        e.compute(r.step, r.publish)


def test_the_output_envelope_is_the_codec_s():
    e = engine()
    for k, flags, payload in [(0, 0, b""), (7, 1, chain(3)), (2**30, 0, b"x" * 300)]:
        want = codec.encode_envelope(codec.Envelope(codec.SCHEMA_VERSION, S, "dst", "value", k, k * DT_NS, flags, payload))
        assert e.envelope("value", k, flags, payload) == want
