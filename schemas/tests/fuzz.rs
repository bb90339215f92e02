//! Property-based fuzzing of the wire codec: the sample decoder of every bus type and the
//! envelope check ([`Envelope::from_bytes`]: size limit, schema version, then the decode).
//!
//! Each target runs a fixed budget of cases from a fixed seed, so CI is deterministic and
//! cheap (2,000 cases per target, well under a second each in release). A longer run draws
//! other cases: `FLOE_FUZZ_CASES=200000 FLOE_FUZZ_SEED=7 cargo test --release -p floe-schemas
//! --test fuzz` (README, "Hardening").
//!
//! Properties: decoding arbitrary or mutated bytes never panics and never allocates beyond
//! the 1 MiB limit; whatever decodes re-encodes to exactly the same bytes (the encoding is
//! canonical, so a digest over payloads cannot be fooled by two spellings of one value); a
//! strict prefix of a valid sample is `Truncated`, extra bytes are `TrailingBytes`, another
//! version is `WrongVersion`, anything above the limit is `Oversized`.

use floe_schemas::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn config() -> Config {
    let cases = std::env::var("FLOE_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let seed = std::env::var("FLOE_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x0f10e_u64);
    Config {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Decodes `bytes` as the type named `name` (every bus sample type and the envelope) and
/// re-encodes what decoded.
fn decode_as(name: &str, bytes: &[u8]) -> Result<Vec<u8>, CodecError> {
    // Through bincode's own codec (the bus's) and through serde (the golden files'
    // reference): both must take the same bytes to the same bytes, or reject them alike.
    fn go<T>(b: &[u8], what: &'static str) -> Result<Vec<u8>, CodecError>
    where
        T: serde::Serialize + serde::de::DeserializeOwned + wire::Wire,
    {
        let native = decode::<T>(b, what).and_then(|v| encode(&v));
        let via_serde = decode_serde::<T>(b, what).and_then(|v| encode_serde(&v));
        same_outcome(what, &native, &via_serde);
        native
    }
    match name {
        "PlantTruth" => go::<PlantTruth>(bytes, "PlantTruth"),
        "SensorFrame" => go::<SensorFrame>(bytes, "SensorFrame"),
        "StateEstimate" => go::<StateEstimate>(bytes, "StateEstimate"),
        "ControlOutput" => go::<ControlOutput>(bytes, "ControlOutput"),
        "MissionStatus" => go::<MissionStatus>(bytes, "MissionStatus"),
        "StepGrant" => go::<StepGrant>(bytes, "StepGrant"),
        "TickJournal" => go::<TickJournal>(bytes, "TickJournal"),
        "OutputBatch" => go::<OutputBatch>(bytes, "OutputBatch"),
        "ChainValue" => go::<ChainValue>(bytes, "ChainValue"),
        "Envelope" => {
            let native = Envelope::from_bytes(bytes).and_then(|e| e.to_bytes());
            // The size and version checks come before the decoder; past them, serde's agrees.
            let header_ok = bytes.len() >= 4
                && bytes.len() <= MAX_SAMPLE_BYTES
                && bytes[..4] == SCHEMA_VERSION.to_le_bytes();
            if header_ok {
                let via_serde =
                    decode_serde::<Envelope>(bytes, "envelope").and_then(|e| encode_serde(&e));
                same_outcome("envelope", &native, &via_serde);
            }
            native
        }
        other => panic!("no decoder for {other}"),
    }
}

/// The native and the serde codec agree: the same bytes back, or the same kind of error.
fn same_outcome(
    what: &str,
    native: &Result<Vec<u8>, CodecError>,
    via_serde: &Result<Vec<u8>, CodecError>,
) {
    match (native, via_serde) {
        (Ok(a), Ok(b)) => assert_eq!(a, b, "{what}: the codecs re-encode differently"),
        (Err(a), Err(b)) => assert_eq!(
            std::mem::discriminant(a),
            std::mem::discriminant(b),
            "{what}: native error {a}, serde error {b}"
        ),
        _ => panic!("{what}: native {native:?}, serde {via_serde:?}"),
    }
}

fn golden_bytes() -> Vec<(&'static str, Vec<u8>)> {
    golden::all().into_iter().map(|(n, b, _)| (n, b)).collect()
}

/// One edit of a valid sample: overwrite, insert, delete, truncate, append, or set a u64
/// (a length prefix, say) to a large value.
#[derive(Debug, Clone)]
enum Edit {
    Set(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Truncate(usize),
    Append(Vec<u8>),
    BigLen(usize, u64),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Insert(i, b)),
        any::<usize>().prop_map(Edit::Delete),
        any::<usize>().prop_map(Edit::Truncate),
        proptest::collection::vec(any::<u8>(), 1..16).prop_map(Edit::Append),
        (
            any::<usize>(),
            prop_oneof![Just(u64::MAX), Just(1u64 << 32), 1u64 << 20..1u64 << 40]
        )
            .prop_map(|(i, v)| Edit::BigLen(i, v)),
    ]
}

fn apply(bytes: &mut Vec<u8>, e: &Edit) {
    let n = bytes.len();
    match e {
        Edit::Set(i, b) if n > 0 => bytes[i % n] = *b,
        Edit::Insert(i, b) => bytes.insert(i % (n + 1), *b),
        Edit::Delete(i) if n > 0 => {
            bytes.remove(i % n);
        }
        Edit::Truncate(i) => bytes.truncate(i % (n + 1)),
        Edit::Append(x) => bytes.extend_from_slice(x),
        Edit::BigLen(i, v) if n >= 8 => {
            let at = i % (n - 7);
            bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
        }
        _ => {}
    }
}

proptest! {
    #![proptest_config(config())]

    /// Arbitrary bytes, with and without a valid version prefix, through every decoder.
    #[test]
    fn arbitrary_bytes_never_panic_and_decoded_values_are_canonical(
        versioned in any::<bool>(),
        body in proptest::collection::vec(any::<u8>(), 0..600),
    ) {
        let mut bytes = if versioned { SCHEMA_VERSION.to_le_bytes().to_vec() } else { vec![] };
        bytes.extend_from_slice(&body);
        for (name, _) in golden_bytes() {
            if let Ok(again) = decode_as(name, &bytes) {
                prop_assert_eq!(&again, &bytes, "{} decoded but is not canonical", name);
            }
        }
    }

    /// Up to four edits of a valid sample of each type: no panic; what still decodes is
    /// canonical; truncation and appended bytes are the typed errors they must be.
    #[test]
    fn mutated_valid_samples_are_typed_errors_or_canonical(
        which in 0usize..8,
        edits in proptest::collection::vec(edit(), 1..5),
    ) {
        let (name, valid) = golden_bytes().swap_remove(which);
        let mut bytes = valid.clone();
        for e in &edits {
            apply(&mut bytes, e);
        }
        match decode_as(name, &bytes) {
            Ok(again) => prop_assert_eq!(&again, &bytes, "{} decoded but is not canonical", name),
            Err(CodecError::Encode(e)) => prop_assert!(false, "{name}: decoded value does not encode: {e}"),
            Err(_) => {}
        }
        // The classic cases, on the unedited sample.
        if let Some(Edit::Truncate(i)) = edits.first() {
            let cut = i % valid.len();
            let r = decode_as(name, &valid[..cut]);
            let truncated = matches!(r, Err(CodecError::Truncated(_)));
            prop_assert!(truncated, "{} cut to {} of {} bytes: {:?}", name, cut, valid.len(), r);
        }
        if let Some(Edit::Append(x)) = edits.first() {
            let mut long = valid.clone();
            long.extend_from_slice(x);
            let r = decode_as(name, &long);
            let trailing = matches!(r, Err(CodecError::TrailingBytes { extra, .. }) if extra == x.len());
            prop_assert!(trailing, "{} with {} bytes appended: {:?}", name, x.len(), r);
        }
    }

    /// Every envelope round-trips; another version is refused before the body is looked at;
    /// anything above the limit is refused before decoding.
    #[test]
    fn envelopes_round_trip_and_the_check_refuses_version_and_size(
        session in "[ -~]{0,24}",
        sender in "[a-z0-9_-]{0,16}",
        topic in "[a-z0-9_-]{0,16}",
        tick in any::<u64>(),
        sim_time_ns in any::<u64>(),
        flags in any::<u32>(),
        payload in proptest::collection::vec(any::<u8>(), 0..300),
        version in any::<u32>(),
        excess in 1usize..64,
    ) {
        let e = Envelope {
            schema_version: SCHEMA_VERSION,
            session, sender, topic, tick, sim_time_ns, flags, payload,
        };
        let b = e.to_bytes().unwrap();
        prop_assert_eq!(Envelope::from_bytes(&b).unwrap(), e.clone());
        let mut other = b.clone();
        other[..4].copy_from_slice(&version.to_le_bytes());
        let r = Envelope::from_bytes(&other);
        if version == SCHEMA_VERSION {
            prop_assert_eq!(r.unwrap(), e);
        } else {
            prop_assert_eq!(r.unwrap_err(), CodecError::WrongVersion { found: version, expected: SCHEMA_VERSION });
        }
        let mut big = b;
        big.resize(MAX_SAMPLE_BYTES + excess, 0);
        prop_assert_eq!(
            Envelope::from_bytes(&big).unwrap_err(),
            CodecError::Oversized { len: MAX_SAMPLE_BYTES + excess, max: MAX_SAMPLE_BYTES }
        );
    }
}
