//! Transport-independent lockstep bookkeeping: the sample store a participant reads its inputs
//! from, the per-tick collector the clock completes ticks with, and the run summary.

use std::collections::BTreeMap;

use floe_schemas::FLAG_END_OF_RUN;

use crate::{input_tick, BusError, InputSpec, Roster};

/// What happened when a sample was offered to a store.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offer {
    /// New sample, kept.
    Kept,
    /// The same bytes again (a repeat or late duplicate): harmless, ignored.
    Duplicate,
    /// Older than anything still needed: ignored.
    Stale,
}

/// Samples a participant has received, keyed by sender, topic and tick.
#[derive(Debug, Default)]
pub struct SampleStore {
    /// sender → topic → tick → payload (nested so a lookup borrows `&str`, no allocation).
    by_input: BTreeMap<String, BTreeMap<String, BTreeMap<u64, Vec<u8>>>>,
    /// Ticks below this have been consumed and pruned.
    floor: u64,
}

impl SampleStore {
    pub fn new() -> Self {
        Self::default()
    }

    /// Offers a sample; two different payloads for one (sender, topic, tick) are a conflict.
    pub fn offer(
        &mut self,
        sender: &str,
        topic: &str,
        tick: u64,
        payload: &[u8],
    ) -> Result<Offer, BusError> {
        if tick < self.floor {
            return Ok(Offer::Stale);
        }
        if !self.by_input.contains_key(sender) {
            self.by_input.insert(sender.to_string(), BTreeMap::new());
        }
        let by_topic = self.by_input.get_mut(sender).expect("inserted above");
        if !by_topic.contains_key(topic) {
            by_topic.insert(topic.to_string(), BTreeMap::new());
        }
        let slot = by_topic.get_mut(topic).expect("inserted above");
        match slot.get(&tick) {
            Some(existing) if existing == payload => Ok(Offer::Duplicate),
            Some(_) => Err(BusError::Conflict {
                sender: sender.to_string(),
                topic: topic.to_string(),
                tick,
            }),
            None => {
                slot.insert(tick, payload.to_vec());
                Ok(Offer::Kept)
            }
        }
    }

    /// The payloads of `inputs` at tick `k`, or None while one is still missing.
    pub fn gather<'a>(
        &'a self,
        roster: &Roster,
        inputs: &[InputSpec],
        k: u64,
    ) -> Option<Vec<Option<&'a [u8]>>> {
        let mut out = Vec::with_capacity(inputs.len());
        for i in inputs {
            let every = roster.get(&i.from).map(|p| p.every).unwrap_or(1);
            match input_tick(k, every, i.delayed) {
                None => out.push(None),
                Some(t) => {
                    let v = self
                        .by_input
                        .get(i.from.as_str())
                        .and_then(|m| m.get(i.topic.as_str()))
                        .and_then(|m| m.get(&t))?;
                    out.push(Some(v.as_slice()));
                }
            }
        }
        Some(out)
    }

    /// The inputs `gather` still lacks for tick `k`, as `sender/topic@tick`.
    pub fn missing(&self, roster: &Roster, inputs: &[InputSpec], k: u64) -> Vec<String> {
        inputs
            .iter()
            .filter_map(|i| {
                let every = roster.get(&i.from).map(|p| p.every).unwrap_or(1);
                let t = input_tick(k, every, i.delayed)?;
                let have = self
                    .by_input
                    .get(i.from.as_str())
                    .and_then(|m| m.get(i.topic.as_str()))
                    .is_some_and(|m| m.contains_key(&t));
                (!have).then(|| format!("{}/{}@{t}", i.from, i.topic))
            })
            .collect()
    }

    /// Drops samples no longer needed once tick `k` is done (keeps the latest of each input,
    /// which a slower-rate or delayed edge may still read).
    pub fn prune_before(&mut self, k: u64) {
        for m in self.by_input.values_mut().flat_map(|t| t.values_mut()) {
            let keep_from = m.range(..=k).next_back().map(|(t, _)| *t).unwrap_or(0);
            // Drop everything older than the latest sample at or before k, in place.
            while let Some(entry) = m.first_entry() {
                if *entry.key() >= keep_from {
                    break;
                }
                entry.remove();
            }
        }
        self.floor = self.floor.max(k);
    }
}

/// One sample as the clock and observers see it.
#[derive(Debug, Clone, PartialEq)]
pub struct TickSample {
    pub sender: String,
    pub topic: String,
    /// Zenoh encoding schema (`floe.<Type>.v<N>`), or the type name in-process.
    pub encoding: String,
    pub flags: u32,
    pub payload: Vec<u8>,
}

