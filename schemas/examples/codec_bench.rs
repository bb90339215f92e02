//! The wire codec, floe's own (`floe_schemas::wire`) against serde's through bincode, and byte
//! payloads as one block against a sequence of `u8`s, measured in one run:
//! `cargo run --release -p floe-schemas --example codec_bench`.
//!
//! All are the same bytes on the wire (`floe_schemas::codec::bytes`); this prints what
//! floe's codec (the bus's), serde with the payload as one block and
//! serde with it as a sequence cost when encoding and decoding an envelope with a 2 KiB
//! payload (a sensor frame is of that order), a plant truth of a thesis tick, and a 600 KiB
//! tick journal.

use std::hint::black_box;
use std::time::Instant;

use floe_schemas::wire::Wire;
use floe_schemas::{
    decode, decode_serde, encode, encode_serde, golden, Envelope, PlantTruth, TickJournal,
    SCHEMA_VERSION,
};
use serde::{de::DeserializeOwned, Deserialize, Serialize};

/// The envelope's layout with its payload as a plain `Vec<u8>` (a sequence of `u8`s).
#[derive(Serialize, Deserialize)]
struct SeqEnvelope {
    schema_version: u32,
    session: String,
    sender: String,
    topic: String,
    tick: u64,
    sim_time_ns: u64,
    flags: u32,
    payload: Vec<u8>,
}

/// Mean seconds per decode of `bytes` as `T` over `n` calls: floe's codec, serde's.
fn decode_both<T: Wire + DeserializeOwned>(n: u32, bytes: &[u8]) -> (f64, f64) {
    let native = time(n, || {
        black_box(decode::<T>(bytes, "bench").unwrap());
        1
    });
    let via_serde = time(n, || {
        black_box(decode_serde::<T>(bytes, "bench").unwrap());
        1
    });
    (native, via_serde)
}

/// Mean seconds per encode of `v` over `n` calls: floe's codec, serde's.
fn encode_both<T: Wire + Serialize>(n: u32, v: &T) -> (f64, f64) {
    (
        time(n, || encode(v).unwrap().len()),
        time(n, || encode_serde(v).unwrap().len()),
    )
}

/// Mean seconds per call of `f` over `n` calls.
fn time(n: u32, mut f: impl FnMut() -> usize) -> f64 {
    let mut sink = 0;
    let t = Instant::now();
    for _ in 0..n {
        sink += f();
    }
    std::hint::black_box(sink);
    t.elapsed().as_secs_f64() / f64::from(n)
}

fn main() {
    let payload: Vec<u8> = (0..2048u32).map(|i| i as u8).collect();
    let env = Envelope {
        schema_version: SCHEMA_VERSION,
        session: "bench".into(),
        sender: "sensors".into(),
        topic: "frame".into(),
        tick: 7,
        sim_time_ns: 280_000_000,
        flags: 0,
        payload,
    };
    let bytes = env.to_bytes().unwrap();
    // The same bytes read as a sequence of `u8`s, and written back unchanged.
    let seq: SeqEnvelope = decode_serde(&bytes, "envelope").unwrap();
    assert_eq!(
        bytes,
        encode_serde(&seq).unwrap(),
        "the same bytes on the wire"
    );
    let n = 100_000;
    let (dec_native, dec_block) = decode_both::<Envelope>(n, &bytes);
    let dec_seq = time(n, || {
        black_box(decode_serde::<SeqEnvelope>(&bytes, "envelope").unwrap());
        1
    });
    let (enc_native, enc_block) = encode_both(n, &env);
    let enc_seq = time(n, || encode_serde(&seq).unwrap().len());

    // A plant truth with the four sub-steps of a thesis tick (the largest per-tick sample).
    let mut truth = golden::plant_truth();
    let sub = truth.substeps[0].clone();
    truth.substeps = vec![sub; 4];
    let tbytes = encode(&truth).unwrap();
    assert_eq!(
        tbytes,
        encode_serde(&truth).unwrap(),
        "the same bytes on the wire"
    );
    let (dec_truth_native, dec_truth_serde) = decode_both::<PlantTruth>(n, &tbytes);
    let (enc_truth_native, enc_truth_serde) = encode_both(n, &truth);

    let mut journal = golden::tick_journal();
    let tick = journal.ticks[0].clone();
    journal.ticks = (0..300).map(|_| tick.clone()).collect();
    for t in &mut journal.ticks {
        t.samples[0].payload = vec![3; 2048];
    }
    let jbytes = encode(&journal).unwrap();
    let (dec_journal, dec_journal_serde) = decode_both::<TickJournal>(200, &jbytes);

    let us = |x: f64| format!("{:.2} µs", x * 1e6);
    println!("| 2 KiB envelope | floe's codec (`wire`, the bus's) | serde, block | serde, sequence | serde block ÷ floe's |");
    println!("|---|---|---|---|---|");
    for (what, native, block, seq) in [
        ("decode", dec_native, dec_block, dec_seq),
        ("encode", enc_native, enc_block, enc_seq),
    ] {
        println!(
            "| {what} | {} | {} | {} | {:.1}× |",
            us(native),
            us(block),
            us(seq),
            block / native
        );
    }
    println!();
    println!(
        "| PlantTruth, 4 sub-steps ({} B) | floe's codec (`wire`, the bus's) | serde | serde ÷ floe's |",
        tbytes.len()
    );
    println!("|---|---|---|---|");
    for (what, native, via_serde) in [
        ("decode", dec_truth_native, dec_truth_serde),
        ("encode", enc_truth_native, enc_truth_serde),
    ] {
        println!(
            "| {what} | {} | {} | {:.1}× |",
            us(native),
            us(via_serde),
            via_serde / native
        );
    }
    println!();
    println!(
        "tick journal of {} KiB: decode {:.0} µs (serde {:.0} µs)",
        jbytes.len() / 1024,
        dec_journal * 1e6,
        dec_journal_serde * 1e6
    );
}
