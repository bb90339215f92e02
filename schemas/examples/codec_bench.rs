//! The wire codec, floe's own (`floe_schemas::wire`) against serde's through bincode, and byte
//! payloads as one block against a sequence of `u8`s, measured in one run:
//! `cargo run --release -p floe-schemas --example codec_bench`.
//!
//! All are the same bytes on the wire (`floe_schemas::codec::bytes`); this prints what
//! floe's codec (the bus's), serde with the payload as one block and
//! serde with it as a sequence cost when encoding and decoding an envelope with a 2 KiB
//! payload (a sensor frame is of that order), a plant truth of a thesis tick, and a 600 KiB
//! tick journal.

use std::time::Instant;

use floe_schemas::{
    decode, decode_serde, encode, encode_serde, golden, Envelope, PlantTruth, TickJournal,
    SCHEMA_VERSION,
};
use serde::{Deserialize, Serialize};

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
    let dec_native = time(n, || Envelope::from_bytes(&bytes).unwrap().payload.len());
    let dec_block = time(n, || {
        decode_serde::<Envelope>(&bytes, "envelope")
            .unwrap()
            .payload
            .len()
    });
    let dec_seq = time(n, || {
        decode_serde::<SeqEnvelope>(&bytes, "envelope")
            .unwrap()
            .payload
            .len()
    });
    let enc_native = time(n, || env.to_bytes().unwrap().len());
    let enc_block = time(n, || encode_serde(&env).unwrap().len());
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
    let dec_truth_native = time(n, || {
        decode::<PlantTruth>(&tbytes, "PlantTruth")
            .unwrap()
            .substeps
            .len()
    });
    let dec_truth_serde = time(n, || {
        decode_serde::<PlantTruth>(&tbytes, "PlantTruth")
            .unwrap()
            .substeps
            .len()
    });
    let enc_truth_native = time(n, || encode(&truth).unwrap().len());
    let enc_truth_serde = time(n, || encode_serde(&truth).unwrap().len());

    let mut journal = golden::tick_journal();
    let tick = journal.ticks[0].clone();
    journal.ticks = (0..300).map(|_| tick.clone()).collect();
    for t in &mut journal.ticks {
        t.samples[0].payload = vec![3; 2048];
    }
    let jbytes = encode(&journal).unwrap();
    let dec_journal = time(200, || {
        decode::<TickJournal>(&jbytes, "TickJournal")
            .unwrap()
            .ticks
            .len()
    });
    let dec_journal_serde = time(200, || {
        decode_serde::<TickJournal>(&jbytes, "TickJournal")
            .unwrap()
            .ticks
            .len()
    });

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
