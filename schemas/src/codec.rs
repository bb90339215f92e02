//! The wire codec: the bytes of bincode 2.0.1 with fixed-width little-endian integers, written
//! and read by floe's own codec ([`crate::wire`]; serde's path through bincode is the
//! reference it is tested against), and the envelope every payload travels in.
//!
//! ```text
//! Envelope (bincode, fixint LE)
//!   schema_version u32 | session string | sender string | topic string | tick u64 |
//!   sim_time_ns u64 | flags u32 | payload vec<u8>  (the bincode bytes of the sample type)
//! ```
//! Decoding never panics: garbage, truncation, trailing bytes and a foreign schema version are
//! each a [`CodecError`] variant.

use serde::{de::DeserializeOwned, Deserialize, Serialize};

use crate::describe::Describe;
use crate::wire::{Reader, Wire};

/// The schema version carried by every envelope. Bump it when any type's layout changes.
pub const SCHEMA_VERSION: u32 = 1;

/// Upper bound on an encoded envelope; anything larger is rejected before decoding.
pub const MAX_SAMPLE_BYTES: usize = 1 << 20;

/// Envelope flag: the sender asks the clock to end the run after this tick (e.g. the
/// supervisor's end of mission).
pub const FLAG_END_OF_RUN: u32 = 1;

fn config() -> impl bincode::config::Config {
    bincode::config::standard()
        .with_little_endian()
        .with_fixed_int_encoding()
        .with_limit::<MAX_SAMPLE_BYTES>()
}

/// Why bytes did not decode into a sample.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CodecError {
    #[error("sample of {len} bytes exceeds the {max}-byte limit")]
    Oversized { len: usize, max: usize },
    #[error("truncated: {0}")]
    Truncated(String),
    #[error("does not decode: {0}")]
    Garbage(String),
    #[error("{extra} trailing bytes after a complete {what}")]
    TrailingBytes { what: &'static str, extra: usize },
    #[error("schema version {found}, this build speaks version {expected}")]
    WrongVersion { found: u32, expected: u32 },
    #[error("does not encode: {0}")]
    Encode(String),
}

fn decode_err(e: bincode::error::DecodeError) -> CodecError {
    match e {
        bincode::error::DecodeError::UnexpectedEnd { .. } => CodecError::Truncated(e.to_string()),
        other => CodecError::Garbage(other.to_string()),
    }
}

/// Encodes a value in floe's bincode configuration through the bus's own codec
/// ([`crate::wire`], implemented for every bus type by [`crate::schema_struct`] and
/// [`crate::schema_enum`]): the bytes serde writes ([`encode_serde`]), without its visitors.
/// Infallible for these types; the `Result` is the codec's signature.
pub fn encode<T: Wire>(value: &T) -> Result<Vec<u8>, CodecError> {
    // Most samples fit in the first block; a larger one (a journal) grows from there (from an
    // empty `Vec`, a 1 KiB plant truth took seven reallocations, ≈ 8 % of an in-process
    // mission).
    Ok(crate::wire::to_vec(value, ENCODE_BLOCK_B))
}

/// [`encode`] through serde and bincode: the reference the bus's codec is held to, and the
/// codec of a serde type that does not implement [`Wire`].
pub fn encode_serde<T: Serialize>(value: &T) -> Result<Vec<u8>, CodecError> {
    let mut out = VecOut(Vec::with_capacity(ENCODE_BLOCK_B));
    bincode::serde::encode_into_writer(value, &mut out, config())
        .map_err(|e| CodecError::Encode(e.to_string()))?;
    Ok(out.0)
}

/// The first allocation of an encoded sample \[B\].
const ENCODE_BLOCK_B: usize = 1024;

/// bincode output into a `Vec` the caller sized.
struct VecOut(Vec<u8>);

impl bincode::enc::write::Writer for VecOut {
    #[inline]
    fn write(&mut self, bytes: &[u8]) -> Result<(), bincode::error::EncodeError> {
        self.0.extend_from_slice(bytes);
        Ok(())
    }
}

/// Decodes a complete value; trailing bytes are an error. Through the bus's own codec, as
/// [`encode`]; [`decode_serde`] is the same through serde.
pub fn decode<T: Wire>(bytes: &[u8], what: &'static str) -> Result<T, CodecError> {
    check_size(bytes)?;
    let mut r = crate::wire::Reader::new(bytes);
    let value = T::get(&mut r)?;
    complete(bytes, r.position(), what)?;
    Ok(value)
}

