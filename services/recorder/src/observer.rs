//! A read-only observer of a distributed run over Zenoh (the recorder's process).
//!
//! Protocol (the observer's part of the one in `floe_bus::zenoh_bus`):
//! 1. **Join.** Subscribe to the clock's journal `floe/<s>/clock/ticks`, then declare
//!    `floe/<s>/<name>/alive`. Once the `alive` tokens of every roster member and of the clock
//!    are seen, declare `floe/<s>/<name>/ready`. The clock lists observers in
//!    `Roster::observers` and does not start tick 0 before they are ready, so the observer
//!    misses no journal.
//! 2. **Ticks.** The clock sends every tick it completes in a [`TickJournal`] on
//!    `floe/<s>/clock/ticks` (every 250 ticks or 50 ms, and a last one as it ends the run).
//!    The observer subscribes neither to the participants' samples nor to the clock's grants:
//!    with one subscriber fewer on every key, no participant publishes to it, one journal
//!    message replaces up to 1,250 sample messages, and it does not wake for the ≈ 6,000
//!    running grants of a thesis mission. The journal's envelope must decode with this build's schema version
//!    and carry this session, the clock as sender and the key's topic; each journaled sample
//!    must be a declared output of a roster participant at a tick within the run. Anything
//!    else is rejected and counted, never used. Samples are completed per tick in order by the
//!    same [`TickCollector`] the clock uses and handed to the sink. The observer's collector
//!    counts samples but does not hash them ([`floe_bus::RunDigest::counting_only`]): the
//!    run's digest is the clock's.
//! 3. **End.** The clock's last journal carries the grant that ends the run. `Finished` for
//!    tick T: complete every tick up to T, then return. `Failed` at tick T (the clock's first
//!    incomplete tick): complete what arrives of ticks < T for a short grace, then return with
//!    the clock's reason. The clock's `alive` token disappearing (a clock that dies without a
//!    last journal) ends the observation the same way. The observer never publishes a
//!    sample: it cannot change the run.

use std::collections::BTreeSet;
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::{Duration, Instant};

use floe_bus::{
    open_session, BusError, BusOptions, Offer, Rejections, Roster, RunSummary, TickCollector,
    TickSample, TickSink, CLOCK,
};
use floe_schemas::{BusSample, ClockState, Envelope, JournalSample, TickJournal};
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
    /// What the observer completed: its ticks and samples (its digest is empty: the observer
    /// counts, the clock hashes).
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

