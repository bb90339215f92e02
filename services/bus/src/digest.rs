//! The run digest: XXH3-128 over every sample of a run, ordered by tick and key.
//!
//! For each complete tick, in ascending order, and within it for each sample in ascending
//! `participant/topic` order, the hash absorbs: tick (u64 LE), the key suffix length (u64 LE)
//! and bytes, the flags (u32 LE), the payload length (u64 LE) and bytes. The session id is not
//! part of it, so two runs of the same scenario and seed compare in one line. The hex form is
//! XXH3-128's canonical one (the high 64 bits first), as `xxhsum -H2` and Python's
//! `xxhash.xxh3_128_hexdigest` print it for the same bytes.
//!
//! The digest tells runs apart; it is not a signature. XXH3-128 (non-cryptographic, 128 bits)
//! replaced SHA-256 here: a thesis mission hashes ≈ 2 kB a tick, and SHA-256 (with the CPU's
//! SHA extensions) was 7–9 % of an in-process run's stepping thread; XXH3 over the tick's bytes
//! in one write costs about a sixth of it (docs/performance.md, 2026-12-24 22:00–00:00 UTC).

use std::collections::BTreeMap;
use twox_hash::XxHash3_128;

/// Incremental digest over ticks.
#[derive(Clone)]
pub struct RunDigest {
    /// `None` for a counting-only digest ([`RunDigest::counting_only`]).
    hasher: Option<XxHash3_128>,
    /// One tick's bytes, handed to the hasher in one write: its per-write cost, not its
    /// throughput, was most of what six small writes a sample cost.
    tick_bytes: Vec<u8>,
    samples: u64,
    ticks: u64,
}

impl Default for RunDigest {
    fn default() -> Self {
        RunDigest {
            hasher: Some(XxHash3_128::new()),
            tick_bytes: Vec::new(),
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
    /// digest is the clock's.
    pub fn counting_only() -> Self {
        RunDigest {
            hasher: None,
            tick_bytes: Vec::new(),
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
                let b = &mut self.tick_bytes;
                b.clear();
                for (key, flags, payload) in samples {
                    lay_out(b, tick, key, flags, payload);
                    self.samples += 1;
                }
                h.write(b);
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

    /// The hex digest, 32 digits (does not consume: the run can go on); empty for a
    /// counting-only one.
    pub fn hex(&self) -> String {
        self.hasher
            .as_ref()
            .map(|h| format!("{:032x}", h.finish_128()))
            .unwrap_or_default()
    }
}

/// Appends one sample's bytes as the module doc lays them out.
fn lay_out(b: &mut Vec<u8>, tick: u64, key: &str, flags: u32, payload: &[u8]) {
    b.extend_from_slice(&tick.to_le_bytes());
    b.extend_from_slice(&(key.len() as u64).to_le_bytes());
    b.extend_from_slice(key.as_bytes());
    b.extend_from_slice(&flags.to_le_bytes());
    b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    b.extend_from_slice(payload);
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
        assert_eq!(full.hex().len(), 32);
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

    /// The hex form is XXH3-128's canonical one: the reference vector of the empty input
    /// (xxHash's own sanity tests), and the bytes of one sample laid out as the module doc
    /// says, hashed in one piece, give the digest of that sample.
    #[test]
    fn the_digest_is_xxh3_128_of_the_documented_bytes() {
        assert_eq!(RunDigest::new().hex(), "99aa06d3014798d86001c324468d497f");
        let mut d = RunDigest::new();
        d.absorb_tick_iter(7, [("plant/truth", 2, &[1u8, 2, 3][..])]);
        let mut bytes = Vec::new();
        bytes.extend_from_slice(&7u64.to_le_bytes());
        bytes.extend_from_slice(&11u64.to_le_bytes());
        bytes.extend_from_slice(b"plant/truth");
        bytes.extend_from_slice(&2u32.to_le_bytes());
        bytes.extend_from_slice(&3u64.to_le_bytes());
        bytes.extend_from_slice(&[1, 2, 3]);
        assert_eq!(d.hex(), format!("{:032x}", XxHash3_128::oneshot(&bytes)));
    }

    /// A tick's samples in one write or each tick's bytes split across writes: the stream,
    /// not how it was cut, makes the digest (the streaming hasher's buffering is exact). The
    /// layout itself is checked against literal bytes in the test above.
    #[test]
    fn the_digest_is_over_the_stream_of_ticks() {
        let mut d = RunDigest::new();
        let mut all = Vec::new();
        for t in 0..40u64 {
            let p: Vec<u8> = (0..(t * 37 % 300) as u8).collect();
            d.absorb_tick_iter(t, [("a/x", 0, &p[..]), ("b/y", 1, &p[..p.len() / 2])]);
            lay_out(&mut all, t, "a/x", 0, &p);
            lay_out(&mut all, t, "b/y", 1, &p[..p.len() / 2]);
        }
        assert_eq!(d.hex(), format!("{:032x}", XxHash3_128::oneshot(&all)));
        assert_eq!((d.samples(), d.ticks()), (80, 40));
    }
}
