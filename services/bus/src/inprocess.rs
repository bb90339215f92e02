//! The in-process transport: every participant in one process, stepped in causal order, no
//! Zenoh. It hands each participant exactly the bytes the Zenoh transport would, so a run's
//! digest is the same on both (fast, for tests and Monte Carlo sweeps).
//!
//! The roster is resolved once into slots, one per declared output: a participant's inputs
//! are slot numbers, and a slot keeps the two latest samples of its key, which is all a
//! reader can ask for (the roster's rule: the sender's sample of this tick or of the previous
//! tick it ran). Samples stay in the buffers their participant encoded them into; a
//! complete tick goes to the digest and to the sink as borrowed views in key order
//! ([`TickSink::on_tick_views`]), so a tick costs no map, no key string and no copy here.

use floe_schemas::{encoding_schema, FLAG_END_OF_RUN};

use crate::{
    input_tick, BusError, Inputs, Participant, Rejections, Roster, RunSummary, SampleView,
    TickCollector, TickSink,
};

/// One sample a slot holds.
struct Held {
    tick: u64,
    flags: u32,
    payload: Vec<u8>,
}

/// One declared output key (`participant/topic`) and its latest samples.
struct Slot {
    key: String,
    sender: usize,
    /// The schema name for Zenoh's encoding field, made once per type.
    encoding: Option<(&'static str, String)>,
    /// The newest sample, then the one before it.
    last: Option<Held>,
    before: Option<Held>,
}

impl Slot {
    fn at(&self, tick: u64) -> Option<&[u8]> {
        [&self.last, &self.before]
            .into_iter()
            .flatten()
            .find(|h| h.tick == tick)
            .map(|h| h.payload.as_slice())
    }

