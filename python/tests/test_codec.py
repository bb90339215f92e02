"""The Python codec against the Rust contract: the shipped schema description is the checked-in
one, every golden vector (schemas/golden/, written by the Rust codec) decodes to its JSON value
and re-encodes byte for byte, and bad bytes are the same typed errors as in
schemas/tests/contract.rs."""

from __future__ import annotations

import json
import re
import struct

import pytest

from floe import codec, stubs
from floe import types as T
from conftest import REPO

GOLDEN = REPO / "schemas" / "golden"
GOLDEN_NAMES = sorted(p.stem for p in GOLDEN.glob("*.bin"))


def golden(name: str) -> tuple[bytes, object]:
    return (GOLDEN / f"{name}.bin").read_bytes(), json.loads((GOLDEN / f"{name}.json").read_text())


def test_shipped_schema_is_the_checked_in_one():
    """python/floe/schema.json must be a byte-for-byte copy of schemas/schema.json (which the Rust
    types generate); fix with `cp schemas/schema.json python/floe/schema.json`."""
    assert codec.SCHEMA_TEXT == (REPO / "schemas" / "schema.json").read_text(), (
        "python/floe/schema.json is stale: cp schemas/schema.json python/floe/schema.json"
    )


def test_type_stub_is_current():
    """floe/types.pyi is what `python -m floe.stubs --write` produces from the schema."""
    shipped = (REPO / "python" / "floe" / "types.pyi").read_text()
    assert shipped == stubs.render(), "floe/types.pyi is stale: python -m floe.stubs --write"


def test_constants_match_the_rust_codec():
    """MAX_SAMPLE_BYTES and FLAG_END_OF_RUN are not in schema.json; they must equal
    schemas/src/codec.rs."""
    src = (REPO / "schemas" / "src" / "codec.rs").read_text()
    m = re.search(r"pub const MAX_SAMPLE_BYTES: usize = 1 << (\d+);", src)
    assert m and codec.MAX_SAMPLE_BYTES == 1 << int(m.group(1))
    m = re.search(r"pub const FLAG_END_OF_RUN: u32 = (\d+);", src)
    assert m and codec.FLAG_END_OF_RUN == int(m.group(1))
    m = re.search(r"pub const SCHEMA_VERSION: u32 = (\d+);", src)
    assert m and codec.SCHEMA_VERSION == int(m.group(1))


def test_every_sample_type_and_the_envelope_have_a_golden_vector():
    assert set(codec.SAMPLES) | {"Envelope"} == set(GOLDEN_NAMES)


@pytest.mark.parametrize("name", GOLDEN_NAMES)
def test_golden_vector_round_trips_byte_for_byte(name: str):
    data, value = golden(name)
    decoded = codec.decode(name, data)
    assert type(decoded) is codec.TYPES[name]
    assert codec.encode(decoded) == data, f"{name}: re-encoding changed the bytes"
    assert codec.to_json(decoded) == value, f"{name}: decoded value differs from golden/{name}.json"
    built = codec.from_json(name, value)
    assert built == decoded
    assert codec.encode(built) == data, f"{name}: encoding golden/{name}.json differs from golden/{name}.bin"


def test_golden_envelope_carries_the_golden_step_grant():
    data, _ = golden("Envelope")
    env = codec.decode_envelope(data)
    assert (env.session, env.sender, env.topic, env.tick, env.flags) == ("golden", "clock", "step", 42, 1)
    assert env.payload == golden("StepGrant")[0]
    g = codec.decode("StepGrant", env.payload)
    assert g.state is T.ClockState.Finished and g.reason == "mission completed"


def test_bad_envelopes_are_typed_errors():
    good, _ = golden("Envelope")
    garbage = struct.pack("<I", codec.SCHEMA_VERSION) + b"\xff" * 40
    with pytest.raises((codec.Garbage, codec.Truncated)):
        codec.decode_envelope(garbage)
    for cut in [0, 3, 10, len(good) // 2, len(good) - 1]:
        with pytest.raises(codec.Truncated, match="truncated"):
            codec.decode_envelope(good[:cut])
    with pytest.raises(codec.TrailingBytes, match="1 trailing bytes after a complete envelope"):
        codec.decode_envelope(good + b"\x00")
    v2 = struct.pack("<I", codec.SCHEMA_VERSION + 1) + good[4:]
    with pytest.raises(codec.WrongVersion, match=f"schema version {codec.SCHEMA_VERSION + 1}, this build speaks version {codec.SCHEMA_VERSION}"):
        codec.decode_envelope(v2)
    with pytest.raises(codec.Oversized):
        codec.decode_envelope(bytes(codec.MAX_SAMPLE_BYTES + 1))
    env = codec.decode_envelope(good)
    with pytest.raises(codec.CodecError):
        codec.decode("PlantTruth", env.payload)


def test_invalid_tags_bools_enums_and_strings_are_garbage():
    """Every byte that bincode validates is validated: the StepGrant's enum index, an option tag
    and a bool of ControlOutput, and the UTF-8 of a string."""
    grant, _ = golden("StepGrant")
    bad_enum = grant[:8] + struct.pack("<I", 7) + grant[12:]
    with pytest.raises(codec.Garbage, match="variant index 7"):
        codec.decode("StepGrant", bad_enum)
    bad_utf8 = grant[:20] + b"\xff" + grant[21:]
    with pytest.raises(codec.Garbage, match="UTF-8"):
        codec.decode("StepGrant", bad_utf8)
    out, _ = golden("ControlOutput")
    v = codec.decode("ControlOutput", out)
    # ControlOutput: 14 fixed fields (t_s … altitude_conflict) = 105 bytes, then the mpc tag.
    fixed = struct.calcsize("<d3d5dIId2dB")
    assert out[fixed - 1] == int(v.altitude_conflict) and out[fixed] == 1
    with pytest.raises(codec.Garbage, match="bool byte 2"):
        codec.decode("ControlOutput", out[: fixed - 1] + b"\x02" + out[fixed:])
    with pytest.raises(codec.Garbage, match="option tag 5"):
        codec.decode("ControlOutput", out[:fixed] + b"\x05" + out[fixed + 1:])


def test_a_huge_claimed_length_is_an_error_not_an_allocation():
    chain, _ = golden("ChainValue")
    # ChainValue: state u64, then the inputs count (u64).
    huge = chain[:8] + struct.pack("<Q", 1 << 62) + chain[16:]
    with pytest.raises((codec.Garbage, codec.Truncated)):
        codec.decode("ChainValue", huge)


def test_values_that_do_not_fit_the_wire_are_encode_errors():
    v = codec.decode("StepGrant", golden("StepGrant")[0])
    v.through_tick = -1
    with pytest.raises(codec.EncodeError):
        codec.encode(v)
    c = codec.decode("ChainValue", golden("ChainValue")[0])
    c.inputs = [1 << 64]
    with pytest.raises(codec.EncodeError):
        codec.encode(c)
    e = codec.decode("StateEstimate", golden("StateEstimate")[0])
    e.eta = (1.0, 2.0)
    with pytest.raises(codec.EncodeError, match="expected 6 items"):
        codec.encode(e)


def test_enums_keep_wire_names_and_indices():
    assert T.AbortReason.None_.wire_name == "None"
    assert T.AbortReason.from_wire("None") is T.AbortReason.None_
    assert [m.wire_name for m in T.MissionPhase] == codec.variants("MissionPhase")
    assert int(T.ClockState.Failed) == 2
    with pytest.raises(ValueError, match="not a variant"):
        T.Severity.from_wire("Fatal")