/// Every sample of one complete tick, keyed by `participant/topic` (sorted).
pub type TickSamples = BTreeMap<String, TickSample>;

/// One sample of a complete tick, borrowed ([`TickSink::on_tick_views`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleView<'a> {
    /// `participant/topic`.
    pub key: &'a str,
    pub sender: &'a str,
    pub topic: &'a str,
    /// As [`TickSample::encoding`].
    pub encoding: &'a str,
    pub flags: u32,
    pub payload: &'a [u8],
}

impl<'a> SampleView<'a> {
    /// The view of a map's entry.
    pub fn of(key: &'a str, s: &'a TickSample) -> SampleView<'a> {
        SampleView {
            key,
            sender: &s.sender,
            topic: &s.topic,
            encoding: &s.encoding,
            flags: s.flags,
            payload: &s.payload,
        }
    }
}

/// Receives every complete tick, in order (the bus log, the recorder, the report writer).
pub trait TickSink {
    fn on_tick(&mut self, tick: u64, sim_time_ns: u64, samples: &TickSamples);

    /// The same, handing the samples over: a sink that keeps them (the in-process recorder's
    /// queue) takes them instead of cloning the map. The collector calls this one.
    fn on_tick_owned(&mut self, tick: u64, sim_time_ns: u64, samples: TickSamples) {
        self.on_tick(tick, sim_time_ns, &samples);
    }

    /// The same, borrowed: the in-process runner's samples, in ascending key order, still in
    /// its own buffers. A sink that only copies or reads them (the in-process run's writer and
    /// recorder threads, the bench's) takes them here without a map being built for it; the
    /// default builds the map and calls [`TickSink::on_tick_owned`].
    fn on_tick_views(&mut self, tick: u64, sim_time_ns: u64, samples: &[SampleView<'_>]) {
        let map = samples
            .iter()
            .map(|s| {
                (
                    s.key.to_string(),
                    TickSample {
                        sender: s.sender.to_string(),
                        topic: s.topic.to_string(),
                        encoding: s.encoding.to_string(),
                        flags: s.flags,
                        payload: s.payload.to_vec(),
                    },
                )
            })
            .collect();
        self.on_tick_owned(tick, sim_time_ns, map);
    }

    /// Asked by the in-process runner after every tick it completes: a reason to end the run
    /// there (Ctrl-C on `floe run --in-process` or `floe sweep`), or None to go on. The run
    /// then ends with [`crate::BusError::ClockFailed`]`("<reason> at tick k")`: ticks before k
    /// delivered, tick k never stepped, as a distributed run's clock reports it.
    fn stop(&self) -> Option<String> {
        None
    }
}

/// A sink that does nothing.
pub struct NullSink;
impl TickSink for NullSink {
    fn on_tick(&mut self, _: u64, _: u64, _: &TickSamples) {}
    fn on_tick_views(&mut self, _: u64, _: u64, _: &[SampleView<'_>]) {}
}

/// Counters of samples the clock rejected without ending the run.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct Rejections {
    /// From a sender that is not in the roster.
    pub unknown_sender: u64,
    /// Carrying another session id.
    pub foreign_session: u64,
    /// Envelope sender or topic does not match the key it came on.
    pub mismatched_key: u64,
    /// Repeats of a sample already received (identical bytes).
    pub duplicates: u64,
    /// For a tick already completed.
    pub stale: u64,
    /// For a tick beyond the clock's grant.
    pub ahead_of_grant: u64,
}

impl Rejections {
    pub fn total(&self) -> u64 {
        self.unknown_sender
            + self.foreign_session
            + self.mismatched_key
            + self.duplicates
            + self.stale
            + self.ahead_of_grant
    }
}

/// How the samples of a run reached the clock over Zenoh (in-process: all zero). Which path a
/// sample takes does not change the digest; on a local run's mesh every Rust member's samples
/// come batched ([`crate::BATCH_TOPIC`]), otherwise one by one.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct ClockDeliveries {
    /// Samples that reached the clock one by one, on their own keys.
    pub single: u64,
    /// Members' batches (`OutputBatch`).
    pub batches: u64,
    /// Samples those batches carried.
    pub batched: u64,
}

/// How a run ended, with what it produced up to then.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// Last complete tick (None when not even tick 0 completed).
    pub last_tick: Option<u64>,
    /// Hex XXH3-128 over every sample of complete ticks (empty when the collector's digest only
    /// counts: [`crate::RunDigest::counting_only`], the recorder's observer).
    pub digest: String,
    /// Samples in the digest.
    pub samples: u64,
    /// True when a participant asked to end the run (FLAG_END_OF_RUN).
    pub ended_by_flag: bool,
    /// Rejected foreign or repeated samples.
    pub rejections: Rejections,
    /// How the clock received the samples (not part of the digest).
    pub deliveries: ClockDeliveries,
    /// Wall time from the first grant to the last complete tick [s] (not deterministic; not
    /// part of the digest).
    pub ticks_wall_s: f64,
}

