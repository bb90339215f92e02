//! The in-process run's sinks on other cores: the run writer (`timeseries.csv`, `events.jsonl`,
//! `bus.log`, the report's metrics) and the Rerun recorder, each on its own thread. The
//! clock's thread copies each complete tick's samples (key, encoding, payload) once into a
//! [`TickCopy`] and hands both threads the same batch of [`SinkThreads::BATCH`] ticks through
//! bounded queues, so formatting, the shadow supervisor, the file writes and the recording
//! (about 30 % of an in-process mission's time on one thread for the files alone) overlap the
//! co-simulation instead of adding to every tick, and each thread wakes once per batch.
//!
//! The sinks see the same ticks in the same order as when they are the clock's own (a
//! distributed run, whose clock mostly waits on the bus, and `floe sweep`, whose jobs already
//! use both cores), so the files are byte for byte the same. The samples themselves stay on
//! the clock's thread and are freed there, where they were allocated: handing them over made
//! every allocation of the co-simulation a fresh, cold block and cost more than copying the
//! ≈ 2 kB of a tick. [`SinkThreads::finish`] hands the last ticks over and waits for both, so
//! a run that fails still has every tick it completed on disk before its abort event and
//! report are written.

use std::ops::Range;
use std::sync::mpsc::{sync_channel, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

use anyhow::{Context, Result};
use floe_bus::{SampleView, TickSamples, TickSink};
use floe_recorder::Recorder;

use crate::run::{RunWriter, SampleRef};

/// Copies of complete ticks: every sample's key and encoding in one text buffer, its payload
/// in one byte buffer.
#[derive(Default)]
pub(crate) struct TickCopy {
    /// Keys and encodings: text, so a range of it is a `&str` without a UTF-8 check (which
    /// was 4 % of each sink thread's instructions when they shared the payloads' buffer).
    text: String,
    bytes: Vec<u8>,
    /// (key, encoding) as ranges of `text` and the payload as a range of `bytes`, of each
    /// sample.
    samples: Vec<[Range<usize>; 3]>,
    /// (tick, sim time [ns], its samples as a range of `samples`).
    ticks: Vec<(u64, u64, Range<usize>)>,
}

impl TickCopy {
    fn with_capacity(ticks: usize) -> TickCopy {
        TickCopy {
            text: String::with_capacity(ticks * 256),
            bytes: Vec::with_capacity(ticks * 2048),
            samples: Vec::with_capacity(ticks * 8),
            ticks: Vec::with_capacity(ticks),
        }
    }

    fn put_text(&mut self, t: &str) -> Range<usize> {
        let start = self.text.len();
        self.text.push_str(t);
        start..self.text.len()
    }

    /// Appends one tick, its samples in their (key) order.
    fn push(&mut self, tick: u64, sim_time_ns: u64, samples: &[SampleView<'_>]) {
        let first = self.samples.len();
        for s in samples {
            let k = self.put_text(s.key);
            let e = self.put_text(s.encoding);
            let start = self.bytes.len();
            self.bytes.extend_from_slice(s.payload);
            self.samples.push([k, e, start..self.bytes.len()]);
        }
        self.ticks
            .push((tick, sim_time_ns, first..self.samples.len()));
    }

    fn len(&self) -> usize {
        self.ticks.len()
    }

    /// Each tick (tick, sim time [ns], its samples in key order), in the order pushed.
    fn for_each(&self, mut f: impl FnMut(u64, u64, &[SampleRef<'_>])) {
        let mut refs: Vec<SampleRef<'_>> = Vec::with_capacity(16);
        for (tick, ns, range) in &self.ticks {
            refs.clear();
            refs.extend(
                self.samples[range.clone()]
                    .iter()
                    .map(|[k, e, p]| SampleRef {
                        // Ranges of whole `&str`s pushed: always on character boundaries.
                        key: &self.text[k.clone()],
                        encoding: &self.text[e.clone()],
                        payload: &self.bytes[p.clone()],
                    }),
            );
            f(*tick, *ns, &refs);
        }
    }
}

/// One sink on its own thread: it takes each batch in turn and is given back by [`join`].
///
/// [`join`]: SinkThread::join
struct SinkThread<S> {
    tx: Option<SyncSender<Arc<TickCopy>>>,
    handle: Option<JoinHandle<S>>,
}

impl<S: Send + 'static> SinkThread<S> {
    fn start(
        name: &str,
        mut sink: S,
        mut take: impl FnMut(&mut S, &TickCopy) + Send + 'static,
    ) -> Result<SinkThread<S>> {
        let (tx, rx) = sync_channel::<Arc<TickCopy>>(SinkThreads::QUEUE);
        let handle = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                for batch in rx {
                    take(&mut sink, &batch);
                }
                sink
            })
            .with_context(|| format!("starting the {name} thread"))?;
        Ok(SinkThread {
            tx: Some(tx),
            handle: Some(handle),
        })
    }

    fn send(&mut self, batch: &Arc<TickCopy>) {
        if let Some(tx) = &self.tx {
            if tx.send(batch.clone()).is_err() {
                // The thread is gone (it panicked): join() says so.
                self.tx = None;
            }
        }
    }

    /// Waits until the thread has taken every batch sent; `Err` with the panic's message.
    fn join(mut self) -> Result<S, String> {
        self.tx.take();
        let h = self.handle.take().ok_or("already joined")?;
        h.join().map_err(|p| {
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "no message".into())
        })
    }
}

