//! The in-process transport: every participant in one process, stepped in causal order, no
//! Zenoh. It hands each participant exactly the bytes the Zenoh transport would, so a run's
//! digest is the same on both (fast, for tests and Monte Carlo sweeps).

use floe_schemas::encoding_schema;

use crate::{
    BusError, Inputs, Participant, Rejections, Roster, RunSummary, SampleStore, TickCollector,
    TickSample, TickSink,
};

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
    roster.validate().map_err(|e| {
        (
            e,
            TickCollector::new(0, dt_ns).summary(&Rejections::default()),
        )
    })?;
    assert_eq!(
        participants.len(),
        roster.participants.len(),
        "one participant per roster entry"
    );
    let mut store = SampleStore::new();
    let mut collector = TickCollector::new(last_tick, dt_ns);
    let none = Rejections::default();
    let mut k = 0u64;
    collector.started = Some(std::time::Instant::now());
    while k <= collector.final_tick {
        for (spec, part) in roster.participants.iter().zip(participants.iter_mut()) {
            if !k.is_multiple_of(spec.every) {
                continue;
            }
            let outputs = {
                let payloads = store.gather(roster, &spec.inputs, k).ok_or_else(|| {
                    let missing = spec
                        .inputs
                        .iter()
                        .map(|i| format!("{}/{}", i.from, i.topic))
                        .collect::<Vec<_>>();
                    (
                        BusError::ParticipantFailed {
                            participant: spec.name.clone(),
                            tick: k,
                            reason: format!("inputs not available: {}", missing.join(", ")),
                        },
                        collector.summary(&none),
                    )
                })?;
                let inputs = Inputs {
                    specs: &spec.inputs,
                    payloads: &payloads,
                };
                part.step(k, k * dt_ns, &inputs).map_err(|e| {
                    (
                        BusError::ParticipantFailed {
                            participant: spec.name.clone(),
                            tick: k,
                            reason: e.to_string(),
                        },
                        collector.summary(&none),
                    )
                })?
            };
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
                store
                    .offer(&spec.name, &o.topic, k, &o.payload)
                    .map_err(|e| (e, collector.summary(&none)))?;
                collector
                    .add(
                        k,
                        TickSample {
                            sender: spec.name.clone(),
                            topic: o.topic,
                            encoding: encoding_schema(o.type_name),
                            flags: o.flags,
                            payload: o.payload,
                        },
                    )
                    .map_err(|e| (e, collector.summary(&none)))?;
            }
        }
        collector.complete(roster, sink);
        if let Some(reason) = (k < collector.final_tick).then(|| sink.stop()).flatten() {
            return Err((
                BusError::ClockFailed(format!("{reason} at tick {}", k + 1)),
                collector.summary(&none),
            ));
        }
        store.prune_before(k);
        k += 1;
    }
    Ok(collector.summary(&none))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{chain_roster, ChainParticipant, CHAIN_LEN};
    use crate::TickSamples;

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

    #[test]
    fn a_stop_asked_at_the_last_tick_does_not_fail_a_complete_run() {
        let roster = chain_roster(false);
        let mut sink = StopAfter { after: 11, seen: 0 };
        let summary = run_in_process(&roster, &mut chain(), 10, 1_000_000, &mut sink)
            .expect("the run was complete when the stop came");
        assert_eq!(summary.last_tick, Some(10));
    }
}
