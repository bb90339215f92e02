//! The checked-in contract (schema.json, golden vectors) matches the Rust types, and the codec
//! rejects bad bytes with typed errors. Regenerate after a deliberate change with
//! `FLOE_BLESS=1 cargo test --release -p floe-schemas`.

use floe_schemas::*;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bless() -> bool {
    std::env::var_os("FLOE_BLESS").is_some()
}

#[test]
fn schema_description_is_up_to_date() {
    let path = root().join("schema.json");
    let fresh = description_json();
    if bless() {
        std::fs::write(&path, &fresh).unwrap();
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == fresh,
        "schemas/schema.json is stale: regenerate with FLOE_BLESS=1 cargo test --release -p floe-schemas"
    );
}

#[test]
fn golden_vectors_are_up_to_date_and_round_trip() {
    let dir = root().join("golden");
    for (name, bytes, value) in golden::all() {
        let bin = dir.join(format!("{name}.bin"));
        let js = dir.join(format!("{name}.json"));
        if bless() {
            std::fs::write(&bin, &bytes).unwrap();
            std::fs::write(&js, serde_json::to_string_pretty(&value).unwrap() + "\n").unwrap();
        }
        let on_disk = std::fs::read(&bin).unwrap_or_default();
        assert_eq!(
            on_disk, bytes,
            "golden/{name}.bin is stale (FLOE_BLESS=1 to regenerate)"
        );
        let on_disk_json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&js).unwrap_or_default()).unwrap();
        assert_eq!(on_disk_json, value, "golden/{name}.json is stale");
    }
    // Decode and re-encode each: byte-for-byte identical, through bincode's own codec (the
    // bus's) and through serde (the golden files' reference), in every combination.
    fn rt<T>(b: &[u8]) -> Vec<u8>
    where
        T: serde::Serialize + serde::de::DeserializeOwned + wire::Wire,
    {
        let native = decode::<T>(b, "golden").unwrap();
        let via_serde = decode_serde::<T>(b, "golden").unwrap();
        let again = encode(&native).unwrap();
        assert_eq!(
            encode(&via_serde).unwrap(),
            again,
            "serde-decoded, encoded natively"
        );
        assert_eq!(
            encode_serde(&native).unwrap(),
            again,
            "decoded natively, encoded by serde"
        );
        again
    }
    for (name, bytes, _) in golden::all() {
        let again = match name {
            "PlantTruth" => rt::<PlantTruth>(&bytes),
            "SensorFrame" => rt::<SensorFrame>(&bytes),
            "StateEstimate" => rt::<StateEstimate>(&bytes),
            "ControlOutput" => rt::<ControlOutput>(&bytes),
            "MissionStatus" => rt::<MissionStatus>(&bytes),
            "StepGrant" => rt::<StepGrant>(&bytes),
            "TickJournal" => rt::<TickJournal>(&bytes),
            "OutputBatch" => rt::<OutputBatch>(&bytes),
            "ChainValue" => rt::<ChainValue>(&bytes),
            "Envelope" => rt::<Envelope>(&bytes),
            other => panic!("golden vector {other} has no round-trip case"),
        };
        assert_eq!(again, bytes, "{name} does not round-trip");
    }
}

#[test]
fn every_described_sample_has_a_golden_vector() {
    let names: Vec<&str> = golden::all().iter().map(|g| g.0).collect();
    for s in description().samples {
        assert!(names.contains(&s.name), "no golden vector for {}", s.name);
    }
}

/// Wire layout is what the description promises: fixed-width little-endian, no varints.
#[test]
fn envelope_layout_is_fixint_little_endian() {
    let env = golden::envelope();
    let b = env.to_bytes().unwrap();
    assert_eq!(&b[0..4], &SCHEMA_VERSION.to_le_bytes());
    assert_eq!(&b[4..12], &(env.session.len() as u64).to_le_bytes());
    assert_eq!(&b[12..12 + env.session.len()], env.session.as_bytes());
}

#[test]
fn bad_bytes_are_typed_errors() {
    let good = golden::envelope().to_bytes().unwrap();
    // Garbage: a valid version then nonsense lengths.
    let mut garbage = SCHEMA_VERSION.to_le_bytes().to_vec();
    garbage.extend_from_slice(&[0xff; 40]);
    assert!(matches!(
        Envelope::from_bytes(&garbage),
        Err(CodecError::Garbage(_)) | Err(CodecError::Truncated(_))
    ));
    // Truncated.
    for cut in [0, 3, 10, good.len() / 2, good.len() - 1] {
        let e = Envelope::from_bytes(&good[..cut]).unwrap_err();
        assert!(matches!(e, CodecError::Truncated(_)), "cut at {cut}: {e:?}");
    }
    // Trailing bytes.
    let mut long = good.clone();
    long.push(0);
    assert!(matches!(
        Envelope::from_bytes(&long),
        Err(CodecError::TrailingBytes { .. })
    ));
    // Wrong version.
    let mut v2 = good.clone();
    v2[0..4].copy_from_slice(&(SCHEMA_VERSION + 1).to_le_bytes());
    assert_eq!(
        Envelope::from_bytes(&v2).unwrap_err(),
        CodecError::WrongVersion {
            found: SCHEMA_VERSION + 1,
            expected: SCHEMA_VERSION
        }
    );
    // Oversized.
    let big = vec![0u8; MAX_SAMPLE_BYTES + 1];
    assert!(matches!(
        Envelope::from_bytes(&big),
        Err(CodecError::Oversized { .. })
    ));
    // A payload of the wrong type.
    let env = golden::envelope();
    assert!(env.open::<PlantTruth>().is_err());
    assert_eq!(env.open::<StepGrant>().unwrap(), golden::step_grant());
}