/// [`decode`] through serde (see [`encode_serde`]).
pub fn decode_serde<T: DeserializeOwned>(
    bytes: &[u8],
    what: &'static str,
) -> Result<T, CodecError> {
    check_size(bytes)?;
    let (value, used) =
        bincode::serde::decode_from_slice::<T, _>(bytes, config()).map_err(decode_err)?;
    complete(bytes, used, what)?;
    Ok(value)
}

fn check_size(bytes: &[u8]) -> Result<(), CodecError> {
    if bytes.len() > MAX_SAMPLE_BYTES {
        return Err(CodecError::Oversized {
            len: bytes.len(),
            max: MAX_SAMPLE_BYTES,
        });
    }
    Ok(())
}

fn complete(bytes: &[u8], used: usize, what: &'static str) -> Result<(), CodecError> {
    if used != bytes.len() {
        return Err(CodecError::TrailingBytes {
            what,
            extra: bytes.len() - used,
        });
    }
    Ok(())
}

/// A type that travels on the bus: its name, the participant that sends it and its topic.
pub trait BusSample: Serialize + DeserializeOwned + Wire + Describe {
    /// The type name, as in the schema description.
    const NAME: &'static str;
    /// The participant that publishes it (second-to-last key segment).
    const SENDER: &'static str;
    /// The topic (last key segment).
    const TOPIC: &'static str;
    /// How often it is published.
    const RATE: &'static str;
}

/// The schema name carried in Zenoh's encoding field: `floe.<Type>.v<version>`.
pub fn encoding_schema(type_name: &str) -> String {
    // Concatenated, not `format!`: the in-process runner names every sample with it (the
    // formatting machinery was 4 % of an in-process mission).
    let mut digits = [0u8; 10];
    let mut i = digits.len();
    let mut v = SCHEMA_VERSION;
    loop {
        i -= 1;
        digits[i] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    let mut s = String::with_capacity(7 + type_name.len() + digits.len() - i);
    s.push_str("floe.");
    s.push_str(type_name);
    s.push_str(".v");
    s.extend(digits[i..].iter().map(|&d| d as char));
    s
}

/// The key expression of a topic: `floe/<session>/<participant>/<topic>`.
pub fn key(session: &str, participant: &str, topic: &str) -> String {
    format!("floe/{session}/{participant}/{topic}")
}

/// Serde for byte vectors as one block (`serialize_bytes` / `deserialize_byte_buf`) instead of
/// a sequence of `u8`s. Under floe's bincode configuration both are the same bytes on the
/// wire (a `u64` length, then the bytes), so the golden vectors and the Python codec are
/// unchanged; a block is copied at once instead of one byte per serde call. A 2 KiB envelope
/// decodes about 10× and encodes about 14× faster (0.47 against 4.95 µs, 0.26 against 3.62 µs,
/// `cargo run --release -p floe-schemas --example codec_bench`, one run on the 2-core machine).
pub mod bytes {
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::{Deserializer, Serializer};

    /// `#[serde(with = "crate::codec::bytes")]` on a `Vec<u8>` field.
    pub fn serialize<S: Serializer>(v: &[u8], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(v)
    }

    /// See [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
        d.deserialize_byte_buf(Block)
    }

    struct Block;

    impl<'de> Visitor<'de> for Block {
        type Value = Vec<u8>;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a byte array")
        }

        fn visit_bytes<E: Error>(self, v: &[u8]) -> Result<Vec<u8>, E> {
            Ok(v.to_vec())
        }

        fn visit_byte_buf<E: Error>(self, v: Vec<u8>) -> Result<Vec<u8>, E> {
            Ok(v)
        }

        /// Self-describing formats (JSON) write bytes as a sequence of numbers.
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<u8>, A::Error> {
            let mut v = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 16));
            while let Some(b) = seq.next_element()? {
                v.push(b);
            }
            Ok(v)
        }
    }
}

