"""Transport-independent lockstep bookkeeping of one participant: the sample store its inputs
are read from, liveliness presence, and the state machine of ``run_participant`` in
``services/bus/src/zenoh_bus.rs`` fed with queued events. :mod:`floe.participant` drives it
from Zenoh; tests drive it with synthetic events.

The rules it implements (the module doc of ``zenoh_bus.rs`` is the specification):

* a tick k is computed once the clock's grant allows it (``through_tick ≥ k``) and every input
  the roster prescribes for k has arrived (:func:`floe.roster.input_tick`); outputs are published
  in an :class:`~floe.codec.Envelope` keyed by tick;
* samples are keyed by (sender, topic, tick): an identical repeat is a harmless duplicate, a
  different payload for the same tick is a :class:`~floe.errors.Conflict`;
* an envelope that does not decode (or carries another schema version) on a subscribed key is a
  :class:`~floe.errors.BadSample` naming sender, topic and tick; a sample whose envelope names
  another session, sender or topic than its key is ignored and counted;
* a ``Finished`` grant ends the participant once it is past ``through_tick``; a ``Failed`` grant
  ends it with :class:`~floe.errors.ClockFailed`; the clock's ``alive`` token disappearing is
  :class:`~floe.errors.ClockLost`.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping

from floe import codec
from floe.errors import (
    BadInput,
    BadSample,
    BusError,
    ClockFailed,
    ClockLost,
    Conflict,
    MissingInput,
    ParticipantFailed,
    StepError,
)
from floe.roster import InputSpec, ParticipantSpec, Roster, RosterError, input_tick

__all__ = [
    "BATCH_TOPIC",
    "CLOCK",
    "Offer",
    "SampleStore",
    "Presence",
    "split_key",
    "Inputs",
    "Output",
    "ParticipantExit",
    "ParticipantEngine",
    "SAMPLE",
    "TOKEN",
]

#: The name the clock uses on the bus.
CLOCK = "clock"
#: The topic on which a Rust member of a local run's mesh sends the clock its own samples,
#: batched (``floe/<s>/<name>/batch``, an OutputBatch): the same samples again, for the clock.
BATCH_TOPIC = "batch"
#: Event kinds queued by the transport: ("sample", key, bytes) and ("token", key, present).
SAMPLE = "sample"
TOKEN = "token"

#: An envelope's fields after its strings: tick, sim time [ns], flags, payload length.
_ENVELOPE_TAIL = struct.Struct("<QQIQ")
_NOT_DECODED = object()


class Offer(enum.Enum):
    """What happened when a sample was offered to a store."""

    KEPT = "kept"
    DUPLICATE = "duplicate"
    STALE = "stale"


class SampleStore:
    """Samples a participant has received, keyed by sender, topic and tick (``SampleStore`` in
    ``services/bus/src/engine.rs``)."""

    def __init__(self) -> None:
        self._by_input: dict[tuple[str, str], dict[int, bytes]] = {}
        #: Ticks below this have been consumed and pruned.
        self.floor = 0

    def offer(self, sender: str, topic: str, tick: int, payload: bytes) -> Offer:
        if tick < self.floor:
            return Offer.STALE
        slot = self._by_input.setdefault((sender, topic), {})
        existing = slot.get(tick)
        if existing is None:
            slot[tick] = payload
            return Offer.KEPT
        if existing == payload:
            return Offer.DUPLICATE
        raise Conflict(sender, topic, tick)

    def gather(self, roster: Roster, inputs: Iterable[InputSpec], k: int) -> list[bytes | None] | None:
        """The payloads of `inputs` at tick `k`, or None while one is still missing."""
        found = self.gather_ticks(roster, inputs, k)
        return None if found is None else [f[0] if f is not None else None for f in found]

    def gather_ticks(self, roster: Roster, inputs: Iterable[InputSpec], k: int) -> list[tuple[bytes, int] | None] | None:
        """As :meth:`gather`, with the tick each payload was published at."""
        out: list[tuple[bytes, int] | None] = []
        for i in inputs:
            src = roster.get(i.sender)
            t = input_tick(k, src.every if src else 1, i.delayed)
            if t is None:
                out.append(None)
                continue
            v = self._by_input.get((i.sender, i.topic), {}).get(t)
            if v is None:
                return None
            out.append((v, t))
        return out

    def holds(self, sender: str, topic: str, tick: int) -> bool:
        """Whether the store still holds that sample (it may have been pruned)."""
        return tick in self._by_input.get((sender, topic), {})

    def missing(self, roster: Roster, inputs: Iterable[InputSpec], k: int) -> list[str]:
        """The inputs `gather` still lacks for tick `k`, as ``sender/topic@tick``."""
        out = []
        for i in inputs:
            src = roster.get(i.sender)
            t = input_tick(k, src.every if src else 1, i.delayed)
            if t is not None and self._by_input.get((i.sender, i.topic), {}).get(t) is None:
                out.append(f"{i.sender}/{i.topic}@{t}")
        return out

    def prune_before(self, k: int) -> None:
        """Drops samples no longer needed once tick `k` is done (keeps the latest of each input
        at or before k, which a slower-rate or delayed edge may still read)."""
        for slot in self._by_input.values():
            older = [t for t in slot if t <= k]
            if len(older) > 1:
                keep_from = max(older)
                for t in older:
                    if t < keep_from:
                        del slot[t]
        self.floor = max(self.floor, k)


def split_key(key: str, session: str) -> tuple[str, str] | None:
    """``floe/<s>/<name>/<topic>`` → (name, topic)."""
    prefix = f"floe/{session}/"
    if not key.startswith(prefix):
        return None
    rest = key[len(prefix):]
    name, sep, topic = rest.partition("/")
    if not sep or not name or not topic or "/" in topic:
        return None
    return name, topic


class Presence:
    """Liveliness bookkeeping: who is alive and who is ready."""

    def __init__(self) -> None:
        self.alive: set[str] = set()
        self.ready: set[str] = set()

    def apply(self, session: str, key: str, present: bool) -> str | None:
        """Applies a token event; returns the name when an `alive` token disappeared."""
        parts = split_key(key, session)
        if parts is None:
            return None
        name, kind = parts
        if kind == "alive":
            s = self.alive
        elif kind == "ready":
            s = self.ready
        else:
            return None
        if present:
            s.add(name)
            return None
        s.discard(name)
        return name if kind == "alive" else None


class Inputs:
    """The inputs of one tick, in roster order: ``inputs[i]`` (or :meth:`get`) decodes input i
    as the schema type its sender publishes on that topic, ``None`` where the roster says there
    is no sample this tick (a delayed edge at tick 0)."""

    __slots__ = ("specs", "payloads", "_types", "_cache")

    def __init__(
        self,
        specs: tuple[InputSpec, ...],
        payloads: list[bytes | None],
        types: list[str | None],
        decoded: dict[int, Any] | None = None,
    ):
        self.specs = specs
        self.payloads = payloads
        self._types = types
        #: Input index → the value decoded when its sample arrived, or the CodecError it raised.
        self._cache: dict[int, Any] = decoded if decoded is not None else {}

    def __len__(self) -> int:
        return len(self.specs)

    def raw(self, i: int) -> bytes | None:
        """The payload bytes of input i."""
        return self.payloads[i]

    def get(self, i: int) -> Any:
        if i in self._cache:
            v = self._cache[i]
            if isinstance(v, codec.CodecError):
                spec = self.specs[i]
                raise BadInput(spec.sender, spec.topic, v) from None
            return v
        data = self.payloads[i]
        if data is None:
            return None
        spec = self.specs[i]
        type_name = self._types[i]
        if type_name is None:
            raise StepError(
                f"input `{spec.sender}/{spec.topic}` has no schema type; read it with Inputs.raw()"
            )
        try:
            v = codec.decode(type_name, data)
        except codec.CodecError as e:
            raise BadInput(spec.sender, spec.topic, e) from None
        self._cache[i] = v
        return v

    __getitem__ = get

    def require(self, i: int) -> Any:
        """Input i, which must be present."""
        v = self.get(i)
        if v is None:
            raise MissingInput(self.specs[i].sender, self.specs[i].topic)
        return v


@dataclass
class Output:
    """One output of one tick: a typed sample (or already-encoded payload bytes with its schema
    type name), for one of the participant's declared topics."""

    topic: str
    sample: Any = None
    flags: int = 0
    payload: bytes | None = None
    type_name: str | None = None


