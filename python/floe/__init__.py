"""floe — Python components for the floe co-simulation.

* :mod:`floe.codec` / :mod:`floe.types`: the bus codec and typed classes, generated from the
  shipped ``schema.json`` (a copy of ``schemas/schema.json``).
* :mod:`floe.roster`: the lockstep roster (who reads what from whom) and the mission roster.
* :mod:`floe.participant`: a lockstep participant over Zenoh (the protocol of
  ``services/bus/src/zenoh_bus.rs``).
* :mod:`floe.observer`: a read-only observer of a session, with numpy-friendly records.
* :mod:`floe.rundir`: a loader for run directories (report, time series, events, bus log).
"""

from floe.codec import (
    FLAG_END_OF_RUN,
    MAX_SAMPLE_BYTES,
    SCHEMA_VERSION,
    CodecError,
    Envelope,
    decode,
    decode_envelope,
    encode,
    encode_envelope,
    from_json,
    to_json,
)

__version__ = "0.1.0"

__all__ = [
    "FLAG_END_OF_RUN",
    "MAX_SAMPLE_BYTES",
    "SCHEMA_VERSION",
    "CodecError",
    "Envelope",
    "decode",
    "decode_envelope",
    "encode",
    "encode_envelope",
    "from_json",
    "to_json",
]