/// The envelope around every payload on the bus.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// [`SCHEMA_VERSION`] of the sender.
    pub schema_version: u32,
    /// The session (run) this sample belongs to; also the second key segment.
    pub session: String,
    /// The participant that sent it.
    pub sender: String,
    /// The topic it was sent on.
    pub topic: String,
    /// The lockstep tick it belongs to.
    pub tick: u64,
    /// Sim time of the tick, integer nanoseconds (tick × Δt, never a float sum).
    pub sim_time_ns: u64,
    /// Bit flags ([`FLAG_END_OF_RUN`]).
    pub flags: u32,
    /// The bincode bytes of the sample type.
    #[serde(with = "bytes")]
    pub payload: Vec<u8>,
}

impl Wire for Envelope {
    const MIN_BYTES: usize = 4 + 3 * 8 + 8 + 8 + 4 + 8;
    #[inline]
    fn put(&self, out: &mut Vec<u8>) {
        self.schema_version.put(out);
        self.session.put(out);
        self.sender.put(out);
        self.topic.put(out);
        self.tick.put(out);
        self.sim_time_ns.put(out);
        self.flags.put(out);
        self.payload.put(out);
    }
    #[inline]
    fn get(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Envelope {
            schema_version: Wire::get(r)?,
            session: Wire::get(r)?,
            sender: Wire::get(r)?,
            topic: Wire::get(r)?,
            tick: Wire::get(r)?,
            sim_time_ns: Wire::get(r)?,
            flags: Wire::get(r)?,
            payload: Wire::get(r)?,
        })
    }
}

impl Envelope {
    /// Encodes the envelope.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CodecError> {
        encode(self)
    }

    /// Decodes an envelope and checks its schema version (the first four bytes are read first,
    /// so a foreign version is reported as such even when the rest would not decode).
    pub fn from_bytes(bytes: &[u8]) -> Result<Envelope, CodecError> {
        if bytes.len() > MAX_SAMPLE_BYTES {
            return Err(CodecError::Oversized {
                len: bytes.len(),
                max: MAX_SAMPLE_BYTES,
            });
        }
        if bytes.len() < 4 {
            return Err(CodecError::Truncated(format!(
                "{} bytes, an envelope starts with a 4-byte schema version",
                bytes.len()
            )));
        }
        let version = u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
        if version != SCHEMA_VERSION {
            return Err(CodecError::WrongVersion {
                found: version,
                expected: SCHEMA_VERSION,
            });
        }
        decode(bytes, "envelope")
    }

    /// Decodes the payload as `T`.
    pub fn open<T: BusSample>(&self) -> Result<T, CodecError> {
        decode(&self.payload, T::NAME)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct AsSeq {
        a: u8,
        v: Vec<u8>,
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct AsBlock {
        a: u8,
        #[serde(with = "bytes")]
        v: Vec<u8>,
    }

    /// A byte block is the same bytes on the wire as a sequence of `u8` (bincode and JSON), so
    /// switching a field to [`bytes`] changes no golden vector; a short block is `Truncated`.
    #[test]
    fn encoding_schema_names_type_and_version() {
        assert_eq!(
            encoding_schema("PlantTruth"),
            format!("floe.PlantTruth.v{SCHEMA_VERSION}")
        );
    }

    #[test]
    fn byte_blocks_are_sequences_on_the_wire() {
        for v in [vec![], vec![7], (0..=255u8).collect::<Vec<_>>()] {
            let seq = encode_serde(&AsSeq { a: 1, v: v.clone() }).unwrap();
            let block = encode_serde(&AsBlock { a: 1, v: v.clone() }).unwrap();
            assert_eq!(seq, block);
            let back: AsBlock = decode_serde(&seq, "AsBlock").unwrap();
            assert_eq!(back.v, v);
            let json = serde_json::to_string(&AsBlock { a: 1, v: v.clone() }).unwrap();
            assert_eq!(json, serde_json::to_string(&AsSeq { a: 1, v }).unwrap());
            assert_eq!(serde_json::from_str::<AsBlock>(&json).unwrap().a, 1);
        }
        let mut short = encode_serde(&AsBlock {
            a: 1,
            v: vec![1, 2, 3],
        })
        .unwrap();
        short.pop();
        assert!(matches!(
            decode_serde::<AsBlock>(&short, "AsBlock"),
            Err(CodecError::Truncated(_))
        ));
    }
}