/// The checks on one sample on the clock's journal key, as a pure function: the envelope must
/// decode and name this session, the clock and the key's topic, and carry a [`TickJournal`].
/// `None` when rejected (counted).
fn check(session: &str, key: &str, bytes: &[u8], rej: &mut Rejections) -> Option<TickJournal> {
    let Some((sender, topic)) = split_key(key, session) else {
        rej.unknown_sender += 1;
        return None;
    };
    if sender != CLOCK {
        rej.unknown_sender += 1;
        return None;
    }
    let env = match Envelope::from_bytes(bytes) {
        Ok(env) if env.session != session => {
            rej.foreign_session += 1;
            return None;
        }
        Ok(env) if env.sender == CLOCK && env.topic == topic && topic == TickJournal::TOPIC => env,
        _ => {
            rej.mismatched_key += 1;
            return None;
        }
    };
    let journal = env.open::<TickJournal>().ok();
    if journal.is_none() {
        rej.mismatched_key += 1;
    }
    journal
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
        .declare_subscriber(floe_schemas::key(s, CLOCK, TickJournal::TOPIC))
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
    // The run's digest is the clock's; the observer only counts (no hashing per sample).
    collector.digest = floe_bus::RunDigest::counting_only();
    let mut alive: BTreeSet<String> = BTreeSet::new();
    let mut needed: BTreeSet<String> = roster.members().into_iter().collect();
    needed.insert(CLOCK.to_string());
    let mut early: Vec<Event> = Vec::new();
    // Longer than the clock's wait, so that the clock reports who is missing.
    let waits = opts.join_timeout + floe_bus::PARTICIPANT_JOIN_GRACE;
    let deadline = Instant::now() + waits;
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
                timeout_s: waits.as_secs_f64(),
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
            Event::Sample { key, bytes } => {
                let Some(journal) = check(s, &key, &bytes, &mut rej) else {
                    continue;
                };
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
                match journal.end {
                    None => {}
                    Some(g) if g.state == ClockState::Finished => {
                        collector.final_tick = collector.final_tick.min(g.through_tick);
                        ending = Some((g.through_tick, None));
                        last_progress = Instant::now();
                    }
                    Some(g) => {
                        let reason = match g.state {
                            ClockState::Failed => g.reason,
                            // A last journal always ends the run: `Running` there is the
                            // clock's bug, reported as such rather than waited out.
                            _ => format!("the clock's last journal carries {:?}", g.state),
                        };
                        ending = Some((g.through_tick, Some(reason)));
                        last_progress = Instant::now();
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use floe_bus::{InputSpec, ParticipantSpec};
    use floe_schemas::{encode, JournalTick, StepGrant, SCHEMA_VERSION};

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
    /// topic against the key, the schema version, the payload's type), takes nothing but the
    /// journal, and keeps the clock's checks on every journaled sample (a roster participant's
    /// declared output, a tick within the run).
    #[test]
    fn envelope_checks() {
        let mut rej = Rejections::default();
        let end = StepGrant {
            through_tick: 9,
            state: ClockState::Finished,
            reason: "last tick reached".into(),
        };
        let grant = encode(&end).unwrap();
        let journal = TickJournal {
            ticks: vec![JournalTick {
                tick: 3,
                samples: vec![sample("plant", "truth")],
            }],
            end: None,
        };
        let last = TickJournal {
            ticks: vec![],
            end: Some(end),
        };
        let jbytes = encode(&journal).unwrap();
        let mut c = |key: &str, bytes: Vec<u8>| check("s1", key, &bytes, &mut rej);
        assert_eq!(
            c(
                "floe/s1/clock/ticks",
                env("s1", CLOCK, "ticks", 3, jbytes.clone())
            ),
            Some(journal)
        );
        assert_eq!(
            c(
                "floe/s1/clock/ticks",
                env("s1", CLOCK, "ticks", 9, encode(&last).unwrap())
            ),
            Some(last)
        );
        // Another session; a participant's key; the wrong sender or topic in the envelope; a
        // grant where a journal belongs; the grant key; an unknown clock topic; garbage;
        // another version.
        assert_eq!(
            c(
                "floe/s1/clock/ticks",
                env("s2", CLOCK, "ticks", 3, jbytes.clone())
            ),
            None
        );
        assert_eq!(
            c(
                "floe/s1/plant/truth",
                env("s1", "plant", "truth", 3, vec![1])
            ),
            None
        );
        assert_eq!(
            c(
                "floe/s1/clock/ticks",
                env("s1", "plant", "ticks", 3, jbytes.clone())
            ),
            None
        );
        assert_eq!(
            c(
                "floe/s1/clock/ticks",
                env("s1", CLOCK, "step", 3, jbytes.clone())
            ),
            None
        );
        assert_eq!(
            c(
                "floe/s1/clock/ticks",
                env("s1", CLOCK, "ticks", 9, grant.clone())
            ),
            None
        );
        assert_eq!(
            c("floe/s1/clock/step", env("s1", CLOCK, "step", 9, grant)),
            None
        );
        assert_eq!(
            c(
                "floe/s1/clock/other",
                env("s1", CLOCK, "other", 9, jbytes.clone())
            ),
            None
        );
        assert_eq!(c("floe/s1/clock/ticks", vec![1, 2]), None);
        let mut wrong = env("s1", CLOCK, "ticks", 3, jbytes);
        wrong[0] ^= 0xff;
        assert_eq!(c("floe/s1/clock/ticks", wrong), None);
        assert_eq!(rej.foreign_session, 1);
        assert_eq!(rej.unknown_sender, 1);
        assert_eq!(rej.mismatched_key, 7);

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
