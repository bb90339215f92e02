//! A read-only observer of a distributed run over Zenoh (the recorder's process).
//!
//! Protocol (the observer's part of the one in `floe_bus::zenoh_bus`):
//! 1. **Join.** Subscribe to the clock's keys `floe/<s>/clock/*`, then declare
//!    `floe/<s>/<name>/alive`. Once the `alive` tokens of every roster member and of the clock
//!    are seen, declare `floe/<s>/<name>/ready`. The clock lists observers in
//!    `Roster::observers` and does not start tick 0 before they are ready, so the observer
//!    misses no journal.
//! 2. **Ticks.** The clock sends every tick it completes in a [`TickJournal`] on
//!    `floe/<s>/clock/ticks` (every 250 ticks or 50 ms, and before it ends the run). The
//!    observer does not subscribe to the participants' samples: with one subscriber fewer on
//!    every key, no participant publishes to it, and one journal message replaces up to 1,250
//!    sample messages. The journal's envelope must decode with this build's schema version
//!    and carry this session, the clock as sender and the key's topic; each journaled sample
//!    must be a declared output of a roster participant at a tick within the run. Anything
//!    else is rejected and counted, never used. Samples are completed per tick in order by the
//!    same [`TickCollector`] the clock uses (so the observer's digest equals the run's,
//!    checked anew from the payloads) and handed to the sink.
//! 3. **End.** A `Finished` grant for tick T: complete every tick up to T, then return. A
//!    `Failed` grant at tick T (the clock's first incomplete tick): complete what arrives of
//!    ticks < T for a short grace, then return with the clock's reason. The clock's `alive`
//!    token disappearing ends the observation the same way. The observer never publishes a
//!    sample: it cannot change the run.

use std::collections::BTreeSet;
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::{Duration, Instant};

use floe_bus::{
    open_session, BusError, BusOptions, Offer, Rejections, Roster, RunSummary, TickCollector,
    TickSample, TickSink, CLOCK,
};
use floe_schemas::{ClockState, Envelope, JournalSample, StepGrant, TickJournal};
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// How long the observer waits for stragglers after the clock failed the run.
pub const FAILED_GRACE: Duration = Duration::from_millis(300);

enum Event {
    Sample { key: String, bytes: Vec<u8> },
    Token { key: String, present: bool },
}

/// How the observed run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverExit {
    /// What the observer completed (its digest equals the clock's for the same ticks).
    pub summary: RunSummary,
    /// `None` when the run finished; the clock's reason when it failed.
    pub failure: Option<String>,
}

fn zerr(e: impl std::fmt::Display) -> BusError {
    BusError::Zenoh(e.to_string())
}

/// `floe/<s>/<name>/<topic>` → (name, topic).
fn split_key<'a>(key: &'a str, session: &str) -> Option<(&'a str, &'a str)> {
    let rest = key
        .strip_prefix("floe/")?
        .strip_prefix(session)?
        .strip_prefix('/')?;
    let (name, topic) = rest.split_once('/')?;
    (!topic.contains('/')).then_some((name, topic))
}

/// What to do with one sample.
#[derive(Debug, PartialEq)]
enum Verdict {
    /// A clock grant.
    Grant(StepGrant),
    /// The clock's journal of complete ticks.
    Journal(TickJournal),
    /// Rejected (counted).
    Reject,
}

/// The checks on one sample on the clock's keys, as a pure function: the envelope must decode
/// and name this session, the clock and the key's topic; `step` carries a grant, `ticks` a
/// journal.
fn check(session: &str, key: &str, bytes: &[u8], rej: &mut Rejections) -> Verdict {
    let Some((sender, topic)) = split_key(key, session) else {
        rej.unknown_sender += 1;
        return Verdict::Reject;
    };
    if sender != CLOCK {
        rej.unknown_sender += 1;
        return Verdict::Reject;
    }
    let env = match Envelope::from_bytes(bytes) {
        Ok(env) if env.session != session => {
            rej.foreign_session += 1;
            return Verdict::Reject;
        }
        Ok(env) if env.sender == CLOCK && env.topic == topic => env,
        _ => {
            rej.mismatched_key += 1;
            return Verdict::Reject;
        }
    };
    let verdict = match topic {
        "step" => env.open::<StepGrant>().map(Verdict::Grant),
        "ticks" => env.open::<TickJournal>().map(Verdict::Journal),
        _ => {
            rej.mismatched_key += 1;
            return Verdict::Reject;
        }
    };
    verdict.unwrap_or_else(|_| {
        rej.mismatched_key += 1;
        Verdict::Reject
    })
}