/// Collects samples per tick and completes ticks in order (used by the clock and in-process).
pub struct TickCollector {
    pending: BTreeMap<u64, TickSamples>,
    /// Next tick to complete.
    pub next: u64,
    /// Last tick the run may have (inclusive).
    pub final_tick: u64,
    pub digest: crate::RunDigest,
    pub ended_by_flag: bool,
    pub dt_ns: u64,
    /// When tick 0 was granted.
    pub started: Option<std::time::Instant>,
}

impl TickCollector {
    pub fn new(final_tick: u64, dt_ns: u64) -> Self {
        TickCollector {
            pending: BTreeMap::new(),
            next: 0,
            final_tick,
            digest: crate::RunDigest::new(),
            ended_by_flag: false,
            dt_ns,
            started: None,
        }
    }

    /// True once every tick up to the final one completed.
    pub fn finished(&self) -> bool {
        self.next > self.final_tick
    }

    /// Adds a sample (tick must be ≥ `next`); identical repeats are duplicates.
    pub fn add(&mut self, tick: u64, sample: TickSample) -> Result<Offer, BusError> {
        if tick < self.next {
            return Ok(Offer::Stale);
        }
        let mut key = String::with_capacity(sample.sender.len() + 1 + sample.topic.len());
        key.push_str(&sample.sender);
        key.push('/');
        key.push_str(&sample.topic);
        let slot = self.pending.entry(tick).or_default();
        match slot.get(&key) {
            Some(s) if s.payload == sample.payload && s.flags == sample.flags => {
                Ok(Offer::Duplicate)
            }
            Some(_) => Err(BusError::Conflict {
                sender: sample.sender,
                topic: sample.topic,
                tick,
            }),
            None => {
                slot.insert(key, sample);
                Ok(Offer::Kept)
            }
        }
    }

    /// The (sender, topic) pairs still missing for tick `next`.
    pub fn missing(&self, roster: &Roster) -> Vec<(String, String)> {
        let have = self.pending.get(&self.next);
        roster
            .expected_outputs(self.next)
            .into_iter()
            .filter(|(p, t)| have.is_none_or(|h| !h.contains_key(&format!("{p}/{t}"))))
            .collect()
    }

    /// True when tick `next` holds every sample `missing` looks for (without building the
    /// list: this runs every tick).
    fn next_is_complete(&self, roster: &Roster) -> bool {
        let have = self.pending.get(&self.next);
        let mut key = String::with_capacity(64);
        roster.scheduled(self.next).all(|p| {
            p.outputs.iter().all(|t| {
                key.clear();
                key.push_str(&p.name);
                key.push('/');
                key.push_str(t);
                have.is_some_and(|h| h.contains_key(key.as_str()))
            })
        })
    }

    /// Completes every tick that has all its samples; returns how many completed.
    pub fn complete(&mut self, roster: &Roster, sink: &mut dyn TickSink) -> usize {
        let mut n = 0;
        while !self.finished() && self.next_is_complete(roster) {
            let tick = self.next;
            let samples = self.pending.remove(&tick).unwrap_or_default();
            self.digest.absorb_tick_iter(
                tick,
                samples
                    .iter()
                    .map(|(k, s)| (k.as_str(), s.flags, s.payload.as_slice())),
            );
            let end_of_run = samples.values().any(|s| s.flags & FLAG_END_OF_RUN != 0);
            sink.on_tick_owned(tick, tick * self.dt_ns, samples);
            if end_of_run && tick < self.final_tick {
                self.final_tick = tick;
                self.ended_by_flag = true;
            }
            self.next += 1;
            n += 1;
        }
        // Anything collected beyond the end of the run is not part of it.
        let beyond = self.final_tick;
        self.pending.retain(|t, _| *t <= beyond);
        n
    }

    /// The summary so far.
    pub fn summary(&self, rejections: &Rejections) -> RunSummary {
        RunSummary {
            last_tick: self.next.checked_sub(1),
            digest: self.digest.hex(),
            samples: self.digest.samples(),
            ended_by_flag: self.ended_by_flag,
            rejections: rejections.clone(),
            deliveries: ClockDeliveries::default(),
            ticks_wall_s: self
                .started
                .map(|t| t.elapsed().as_secs_f64())
                .unwrap_or(0.0),
        }
    }
}