    fn topic(&self, roster: &Roster) -> &str {
        &self.key[roster.participants[self.sender].name.len() + 1..]
    }
}

/// Where a participant's inputs come from and its outputs go.
struct Plan {
    /// (slot, the sender's rate, delayed) of each input, in roster order.
    inputs: Vec<(usize, u64, bool)>,
    /// The slot of each declared output topic, in declaration order.
    outputs: Vec<usize>,
}

/// Resolves the roster into slots (sorted by key, the digest's order) and plans.
fn resolve(roster: &Roster) -> Result<(Vec<Slot>, Vec<Plan>), BusError> {
    let mut keys: Vec<(String, usize)> = roster
        .participants
        .iter()
        .enumerate()
        .flat_map(|(i, p)| {
            p.outputs
                .iter()
                .map(move |t| (format!("{}/{t}", p.name), i))
        })
        .collect();
    keys.sort();
    keys.dedup();
    let slot_of = |key: &str| keys.iter().position(|(k, _)| k == key);
    let mut plans = Vec::with_capacity(roster.participants.len());
    for p in &roster.participants {
        let mut inputs = Vec::with_capacity(p.inputs.len());
        for i in &p.inputs {
            let key = format!("{}/{}", i.from, i.topic);
            let (Some(slot), Some(src)) = (slot_of(&key), roster.get(&i.from)) else {
                return Err(BusError::Roster(format!(
                    "participant `{}` reads `{key}`, which no participant declares",
                    p.name
                )));
            };
            inputs.push((slot, src.every, i.delayed));
        }
        let outputs = p
            .outputs
            .iter()
            .map(|t| slot_of(&format!("{}/{t}", p.name)).expect("every output has a slot"))
            .collect();
        plans.push(Plan { inputs, outputs });
    }
    let slots = keys
        .into_iter()
        .map(|(key, sender)| Slot {
            key,
            sender,
            encoding: None,
            last: None,
            before: None,
        })
        .collect();
    Ok((slots, plans))
}

/// Runs ticks 0..=`last_tick` (or until a participant sets FLAG_END_OF_RUN).
/// `participants` are in roster order. On failure the summary covers the complete ticks.
// The error carries the summary of what completed before the failure (nothing recorded is
// lost); it is returned once per run, so its size does not matter.
#[allow(clippy::result_large_err)]
pub fn run_in_process(
    roster: &Roster,
    participants: &mut [Box<dyn Participant>],
    last_tick: u64,
    dt_ns: u64,
    sink: &mut dyn TickSink,
) -> Result<RunSummary, (BusError, RunSummary)> {
    let none = Rejections::default();
    let (mut slots, plans) = roster
        .validate()
        .and_then(|_| resolve(roster))
        .map_err(|e| (e, TickCollector::new(0, dt_ns).summary(&none)))?;
    assert_eq!(
        participants.len(),
        roster.participants.len(),
        "one participant per roster entry"
    );
    // The collector only keeps the count, the digest and the end of the run here: ticks
    // complete in order, so it is never handed a sample.
    let mut collector = TickCollector::new(last_tick, dt_ns);
    let mut k = 0u64;
    collector.started = Some(std::time::Instant::now());
    while k <= collector.final_tick {
        for ((spec, part), plan) in roster
            .participants
            .iter()
            .zip(participants.iter_mut())
            .zip(&plans)
        {
            if !k.is_multiple_of(spec.every) {
                continue;
            }
            let fail = |reason: String, c: &TickCollector| {
                (
                    BusError::ParticipantFailed {
                        participant: spec.name.clone(),
                        tick: k,
                        reason,
                    },
                    c.summary(&none),
                )
            };
            let mut payloads = Vec::with_capacity(plan.inputs.len());
            for &(slot, every, delayed) in &plan.inputs {
                payloads.push(match input_tick(k, every, delayed) {
                    None => None,
                    Some(t) => match slots[slot].at(t) {
                        Some(p) => Some(p),
                        None => {
                            let why = format!("inputs not available: {}@{t}", slots[slot].key);
                            return Err(fail(why, &collector));
                        }
                    },
                });
            }
            let stepped = part.step(
                k,
                k * dt_ns,
                &Inputs {
                    specs: &spec.inputs,
                    payloads: &payloads,
                },
            );
            drop(payloads);
            let outputs = stepped.map_err(|e| fail(e.to_string(), &collector))?;
            for topic in &spec.outputs {
                if !outputs.iter().any(|o| &o.topic == topic) {
                    return Err((
                        BusError::MissingOutput {
                            participant: spec.name.clone(),
                            topic: topic.clone(),
                            tick: k,
                        },
                        collector.summary(&none),
                    ));
                }
            }
            for o in outputs {
                let Some(&slot) = spec
                    .outputs
                    .iter()
                    .zip(&plan.outputs)
                    .find(|(t, _)| **t == o.topic)
                    .map(|(_, s)| s)
                else {
                    let why = format!("produced undeclared topic `{}`", o.topic);
                    return Err(fail(why, &collector));
                };
                let s = &mut slots[slot];
                match &s.last {
                    Some(h) if h.tick == k => {
                        // A second sample of the key in one tick: the same bytes are a
                        // harmless repeat, others a conflict (as the clock sees them).
                        if h.payload != o.payload || h.flags != o.flags {
                            return Err((
                                BusError::Conflict {
                                    sender: spec.name.clone(),
                                    topic: o.topic,
                                    tick: k,
                                },
                                collector.summary(&none),
                            ));
                        }
                        continue;
                    }
                    _ => {}
                }
                if s.encoding.as_ref().is_none_or(|(t, _)| *t != o.type_name) {
                    s.encoding = Some((o.type_name, encoding_schema(o.type_name)));
                }
                s.before = s.last.take();
                s.last = Some(Held {
                    tick: k,
                    flags: o.flags,
                    payload: o.payload,
                });
            }
        }
        // Tick k is complete: every scheduled participant stepped.
        let mut views = Vec::with_capacity(slots.len());
        let mut end_of_run = false;
        for s in &slots {
            if let Some(h) = s.last.as_ref().filter(|h| h.tick == k) {
                end_of_run |= h.flags & FLAG_END_OF_RUN != 0;
                views.push(SampleView {
                    key: &s.key,
                    sender: &roster.participants[s.sender].name,
                    topic: s.topic(roster),
                    encoding: s.encoding.as_ref().map_or("", |(_, e)| e.as_str()),
                    flags: h.flags,
                    payload: &h.payload,
                });
            }
        }
        collector
            .digest
            .absorb_tick_iter(k, views.iter().map(|v| (v.key, v.flags, v.payload)));
        sink.on_tick_views(k, k * dt_ns, &views);
        drop(views);
        if end_of_run && k < collector.final_tick {
            collector.final_tick = k;
            collector.ended_by_flag = true;
        }
        collector.next = k + 1;
        if let Some(reason) = (k < collector.final_tick).then(|| sink.stop()).flatten() {
            return Err((
                BusError::ClockFailed(format!("{reason} at tick {}", k + 1)),
                collector.summary(&none),
            ));
        }
        k += 1;
    }
    Ok(collector.summary(&none))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{chain_roster, ChainParticipant, CHAIN_LEN};
    use crate::{Output, StepError, TickSamples};

    /// Counts ticks and asks to stop once it has seen `after` of them.
    struct StopAfter {
        after: u64,
        seen: u64,
    }

    impl TickSink for StopAfter {
        fn on_tick(&mut self, _: u64, _: u64, _: &TickSamples) {
            self.seen += 1;
        }
        fn stop(&self) -> Option<String> {
            (self.seen >= self.after).then(|| "interrupted by SIGINT".to_string())
        }
    }

    fn chain() -> Vec<Box<dyn Participant>> {
        (0..CHAIN_LEN)
            .map(|i| Box::new(ChainParticipant::new(i, 7)) as Box<dyn Participant>)
            .collect()
    }

    #[test]
    fn a_sink_that_asks_to_stop_ends_the_run_before_the_next_tick() {
        let roster = chain_roster(false);
        let mut sink = StopAfter { after: 6, seen: 0 };
        let (err, summary) = run_in_process(&roster, &mut chain(), 100, 1_000_000, &mut sink)
            .expect_err("the sink asked to stop");
        assert_eq!(
            err.to_string(),
            "the clock ended the run: interrupted by SIGINT at tick 6"
        );
        assert_eq!(
            summary.last_tick,
            Some(5),
            "ticks 0..=5 were delivered, 6 never ran"
        );
        assert_eq!(sink.seen, 6);
        // The digest covers exactly those ticks: a clean run stopped by its last tick agrees.
        let clean = run_in_process(&roster, &mut chain(), 5, 1_000_000, &mut crate::NullSink)
            .expect("clean run");
        assert_eq!(summary.digest, clean.digest);
    }

    /// The same run on the generic bookkeeping the clock and the Zenoh participants use (a
    /// [`SampleStore`](crate::SampleStore) per participant's reads, the [`TickCollector`]
    /// completing ticks): the reference the slots must agree with.
    fn reference(
        roster: &Roster,
        parts: &mut [Box<dyn Participant>],
        last_tick: u64,
    ) -> RunSummary {
        let mut store = crate::SampleStore::new();
        let mut collector = TickCollector::new(last_tick, 1_000);
        let mut k = 0;
        while k <= collector.final_tick {
            for (spec, part) in roster.participants.iter().zip(parts.iter_mut()) {
                if !k.is_multiple_of(spec.every) {
                    continue;
                }
                let payloads = store.gather(roster, &spec.inputs, k).expect("inputs");
                let inputs = Inputs {
                    specs: &spec.inputs,
                    payloads: &payloads,
                };
                for o in part.step(k, k * 1_000, &inputs).expect("step") {
                    store.offer(&spec.name, &o.topic, k, &o.payload).unwrap();
                    let sample = crate::TickSample {
                        sender: spec.name.clone(),
                        topic: o.topic,
                        encoding: encoding_schema(o.type_name),
                        flags: o.flags,
                        payload: o.payload,
                    };
                    collector.add(k, sample).unwrap();
                }
            }
            collector.complete(roster, &mut crate::NullSink);
            store.prune_before(k);
            k += 1;
        }
        collector.summary(&Rejections::default())
    }

    /// Every edge kind: same-tick and delayed, from senders at the base rate and decimated,
    /// and a delayed read of an earlier participant (the slot's sample before its newest).
    fn rosters() -> Vec<Roster> {
        let mut mixed = chain_roster(true);
        mixed.participants[3].inputs.push(crate::InputSpec {
            from: "chain1".into(),
            topic: "value".into(),
            delayed: true,
        });
        mixed.participants[4].every = 3;
        mixed.participants[4].inputs.push(crate::InputSpec {
            from: "chain3".into(),
            topic: "value".into(),
            delayed: true,
        });
        vec![chain_roster(false), chain_roster(true), mixed]
    }

    #[test]
    fn the_slots_read_what_the_generic_store_reads() {
        for (r, roster) in rosters().iter().enumerate() {
            roster.validate().expect("a valid roster");
            let ours = run_in_process(roster, &mut chain(), 40, 1_000, &mut crate::NullSink)
                .expect("clean run");
            let generic = reference(roster, &mut chain(), 40);
            assert_eq!(
                ours,
                RunSummary {
                    ticks_wall_s: ours.ticks_wall_s,
                    ..generic
                },
                "roster {r}"
            );
            assert!(ours.samples > 150, "roster {r}: {} samples", ours.samples);
        }
    }

    #[test]
    fn the_sink_sees_each_tick_in_key_order_as_the_collector_hands_it() {
        struct Keep(Vec<(u64, TickSamples)>);
        impl TickSink for Keep {
            fn on_tick(&mut self, tick: u64, _: u64, samples: &TickSamples) {
                self.0.push((tick, samples.clone()));
            }
        }
        let roster = &rosters()[2];
        let mut ours = Keep(Vec::new());
        run_in_process(roster, &mut chain(), 12, 1_000, &mut ours).unwrap();
        // Through the default `on_tick_views`: the map a TickCollector would have built.
        assert_eq!(ours.0.len(), 13);
        for (tick, samples) in &ours.0 {
            let expected: Vec<String> = roster
                .expected_outputs(*tick)
                .into_iter()
                .map(|(p, t)| format!("{p}/{t}"))
                .collect();
            let mut sorted = expected.clone();
            sorted.sort();
            assert_eq!(
                samples.keys().cloned().collect::<Vec<_>>(),
                sorted,
                "tick {tick}"
            );
            for (key, s) in samples {
                assert_eq!(key, &format!("{}/{}", s.sender, s.topic));
                assert_eq!(s.encoding, encoding_schema("ChainValue"));
            }
        }
    }

    #[test]
    fn an_end_flag_ends_the_run_at_its_tick_as_the_collector_ends_it() {
        let roster = chain_roster(true);
        let parts = || {
            let mut c = chain();
            let mut p = ChainParticipant::new(2, 7);
            p.end_at = Some(9);
            c[2] = Box::new(p);
            c
        };
        let ours = run_in_process(&roster, &mut parts(), 40, 1_000, &mut crate::NullSink).unwrap();
        let generic = reference(&roster, &mut parts(), 40);
        assert_eq!(ours.last_tick, Some(9));
        assert!(ours.ended_by_flag);
        assert_eq!(
            ours,
            RunSummary {
                ticks_wall_s: ours.ticks_wall_s,
                ..generic
            }
        );
    }

    /// A participant that publishes a topic it did not declare, as the Zenoh transport's
    /// participant loop reports it.
    #[test]
    fn an_undeclared_output_fails_the_run_naming_participant_topic_and_tick() {
        struct Stray;
        impl Participant for Stray {
            fn step(
                &mut self,
                tick: u64,
                _: u64,
                _: &Inputs<'_>,
            ) -> Result<Vec<Output>, StepError> {
                let v = floe_schemas::ChainValue {
                    state: tick,
                    inputs: vec![],
                    x: 0.0,
                };
                let mut out = vec![Output::of("value", &v, 0)?];
                if tick == 3 {
                    out.push(Output::of("other", &v, 0)?);
                }
                Ok(out)
            }
        }
        let roster = chain_roster(false);
        let mut parts = chain();
        parts[1] = Box::new(Stray);
        let (err, summary) =
            run_in_process(&roster, &mut parts, 10, 1_000, &mut crate::NullSink).unwrap_err();
        assert_eq!(
            err.to_string(),
            "participant `chain1` failed at tick 3: produced undeclared topic `other`"
        );
        assert_eq!(summary.last_tick, Some(2));
    }

    #[test]
    fn a_stop_asked_at_the_last_tick_does_not_fail_a_complete_run() {
        let roster = chain_roster(false);
        let mut sink = StopAfter { after: 11, seen: 0 };
        let summary = run_in_process(&roster, &mut chain(), 10, 1_000_000, &mut sink)
            .expect("the run was complete when the stop came");
        assert_eq!(summary.last_tick, Some(10));
    }
}