/// The clock's checks, kept by the observer, on one journaled sample of `tick`: a declared
/// output of a roster participant, at a tick within the run.
fn journaled(
    roster: &Roster,
    last_tick: u64,
    tick: u64,
    s: JournalSample,
    rej: &mut Rejections,
) -> Option<TickSample> {
    let Some(spec) = roster.get(&s.sender) else {
        rej.unknown_sender += 1;
        return None;
    };
    if !spec.outputs.contains(&s.topic) {
        rej.mismatched_key += 1;
        return None;
    }
    if tick > last_tick {
        rej.ahead_of_grant += 1;
        return None;
    }
    Some(TickSample {
        sender: s.sender,
        topic: s.topic,
        encoding: s.encoding,
        flags: s.flags,
        payload: s.payload,
    })
}

/// Observes a run as the roster's observer `name` and feeds every complete tick to `sink`.
/// `last_tick` is the run's last tick unless a participant ends it earlier.
pub fn run_observer(
    opts: &BusOptions,
    roster: &Roster,
    name: &str,
    last_tick: u64,
    dt_ns: u64,
    sink: &mut dyn TickSink,
) -> Result<ObserverExit, BusError> {
    roster.validate()?;
    if !roster.observers.iter().any(|o| o == name) {
        return Err(BusError::Roster(format!(
            "`{name}` is not an observer of this run (observers: {})",
            roster.observers.join(", ")
        )));
    }
    let session = open_session(opts)?;
    let s = opts.session.as_str();
    let (tx, rx) = channel::<Event>();
    let stx = tx.clone();
    let _clock = session
        .declare_subscriber(format!("floe/{s}/{CLOCK}/*"))
        .callback(move |smp| {
            let _ = stx.send(Event::Sample {
                key: smp.key_expr().as_str().to_string(),
                bytes: smp.payload().to_bytes().into_owned(),
            });
        })
        .wait()
        .map_err(zerr)?;
    let ttx = tx.clone();
    let _tokens = session
        .liveliness()
        .declare_subscriber(format!("floe/{s}/**"))
        .history(true)
        .callback(move |smp| {
            let _ = ttx.send(Event::Token {
                key: smp.key_expr().as_str().to_string(),
                present: smp.kind() == SampleKind::Put,
            });
        })
        .wait()
        .map_err(zerr)?;
    drop(tx);
    let _alive = session
        .liveliness()
        .declare_token(floe_schemas::key(s, name, "alive"))
        .wait()
        .map_err(zerr)?;

    let mut rej = Rejections::default();
    let mut collector = TickCollector::new(last_tick, dt_ns);
    let mut alive: BTreeSet<String> = BTreeSet::new();
    let mut needed: BTreeSet<String> = roster.members().into_iter().collect();
    needed.insert(CLOCK.to_string());
    let mut early: Vec<Event> = Vec::new();
    let deadline = Instant::now() + opts.join_timeout;
    let token = |key: &str, present: bool, alive: &mut BTreeSet<String>| -> Option<String> {
        let (who, kind) = split_key(key, s)?;
        if kind != "alive" {
            return None;
        }
        if present {
            alive.insert(who.to_string());
            None
        } else {
            alive.remove(who);
            Some(who.to_string())
        }
    };
    while !needed.is_subset(&alive) {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(BusError::JoinTimeout {
                missing: needed.difference(&alive).cloned().collect(),
                waiting: vec![],
                timeout_s: opts.join_timeout.as_secs_f64(),
            });
        }
        match rx.recv_timeout(left) {
            Ok(Event::Token { key, present }) => {
                token(&key, present, &mut alive);
            }
            Ok(ev) => early.push(ev),
            Err(_) => {}
        }
    }
    let _ready = session
        .liveliness()
        .declare_token(floe_schemas::key(s, name, "ready"))
        .wait()
        .map_err(zerr)?;
    collector.started = Some(Instant::now());

    // (end tick, deadline without progress, failure reason)
    let mut ending: Option<(u64, Option<String>)> = None;
    let mut last_progress = Instant::now();
    let idle_limit = opts.join_timeout + opts.tick_timeout * 4;
    let mut pending: std::collections::VecDeque<Event> = early.into();
    loop {
        if let Some((end, failure)) = &ending {
            // Finished: complete through `end`. Failed at `end`: complete ticks < `end`.
            let done = match failure {
                None => collector.finished() || collector.next > *end,
                Some(_) => collector.next >= *end || collector.finished(),
            };
            let grace = if failure.is_some() {
                FAILED_GRACE
            } else {
                opts.tick_timeout
            };
            if done || last_progress.elapsed() > grace {
                if failure.is_none() && !done {
                    return Err(BusError::TickTimeout {
                        participant: collector
                            .missing(roster)
                            .first()
                            .map(|(p, _)| p.clone())
                            .unwrap_or_default(),
                        tick: collector.next,
                        timeout_s: grace.as_secs_f64(),
                        detail: String::new(),
                        waiting: vec![],
                    });
                }
                return Ok(ObserverExit {
                    summary: collector.summary(&rej),
                    failure: failure.clone(),
                });
            }
        } else if collector.finished() {
            return Ok(ObserverExit {
                summary: collector.summary(&rej),
                failure: None,
            });
        }
        let ev = match pending.pop_front() {
            Some(ev) => ev,
            None => match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(ev) => ev,
                Err(RecvTimeoutError::Timeout) => {
                    if ending.is_none() && last_progress.elapsed() > idle_limit {
                        return Err(BusError::ClockFailed(format!(
                            "observer `{name}`: nothing heard for {:.0} s while waiting for tick {}",
                            idle_limit.as_secs_f64(),
                            collector.next
                        )));
                    }
                    continue;
                }
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(BusError::Zenoh("channel closed".into()))
                }
            },
        };
        match ev {
            Event::Token { key, present } => {
                if token(&key, present, &mut alive).as_deref() == Some(CLOCK) && ending.is_none() {
                    // A journal or the last grant may still be on its way (the token's
                    // undeclaration travels at control priority, ahead of data): keep completing
                    // what arrives until FAILED_GRACE passes without progress; a late grant
                    // still decides how the run ended.
                    ending = Some((
                        u64::MAX,
                        Some(format!("the clock disappeared at tick {}", collector.next)),
                    ));
                    last_progress = Instant::now();
                }
            }
            Event::Sample { key, bytes } => match check(s, &key, &bytes, &mut rej) {
                Verdict::Reject => {}
                Verdict::Grant(g) => match g.state {
                    ClockState::Running => {}
                    ClockState::Finished => {
                        collector.final_tick = collector.final_tick.min(g.through_tick);
                        ending = Some((g.through_tick, None));
                        last_progress = Instant::now();
                    }
                    ClockState::Failed => {
                        ending = Some((g.through_tick, Some(g.reason)));
                        last_progress = Instant::now();
                    }
                },
                Verdict::Journal(journal) => {
                    for t in journal.ticks {
                        for smp in t.samples {
                            let Some(sample) = journaled(roster, last_tick, t.tick, smp, &mut rej)
                            else {
                                continue;
                            };
                            match collector.add(t.tick, sample) {
                                Ok(Offer::Kept) => {}
                                Ok(Offer::Duplicate) => rej.duplicates += 1,
                                Ok(Offer::Stale) => rej.stale += 1,
                                // Two payloads for one tick (the clock never journals that).
                                Err(_) => rej.duplicates += 1,
                            }
                        }
                    }
                    if collector.complete(roster, sink) > 0 {
                        last_progress = Instant::now();
                    }
                }
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use floe_bus::{InputSpec, ParticipantSpec};
    use floe_schemas::{encode, JournalTick, SCHEMA_VERSION};

    fn roster() -> Roster {
        Roster {
            participants: vec![ParticipantSpec {
                name: "plant".into(),
                every: 1,
                inputs: vec![InputSpec {
                    from: "plant".into(),
                    topic: "truth".into(),
                    delayed: true,
                }],
                outputs: vec!["truth".into()],
            }],
            observers: vec!["recorder".into()],
        }
    }

    fn env(session: &str, sender: &str, topic: &str, tick: u64, payload: Vec<u8>) -> Vec<u8> {
        Envelope {
            schema_version: SCHEMA_VERSION,
            session: session.into(),
            sender: sender.into(),
            topic: topic.into(),
            tick,
            sim_time_ns: tick * 40_000_000,
            flags: 0,
            payload,
        }
        .to_bytes()
        .unwrap()
    }

    fn sample(sender: &str, topic: &str) -> JournalSample {
        JournalSample {
            sender: sender.into(),
            topic: topic.into(),
            encoding: "floe.PlantTruth.v1".into(),
            flags: 0,
            payload: vec![1, 2, 3],
        }
    }

    /// The observer applies the clock's checks to what the clock sends (session, sender and
    /// topic against the key, the schema version, the payload's type) and keeps the clock's
    /// checks on every journaled sample (a roster participant's declared output, a tick within
    /// the run).
    #[test]
    fn envelope_checks() {
        let mut rej = Rejections::default();
        let grant = encode(&StepGrant {
            through_tick: 9,
            state: ClockState::Finished,
            reason: "last tick reached".into(),
        })
        .unwrap();
        let journal = TickJournal {
            ticks: vec![JournalTick {
                tick: 3,
                samples: vec![sample("plant", "truth")],
            }],
        };
        let jbytes = encode(&journal).unwrap();
        let mut c = |key: &str, bytes: Vec<u8>| check("s1", key, &bytes, &mut rej);
        assert!(matches!(
            c(
                "floe/s1/clock/step",
                env("s1", CLOCK, "step", 9, grant.clone())
            ),
            Verdict::Grant(StepGrant {
                through_tick: 9,
                state: ClockState::Finished,
                ..
            })
        ));
        assert_eq!(
            c(
                "floe/s1/clock/ticks",
                env("s1", CLOCK, "ticks", 3, jbytes.clone())
            ),
            Verdict::Journal(journal)
        );
        // Another session; a participant's key; the wrong sender or topic in the envelope; a
        // journal where a grant belongs; an unknown clock topic; garbage; another version.
        assert_eq!(
            c(
                "floe/s1/clock/step",
                env("s2", CLOCK, "step", 9, grant.clone())
            ),
            Verdict::Reject
        );
        assert_eq!(
            c(
                "floe/s1/plant/truth",
                env("s1", "plant", "truth", 3, vec![1])
            ),
            Verdict::Reject
        );
        assert_eq!(
            c(
                "floe/s1/clock/step",
                env("s1", "plant", "step", 9, grant.clone())
            ),
            Verdict::Reject
        );
        assert_eq!(
            c(
                "floe/s1/clock/ticks",
                env("s1", CLOCK, "step", 9, grant.clone())
            ),
            Verdict::Reject
        );
        assert_eq!(
            c(
                "floe/s1/clock/step",
                env("s1", CLOCK, "step", 9, jbytes.clone())
            ),
            Verdict::Reject
        );
        assert_eq!(
            c(
                "floe/s1/clock/other",
                env("s1", CLOCK, "other", 9, grant.clone())
            ),
            Verdict::Reject
        );
        assert_eq!(c("floe/s1/clock/step", vec![1, 2]), Verdict::Reject);
        let mut wrong = env("s1", CLOCK, "step", 9, grant);
        wrong[0] ^= 0xff;
        assert_eq!(c("floe/s1/clock/step", wrong), Verdict::Reject);
        assert_eq!(rej.foreign_session, 1);
        assert_eq!(rej.unknown_sender, 1);
        assert_eq!(rej.mismatched_key, 6);

        let r = roster();
        let mut rej = Rejections::default();
        assert!(journaled(&r, 100, 3, sample("plant", "truth"), &mut rej).is_some());
        assert!(journaled(&r, 100, 3, sample("ghost", "truth"), &mut rej).is_none());
        assert!(journaled(&r, 100, 3, sample("plant", "other"), &mut rej).is_none());
        assert!(journaled(&r, 100, 101, sample("plant", "truth"), &mut rej).is_none());
        assert_eq!(
            (rej.unknown_sender, rej.mismatched_key, rej.ahead_of_grant),
            (1, 1, 1)
        );
    }
}