/// The in-process run's sinks: the run writer, and the recorder when the run records, each
/// on its own thread, fed one copy of every tick.
pub(crate) struct SinkThreads {
    batch: TickCopy,
    writer: SinkThread<RunWriter>,
    recorder: Option<SinkThread<Recorder>>,
}

impl SinkThreads {
    /// Ticks per hand-off: each wakes the sinks' threads (a futex wake, costly in a VM).
    pub(crate) const BATCH: usize = 64;
    /// Batches queued before the clock's thread waits for a sink (bounds the memory).
    const QUEUE: usize = 8;

    pub(crate) fn start(writer: RunWriter, recorder: Option<Recorder>) -> Result<SinkThreads> {
        Ok(SinkThreads {
            batch: TickCopy::with_capacity(Self::BATCH),
            writer: SinkThread::start("run-writer", writer, |w, batch| {
                batch.for_each(|tick, _, samples| w.take_tick(tick, samples));
            })?,
            recorder: recorder
                .map(|rec| {
                    SinkThread::start("recorder", rec, |rec, batch| {
                        batch.for_each(|tick, ns, samples| {
                            rec.on_payloads(tick, ns, |k| {
                                samples.iter().find(|s| s.key == k).map(|s| s.payload)
                            })
                        });
                    })
                })
                .transpose()?,
        })
    }

    fn hand_off(&mut self) {
        if self.batch.len() == 0 {
            return;
        }
        let batch = Arc::new(std::mem::replace(
            &mut self.batch,
            TickCopy::with_capacity(Self::BATCH),
        ));
        self.writer.send(&batch);
        if let Some(r) = &mut self.recorder {
            r.send(&batch);
        }
    }

    /// Hands the pending ticks over and waits until both sinks have taken every one; then
    /// closes the recording (noting `failure`, the run's error, in its log) and gives the
    /// writer back, flushed.
    pub(crate) fn finish(mut self, failure: Option<&str>) -> Result<RunWriter> {
        self.hand_off();
        let SinkThreads {
            writer, recorder, ..
        } = self;
        if let Some(r) = recorder {
            match r.join() {
                Ok(mut rec) => {
                    if let Some(e) = failure {
                        rec.note(
                            floe_schemas::Severity::Error,
                            &format!("the run failed: {e}"),
                        );
                    }
                    rec.finish(std::time::Duration::from_secs(10));
                    if let Some(e) = &rec.error {
                        eprintln!("floe: recorder: {e}");
                    }
                }
                Err(why) => eprintln!(
                    "floe: recorder: the recorder thread panicked ({why}); recording.rrd ends early"
                ),
            }
        }
        let mut w = writer.join().map_err(|why| {
            anyhow::anyhow!(
                "the run writer's thread panicked ({why}): timeseries.csv, events.jsonl and bus.log end early"
            )
        })?;
        w.flush();
        Ok(w)
    }
}

impl TickSink for SinkThreads {
    fn on_tick(&mut self, tick: u64, sim_time_ns: u64, samples: &TickSamples) {
        let views: Vec<SampleView<'_>> =
            samples.iter().map(|(k, s)| SampleView::of(k, s)).collect();
        self.on_tick_views(tick, sim_time_ns, &views);
    }

    /// The in-process runner's path: its samples copied straight from its buffers.
    fn on_tick_views(&mut self, tick: u64, sim_time_ns: u64, samples: &[SampleView<'_>]) {
        self.batch.push(tick, sim_time_ns, samples);
        if self.batch.len() >= Self::BATCH {
            self.hand_off();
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

    fn views(t: &TickSamples) -> Vec<SampleView<'_>> {
        t.iter().map(|(k, s)| SampleView::of(k, s)).collect()
    }

    #[test]
    fn a_copy_gives_back_every_tick_and_sample_in_order() {
        let mut copy = TickCopy::with_capacity(2);
        let mut t0 = TickSamples::new();
        t0.insert("b/y".into(), sample("y", &[2, 3]));
        t0.insert("a/x".into(), sample("x", &[1]));
        let mut t1 = TickSamples::new();
        t1.insert("a/x".into(), sample("x", &[]));
        copy.push(7, 280, &views(&t0));
        copy.push(8, 320, &views(&t1));
        assert_eq!(copy.len(), 2);
        let mut seen = Vec::new();
        copy.for_each(|tick, ns, s| {
            for r in s {
                seen.push((
                    tick,
                    ns,
                    r.key.to_string(),
                    r.encoding.to_string(),
                    r.payload.to_vec(),
                ));
            }
        });
        assert_eq!(
            seen,
            vec![
                (7, 280, "a/x".into(), "floe.x.v1".into(), vec![1]),
                (7, 280, "b/y".into(), "floe.y.v1".into(), vec![2, 3]),
                (8, 320, "a/x".into(), "floe.x.v1".into(), vec![]),
            ]
        );
    }

    /// Every batch reaches each sink thread, in order, and the sink comes back from join().
    #[test]
    fn a_sink_thread_takes_every_batch_in_order() {
        let mut t = SinkThread::start("test-sink", Vec::new(), |seen: &mut Vec<u64>, b| {
            b.for_each(|tick, _, _| seen.push(tick));
        })
        .unwrap();
        for first in [0u64, 3] {
            let mut b = TickCopy::with_capacity(3);
            for tick in first..first + 3 {
                b.push(tick, 0, &[]);
            }
            t.send(&Arc::new(b));
        }
        assert_eq!(t.join().unwrap(), vec![0, 1, 2, 3, 4, 5]);
    }
}
