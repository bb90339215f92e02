//! The run digest: SHA-256 over every sample of a run, ordered by tick and key.
//!
//! For each complete tick, in ascending order, and within it for each sample in ascending
//! `participant/topic` order, the hash absorbs: tick (u64 LE), the key suffix length (u64 LE)
//! and bytes, the flags (u32 LE), the payload length (u64 LE) and bytes. The session id is not
//! part of it, so two runs of the same scenario and seed compare in one line.

use sha2::{Digest as _, Sha256};
use std::collections::BTreeMap;

/// Incremental digest over ticks.
#[derive(Clone, Default)]
pub struct RunDigest {
    hasher: Sha256,
    samples: u64,
    ticks: u64,
}

impl RunDigest {
    pub fn new() -> Self {
        Self::default()
    }

    /// Absorbs one complete tick; `samples` maps `participant/topic` to (flags, payload).
    pub fn absorb_tick(&mut self, tick: u64, samples: &BTreeMap<String, (u32, Vec<u8>)>) {
        self.absorb_tick_iter(
            tick,
            samples
                .iter()
                .map(|(k, (f, p))| (k.as_str(), *f, p.as_slice())),
        );
    }

    /// Absorbs one complete tick from (key, flags, payload) in ascending key order — the same
    /// bytes as [`RunDigest::absorb_tick`], without building a map (the clock's hot path).
    pub fn absorb_tick_iter<'a>(
        &mut self,
        tick: u64,
        samples: impl IntoIterator<Item = (&'a str, u32, &'a [u8])>,
    ) {
        for (key, flags, payload) in samples {
            self.hasher.update(tick.to_le_bytes());
            self.hasher.update((key.len() as u64).to_le_bytes());
            self.hasher.update(key.as_bytes());
            self.hasher.update(flags.to_le_bytes());
            self.hasher.update((payload.len() as u64).to_le_bytes());
            self.hasher.update(payload);
            self.samples += 1;
        }
        self.ticks += 1;
    }

    /// Samples absorbed so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Ticks absorbed so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The hex digest (does not consume: the run can go on).
    pub fn hex(&self) -> String {
        hex::encode(self.hasher.clone().finalize())
    }
}
