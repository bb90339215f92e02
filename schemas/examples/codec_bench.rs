//! Byte payloads as one block against a sequence of `u8`s, measured in one run:
//! `cargo run --release -p floe-schemas --example codec_bench`.
//!
//! Both are the same bytes on the wire (`floe_schemas::codec::bytes`); this prints what the
//! block saves when encoding and decoding an envelope with a 2 KiB payload (a sensor frame is
//! of that order) and a 600 KiB tick journal.

use std::time::Instant;

use floe_schemas::{decode, encode, golden, Envelope, TickJournal, SCHEMA_VERSION};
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
    let seq: SeqEnvelope = decode(&bytes, "envelope").unwrap();
    assert_eq!(bytes, encode(&seq).unwrap(), "the same bytes on the wire");
    let n = 100_000;
    let dec_block = time(n, || Envelope::from_bytes(&bytes).unwrap().payload.len());
    let dec_seq = time(n, || {
        decode::<SeqEnvelope>(&bytes, "envelope")
            .unwrap()
            .payload
            .len()
    });
    let enc_block = time(n, || env.to_bytes().unwrap().len());
    let enc_seq = time(n, || encode(&seq).unwrap().len());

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

    println!("| 2 KiB envelope | block | sequence | ratio |");
    println!("|---|---|---|---|");
    println!(
        "| decode | {:.2} µs | {:.2} µs | {:.1}× |",
        dec_block * 1e6,
        dec_seq * 1e6,
        dec_seq / dec_block
    );
    println!(
        "| encode | {:.2} µs | {:.2} µs | {:.1}× |",
        enc_block * 1e6,
        enc_seq * 1e6,
        enc_seq / enc_block
    );
    println!(
        "tick journal of {} KiB: decode {:.0} µs",
        jbytes.len() / 1024,
        dec_journal * 1e6
    );
}