@dataclass(frozen=True)
class ParticipantExit:
    """How a participant ended cleanly."""

    #: Ticks it computed.
    ticks: int
    #: Samples it ignored (foreign, repeated, stale).
    ignored: int
    #: Why the clock ended the run (`last tick reached`, `ended by a participant`).
    reason: str


#: A step: (tick, sim_time_ns, inputs) → outputs, as a {topic: sample} mapping or Outputs.
Step = Callable[[int, int, Inputs], "Mapping[str, Any] | Iterable[Output] | Output"]
#: A publisher: (topic, envelope bytes, schema type name).
Publish = Callable[[str, bytes, str], None]


class ParticipantEngine:
    """The participant's side of the lockstep protocol, without a transport."""

    def __init__(self, name: str, roster: Roster, session: str, dt_ns: int):
        roster.validate()
        spec = roster.get(name)
        if spec is None:
            raise RosterError(f"`{name}` is not a participant of this run")
        self.name = name
        self.roster = roster
        self.spec: ParticipantSpec = spec
        self.session = session
        self.dt_ns = int(dt_ns)
        self.store = SampleStore()
        self.presence = Presence()
        self.grant: Any = None  # the newest StepGrant
        self.next_k = 0
        self.ticks = 0
        self.ignored = 0
        self.stepping: int | None = None  # the tick inside `step`, for the status queryable
        self._types = []
        for i in spec.inputs:
            info = codec.sample_for(i.sender, i.topic)
            self._types.append(info.name if info else None)
        #: Subscribed key → (the envelope's bytes up to its tick, sender, topic): an envelope of
        #: this session from the key's own sender and topic starts with exactly these bytes.
        self._heads: dict[str, tuple[bytes, str, str]] = {}
        for sender, topic in {(i.sender, i.topic) for i in spec.inputs} | {(CLOCK, "step")}:
            head = codec.encode_envelope(codec.Envelope(codec.SCHEMA_VERSION, session, sender, topic, 0, 0, 0, b""))
            self._heads[codec.key(session, sender, topic)] = (head[: -_ENVELOPE_TAIL.size], sender, topic)
        #: (sender, topic) → schema type name of the inputs decoded on arrival.
        self._input_types = {(i.sender, i.topic): n for i, n in zip(spec.inputs, self._types) if n is not None}
        #: Output topic → its envelope's bytes up to the tick (see :meth:`envelope`).
        self._out_heads: dict[str, bytes] = {}
        #: (sender, topic, tick) → the payload decoded on arrival, or the CodecError it raised.
        self._decoded: dict[tuple[str, str, int], Any] = {}

    # -- keys -------------------------------------------------------------------------------
    def input_keys(self) -> list[str]:
        """Every key the participant subscribes to (its inputs and the clock's grants)."""
        keys = {codec.key(self.session, i.sender, i.topic) for i in self.spec.inputs}
        keys.add(codec.key(self.session, CLOCK, "step"))
        return sorted(keys)

    def output_key(self, topic: str) -> str:
        return codec.key(self.session, self.name, topic)

    def needed_alive(self) -> set[str]:
        """Whose `alive` token must be seen before saying `ready`: every member and the clock."""
        return set(self.roster.members()) | {CLOCK}

    def joined(self) -> bool:
        return self.needed_alive() <= self.presence.alive

    # -- events -----------------------------------------------------------------------------
    def on_token(self, key: str, present: bool) -> None:
        gone = self.presence.apply(self.session, key, present)
        if gone == CLOCK:
            raise ClockLost(self.next_k)

    def _fast_envelope(self, key: str, data: bytes) -> tuple[str, str, int, bytes] | None:
        """(sender, topic, tick, payload) of an envelope from the key's own sender, topic and
        session, read without decoding its strings (their bytes are compared at once); None
        for anything else, which the full decoder then reports or rejects."""
        head = self._heads.get(key)
        if head is None or not data.startswith(head[0]) or len(data) > codec.MAX_SAMPLE_BYTES:
            return None
        off = len(head[0])
        try:
            tick, _sim_ns, _flags, n = _ENVELOPE_TAIL.unpack_from(data, off)
        except struct.error:
            return None
        start = off + _ENVELOPE_TAIL.size
        if start + n != len(data):
            return None
        return head[1], head[2], tick, data[start:]

    def on_sample(self, key: str, data: bytes) -> None:
        fast = self._fast_envelope(key, data)
        if fast is not None:
            sender, topic, tick, payload = fast
        else:
            parts = split_key(key, self.session)
            if parts is None:
                self.ignored += 1
                return
            sender, topic = parts
            try:
                env = codec.decode_envelope(data)
            except codec.CodecError as e:
                raise BadSample(sender, topic, self.next_k, e) from None
            if env.session != self.session or env.sender != sender or env.topic != topic:
                self.ignored += 1
                return
            tick, payload = env.tick, env.payload
        if sender == CLOCK:
            try:
                g = codec.decode("StepGrant", payload)
            except codec.CodecError as e:
                raise BadSample(CLOCK, topic, self.next_k, e) from None
            old = self.grant
            running = codec.TYPES["ClockState"].Running
            if old is None or g.through_tick >= old.through_tick or g.state != running:
                self.grant = g
            return
        if self.store.offer(sender, topic, tick, payload) is not Offer.KEPT:
            self.ignored += 1
            return
        # Decoded now, while the participant waits for its other inputs, rather than inside
        # the step on the tick's critical path; a payload that does not decode is kept as its
        # error and raised (BadInput) only when the step reads it, as before.
        type_name = self._input_types.get((sender, topic))
        if type_name is not None:
            try:
                self._decoded[(sender, topic, tick)] = codec.decode(type_name, payload)
            except codec.CodecError as e:
                self._decoded[(sender, topic, tick)] = e

    def on_event(self, ev: tuple) -> None:
        if ev[0] == TOKEN:
            self.on_token(ev[1], ev[2])
        else:
            self.on_sample(ev[1], ev[2])

    # -- ticks ------------------------------------------------------------------------------
    def compute(self, step: Step, publish: Publish) -> int:
        """Computes every tick that is granted and has its inputs; returns how many."""
        n = 0
        spec = self.spec
        while self.grant is not None and self.next_k <= self.grant.through_tick:
            found = self.store.gather_ticks(self.roster, spec.inputs, self.next_k)
            if found is None:
                break
            k = self.next_k
            payloads: list[bytes | None] = []
            decoded: dict[int, Any] = {}
            for idx, (i, f) in enumerate(zip(spec.inputs, found)):
                if f is None:
                    payloads.append(None)
                    continue
                payloads.append(f[0])
                v = self._decoded.get((i.sender, i.topic, f[1]), _NOT_DECODED)
                if v is not _NOT_DECODED:
                    decoded[idx] = v
            inputs = Inputs(spec.inputs, payloads, self._types, decoded)
            self.stepping = k
            try:
                result = step(k, k * self.dt_ns, inputs)
            except StepError as e:
                raise ParticipantFailed(self.name, k, str(e)) from e
            except BusError:
                raise
            except Exception as e:  # a participant's own failure: name it, with the tick
                raise ParticipantFailed(self.name, k, f"{type(e).__name__}: {e}") from e
            for topic, payload, type_name, flags in self._outputs(k, result):
                publish(topic, self.envelope(topic, k, flags, payload), type_name)
            self.stepping = None
            self.store.prune_before(k)
            store = self.store
            self._decoded = {d: v for d, v in self._decoded.items() if store.holds(*d)}
            self.ticks += 1
            self.next_k += spec.every
            n += 1
        return n

    def envelope(self, topic: str, k: int, flags: int, payload: bytes) -> bytes:
        """The envelope bytes of this participant's `topic` sample for tick k (what
        ``codec.encode_envelope`` gives, from the topic's header bytes kept once)."""
        head = self._out_heads.get(topic)
        if head is None:
            head = codec.encode_envelope(
                codec.Envelope(codec.SCHEMA_VERSION, self.session, self.name, topic, 0, 0, 0, b"")
            )[: -_ENVELOPE_TAIL.size]
            self._out_heads[topic] = head
        return b"".join((head, _ENVELOPE_TAIL.pack(k, k * self.dt_ns, flags, len(payload)), payload))

    def _outputs(self, k: int, result: Any) -> list[tuple[str, bytes, str, int]]:
        if isinstance(result, Output):
            items = [result]
        elif isinstance(result, Mapping):
            items = [Output(topic, sample) for topic, sample in result.items()]
        elif result is None:
            items = []
        else:
            items = list(result)
        out = []
        seen = set()
        for o in items:
            if not isinstance(o, Output):
                raise ParticipantFailed(
                    self.name, k, f"step returned {type(o).__name__}, expected Output or {{topic: sample}}"
                )
            if o.topic not in self.spec.outputs:
                raise ParticipantFailed(self.name, k, f"produced undeclared topic `{o.topic}`")
            if o.payload is not None:
                payload = bytes(o.payload)
                info = codec.sample_for(self.name, o.topic)
                type_name = o.type_name or (info.name if info else "ParticipantOutput")
            else:
                type_name = o.type_name or getattr(o.sample, "__floe_type__", None)
                if type_name is None:
                    raise ParticipantFailed(
                        self.name, k, f"output `{o.topic}`: {type(o.sample).__name__} is not a schema type"
                    )
                try:
                    payload = codec.encode(o.sample, type_name)
                except codec.CodecError as e:
                    raise ParticipantFailed(self.name, k, f"output `{o.topic}` {e}") from None
            seen.add(o.topic)
            out.append((o.topic, payload, type_name, int(o.flags)))
        for t in self.spec.outputs:
            if t not in seen:
                raise ParticipantFailed(self.name, k, f"missing output `{t}`")
        return out

    def status(self) -> str:
        """What the participant is doing, as its ``status`` queryable answers the clock after a
        tick timeout (the same text as the Rust participants): ``stepping tick k`` or
        ``waiting for tick k: …`` naming the clock's grant and/or the inputs still missing."""
        k = self.stepping
        if k is not None:
            return f"stepping tick {k}"
        k = self.next_k
        g = self.grant
        granted = g is not None and k <= g.through_tick
        try:
            missing = self.store.missing(self.roster, self.spec.inputs, k)
        except RuntimeError:  # the store changed under us (another thread): no detail
            return f"waiting for tick {k}"
        text = f"waiting for tick {k}:"
        if not granted:
            text += " the clock's grant"
        if missing:
            text += ("" if granted else " and") + " input " + ", ".join(missing)
        return text

    def finished(self) -> ParticipantExit | None:
        """The clean end once a `Finished` grant is passed; raises on a `Failed` grant."""
        g = self.grant
        if g is None:
            return None
        states = codec.TYPES["ClockState"]
        if g.state == states.Finished and self.next_k > g.through_tick:
            return ParticipantExit(self.ticks, self.ignored, g.reason)
        if g.state == states.Failed:
            raise ClockFailed(g.reason)
        return None
