//! The in-process run's files on a second core: the clock's thread copies each complete tick's
//! samples (key, encoding, payload) into a [`TickCopy`] and hands the [`RunWriter`] a batch of
//! them every [`WriterThread::BATCH`] ticks, so the CSV formatting, the bus log, the shadow
//! supervisor and the file writes (about 30 % of an in-process mission's time on one thread)
//! overlap the co-simulation instead of adding to every tick.
//!
//! The writer sees the same ticks in the same order as when it is the clock's own sink (a
//! distributed run, whose clock mostly waits on the bus, and `floe sweep`, whose jobs already
//! use both cores): the files are byte for byte the same. [`WriterThread::finish`] hands the
//! last ticks over, waits for them and gives the writer back, so a run that fails still has
//! every tick it completed on disk before its abort event and report are written.

use std::ops::Range;
use std::sync::mpsc::{sync_channel, SyncSender};
use std::thread::JoinHandle;

use anyhow::{Context, Result};
use floe_bus::{TickSamples, TickSink};

use crate::run::{RunWriter, SampleRef};

/// Copies of complete ticks: every sample's key, encoding and payload in one buffer.
#[derive(Default)]
pub(crate) struct TickCopy {
    bytes: Vec<u8>,
    /// (key, encoding, payload) of each sample, as ranges of `bytes`.
    samples: Vec<[Range<usize>; 3]>,
    /// (tick, its samples as a range of `samples`).
    ticks: Vec<(u64, Range<usize>)>,
}

impl TickCopy {
    fn with_capacity(ticks: usize) -> TickCopy {
        TickCopy {
            bytes: Vec::with_capacity(ticks * 2048),
            samples: Vec::with_capacity(ticks * 8),
            ticks: Vec::with_capacity(ticks),
        }
    }

    fn put(&mut self, b: &[u8]) -> Range<usize> {
        let start = self.bytes.len();
        self.bytes.extend_from_slice(b);
        start..self.bytes.len()
    }

    /// Appends one tick, its samples in the map's (key) order.
    pub(crate) fn push(&mut self, tick: u64, samples: &TickSamples) {
        let first = self.samples.len();
        for (key, s) in samples {
            let k = self.put(key.as_bytes());
            let e = self.put(s.encoding.as_bytes());
            let p = self.put(&s.payload);
            self.samples.push([k, e, p]);
        }
        self.ticks.push((tick, first..self.samples.len()));
    }

    pub(crate) fn len(&self) -> usize {
        self.ticks.len()
    }

    /// Each tick with its samples, in the order pushed.
    pub(crate) fn for_each(&self, mut f: impl FnMut(u64, &[SampleRef<'_>])) {
        let text = |r: &Range<usize>| {
            // Copied from `String`s, so always UTF-8.
            std::str::from_utf8(&self.bytes[r.clone()]).unwrap_or_default()
        };
        let mut refs: Vec<SampleRef<'_>> = Vec::with_capacity(16);
        for (tick, range) in &self.ticks {
            refs.clear();
            refs.extend(
                self.samples[range.clone()]
                    .iter()
                    .map(|[k, e, p]| SampleRef {
                        key: text(k),
                        encoding: text(e),
                        payload: &self.bytes[p.clone()],
                    }),
            );
            f(*tick, &refs);
        }
    }
}

/// The [`RunWriter`] on its own thread, fed through a bounded queue.
pub(crate) struct WriterThread {
    tx: Option<SyncSender<TickCopy>>,
    batch: TickCopy,
    handle: Option<JoinHandle<RunWriter>>,
}

impl WriterThread {
    /// Ticks per hand-off: each wakes the writer thread (a futex wake, costly in a VM).
    pub(crate) const BATCH: usize = 64;
    /// Batches queued before the clock's thread waits for the writer (bounds the memory).
    const QUEUE: usize = 8;

    pub(crate) fn start(mut writer: RunWriter) -> Result<WriterThread> {
        let (tx, rx) = sync_channel::<TickCopy>(Self::QUEUE);
        let handle = std::thread::Builder::new()
            .name("run-writer".into())
            .spawn(move || {
                for batch in rx {
                    batch.for_each(|tick, samples| writer.take_tick(tick, samples));
                }
                writer.flush();
                writer
            })
            .context("starting the run writer's thread")?;
        Ok(WriterThread {
            tx: Some(tx),
            batch: TickCopy::with_capacity(Self::BATCH),
            handle: Some(handle),
        })
    }

    fn hand_off(&mut self) {
        if self.batch.len() == 0 {
            return;
        }
        let batch = std::mem::replace(&mut self.batch, TickCopy::with_capacity(Self::BATCH));
        if let Some(tx) = &self.tx {
            if tx.send(batch).is_err() {
                // The thread is gone (it panicked): finish() says so.
                self.tx = None;
            }
        }
    }

    /// Hands the pending ticks over, waits until every one is written and flushed, and gives
    /// the writer back.
    pub(crate) fn finish(mut self) -> Result<RunWriter> {
        self.hand_off();
        self.tx.take();
        let h = self
            .handle
            .take()
            .context("the run writer was already finished")?;
        h.join().map_err(|p| {
            let why = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "no message".into());
            anyhow::anyhow!(
                "the run writer's thread panicked ({why}): timeseries.csv, events.jsonl and bus.log end early"
            )
        })
    }
}

impl TickSink for WriterThread {
    fn on_tick(&mut self, tick: u64, _sim_time_ns: u64, samples: &TickSamples) {
        if self.tx.is_some() {
            self.batch.push(tick, samples);
            if self.batch.len() >= Self::BATCH {
                self.hand_off();
            }
        }
    }

    /// As the writer's own ([`RunWriter`]'s `stop`): Ctrl-C or SIGTERM ends the run after the
    /// tick it completed.
    fn stop(&self) -> Option<String> {
        crate::launch::interrupt_reason()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use floe_bus::TickSample;

    fn sample(topic: &str, payload: &[u8]) -> TickSample {
        TickSample {
            sender: "p".into(),
            topic: topic.into(),
            encoding: format!("floe.{topic}.v1"),
            flags: 0,
            payload: payload.to_vec(),
        }
    }

    #[test]
    fn a_copy_gives_back_every_tick_and_sample_in_order() {
        let mut copy = TickCopy::with_capacity(2);
        let mut t0 = TickSamples::new();
        t0.insert("b/y".into(), sample("y", &[2, 3]));
        t0.insert("a/x".into(), sample("x", &[1]));
        let mut t1 = TickSamples::new();
        t1.insert("a/x".into(), sample("x", &[]));
        copy.push(7, &t0);
        copy.push(8, &t1);
        assert_eq!(copy.len(), 2);
        let mut seen = Vec::new();
        copy.for_each(|tick, s| {
            for r in s {
                seen.push((
                    tick,
                    r.key.to_string(),
                    r.encoding.to_string(),
                    r.payload.to_vec(),
                ));
            }
        });
        assert_eq!(
            seen,
            vec![
                (7, "a/x".into(), "floe.x.v1".into(), vec![1]),
                (7, "b/y".into(), "floe.y.v1".into(), vec![2, 3]),
                (8, "a/x".into(), "floe.x.v1".into(), vec![]),
            ]
        );
    }
}
