//! A read-only observer of a distributed run over Zenoh (the recorder's process).
//!
//! Protocol (the observer's part of the one in `floe_bus::zenoh_bus`):
//! 1. **Join.** Subscribe to `floe/<s>/**`, then declare `floe/<s>/<name>/alive`. Once the
//!    `alive` tokens of every roster member and of the clock are seen, declare
//!    `floe/<s>/<name>/ready`. The clock lists observers in `Roster::observers` and does not
//!    start tick 0 before they are ready, so the observer misses no sample.
//! 2. **Ticks.** The same envelope checks as the clock: the key must be
//!    `floe/<s>/<sender>/<topic>` of a roster participant and one of its declared outputs, the
//!    envelope must decode with this build's schema version and carry this session, sender and
//!    topic, and its tick must lie within the run. Anything else is rejected and counted, never
//!    used. Samples are completed per tick in order by the same [`TickCollector`] the clock
//!    uses (so the observer's digest equals the run's) and handed to the sink.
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
use floe_schemas::{ClockState, Envelope, StepGrant};
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// How long the observer waits for stragglers after the clock failed the run.
pub const FAILED_GRACE: Duration = Duration::from_millis(300);

enum Event {
    Sample {
        key: String,
        encoding: String,
        bytes: Vec<u8>,
    },
    Token {
        key: String,
        present: bool,
    },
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
    /// A participant's sample for the collector.
    Keep(u64, TickSample),
    /// A clock grant.
    Grant(StepGrant),
    /// Rejected (counted).
    Reject,
}

/// The clock's envelope checks, as a pure function of one sample.
fn check(
    roster: &Roster,
    session: &str,
    last_tick: u64,
    key: &str,
    encoding: String,
    bytes: &[u8],
    rej: &mut Rejections,
) -> Verdict {
    let Some((sender, topic)) = split_key(key, session) else {
        rej.unknown_sender += 1;
        return Verdict::Reject;
    };
    if sender == CLOCK {
        return match Envelope::from_bytes(bytes) {
            Ok(env) if env.session == session && env.sender == CLOCK && env.topic == topic => {
                match env.open::<StepGrant>() {
                    Ok(g) => Verdict::Grant(g),
                    Err(_) => {
                        rej.mismatched_key += 1;
                        Verdict::Reject
                    }
                }
            }
            Ok(env) if env.session != session => {
                rej.foreign_session += 1;
                Verdict::Reject
            }
            _ => {
                rej.mismatched_key += 1;
                Verdict::Reject
            }
        };
    }
    let Some(spec) = roster.get(sender) else {
        rej.unknown_sender += 1;
        return Verdict::Reject;
    };
    let Ok(env) = Envelope::from_bytes(bytes) else {
        // The clock ends the run on an undecodable sample from a member; the observer
        // ignores it and hears about the failure from the clock.
        rej.mismatched_key += 1;
        return Verdict::Reject;
    };
    if env.session != session {
        rej.foreign_session += 1;
        return Verdict::Reject;
    }
    if env.sender != sender || env.topic != topic || !spec.outputs.iter().any(|t| t == topic) {
        rej.mismatched_key += 1;
        return Verdict::Reject;
    }
    if env.tick > last_tick {
        rej.ahead_of_grant += 1;
        return Verdict::Reject;
    }
    Verdict::Keep(
        env.tick,
        TickSample {
            sender: sender.to_string(),
            topic: topic.to_string(),
            encoding,
            flags: env.flags,
            payload: env.payload,
        },
    )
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
    let _all = session
        .declare_subscriber(format!("floe/{s}/**"))
        .callback(move |smp| {
            let _ = stx.send(Event::Sample {
                key: smp.key_expr().as_str().to_string(),
                encoding: smp.encoding().to_string(),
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
                    ending = Some((
                        collector.next,
                        Some(format!("the clock disappeared at tick {}", collector.next)),
                    ));
                    last_progress = Instant::now();
                }
            }
            Event::Sample {
                key,
                encoding,
                bytes,
            } => match check(roster, s, last_tick, &key, encoding, &bytes, &mut rej) {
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
                Verdict::Keep(tick, sample) => {
                    match collector.add(tick, sample) {
                        Ok(Offer::Kept) => {}
                        Ok(Offer::Duplicate) => rej.duplicates += 1,
                        Ok(Offer::Stale) => rej.stale += 1,
                        // Two payloads for one tick: the clock fails the run; keep the first.
                        Err(_) => rej.duplicates += 1,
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
    use floe_schemas::{encode, SCHEMA_VERSION};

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

    fn env(session: &str, sender: &str, topic: &str, tick: u64) -> Vec<u8> {
        Envelope {
            schema_version: SCHEMA_VERSION,
            session: session.into(),
            sender: sender.into(),
            topic: topic.into(),
            tick,
            sim_time_ns: tick * 40_000_000,
            flags: 0,
            payload: vec![1, 2, 3],
        }
        .to_bytes()
        .unwrap()
    }

    /// The observer applies the clock's checks: session, sender/topic against the key, the
    /// roster's outputs, the schema version, the run's last tick.
    #[test]
    fn envelope_checks() {
        let r = roster();
        let mut rej = Rejections::default();
        let mut c =
            |key: &str, bytes: Vec<u8>| check(&r, "s1", 100, key, String::new(), &bytes, &mut rej);
        assert!(matches!(
            c("floe/s1/plant/truth", env("s1", "plant", "truth", 3)),
            Verdict::Keep(3, _)
        ));
        assert_eq!(
            c("floe/s1/plant/truth", env("s2", "plant", "truth", 3)),
            Verdict::Reject
        );
        assert_eq!(
            c("floe/s1/plant/truth", env("s1", "sensors", "truth", 3)),
            Verdict::Reject
        );
        assert_eq!(
            c("floe/s1/plant/other", env("s1", "plant", "other", 3)),
            Verdict::Reject
        );
        assert_eq!(
            c("floe/s1/ghost/truth", env("s1", "ghost", "truth", 3)),
            Verdict::Reject
        );
        assert_eq!(
            c("floe/s1/plant/truth", env("s1", "plant", "truth", 101)),
            Verdict::Reject
        );
        let mut wrong = env("s1", "plant", "truth", 3);
        wrong[0] ^= 0xff;
        assert_eq!(c("floe/s1/plant/truth", wrong), Verdict::Reject);
        assert_eq!(c("floe/s1/plant/truth", vec![1, 2]), Verdict::Reject);
        let grant = Envelope {
            schema_version: SCHEMA_VERSION,
            session: "s1".into(),
            sender: CLOCK.into(),
            topic: "step".into(),
            tick: 9,
            sim_time_ns: 0,
            flags: 0,
            payload: encode(&StepGrant {
                through_tick: 9,
                state: ClockState::Finished,
                reason: "last tick reached".into(),
            })
            .unwrap(),
        }
        .to_bytes()
        .unwrap();
        assert!(matches!(
            c("floe/s1/clock/step", grant),
            Verdict::Grant(StepGrant {
                through_tick: 9,
                state: ClockState::Finished,
                ..
            })
        ));
        assert_eq!(rej.foreign_session, 1);
        assert_eq!(rej.unknown_sender, 1);
        assert_eq!(rej.ahead_of_grant, 1);
        assert_eq!(rej.mismatched_key, 4);
    }
}
