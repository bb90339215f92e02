//! The run digest: SHA-256 over every sample of a run, ordered by tick and key.
//!
//! For each complete tick, in ascending order, and within it for each sample in ascending
//! `participant/topic` order, the hash absorbs: tick (u64 LE), the key suffix length (u64 LE)
//! and bytes, the flags (u32 LE), the payload length (u64 LE) and bytes. The session id is not
//! part of it, so two runs of the same scenario and seed compare in one line.

use sha2::{Digest as _, Sha256};
use std::collections::BTreeMap;

/// Incremental digest over ticks.
#[derive(Clone)]
pub struct RunDigest {
    /// `None` for a counting-only digest ([`RunDigest::counting_only`]).
    hasher: Option<Sha256>,
    samples: u64,
    ticks: u64,
}

impl Default for RunDigest {
    fn default() -> Self {
        RunDigest {
            hasher: Some(Sha256::new()),
            samples: 0,
            ticks: 0,
        }
    }
}

impl RunDigest {
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts samples and ticks without hashing them; [`RunDigest::hex`] is then empty. For a
    /// process that completes ticks only to forward them (the recorder's observer): the run's
    /// digest is the clock's, and SHA-256 without the CPU's SHA extensions was 10 % of the
    /// recorder process's CPU.
    pub fn counting_only() -> Self {
        RunDigest {
            hasher: None,
            samples: 0,
            ticks: 0,
        }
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
        match &mut self.hasher {
            Some(h) => {
                for (key, flags, payload) in samples {
                    h.update(tick.to_le_bytes());
                    h.update((key.len() as u64).to_le_bytes());
                    h.update(key.as_bytes());
                    h.update(flags.to_le_bytes());
                    h.update((payload.len() as u64).to_le_bytes());
                    h.update(payload);
                    self.samples += 1;
                }
            }
            None => self.samples += samples.into_iter().count() as u64,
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

    /// The hex digest (does not consume: the run can go on); empty for a counting-only one.
    pub fn hex(&self) -> String {
        self.hasher
            .as_ref()
            .map(|h| hex::encode(h.clone().finalize()))
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick(d: &mut RunDigest, t: u64) {
        let p = t.to_le_bytes();
        d.absorb_tick_iter(t, [("a/x", 0, &p[..]), ("b/y", 1, &p[..3])]);
    }

    #[test]
    fn counting_only_counts_like_the_full_digest_and_has_no_hex() {
        let (mut full, mut count) = (RunDigest::new(), RunDigest::counting_only());
        for t in 0..5 {
            tick(&mut full, t);
            tick(&mut count, t);
        }
        assert_eq!((full.samples(), full.ticks()), (10, 5));
        assert_eq!((count.samples(), count.ticks()), (10, 5));
        assert_eq!(full.hex().len(), 64);
        assert_eq!(count.hex(), "");
        let mut other = RunDigest::new();
        for t in 0..5 {
            tick(&mut other, 4 - t);
        }
        assert_ne!(
            full.hex(),
            other.hex(),
            "the order of ticks is part of the digest"
        );
    }
}
