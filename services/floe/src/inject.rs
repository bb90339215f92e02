//! Hostile-input manipulators for the failure tests: a separate Zenoh session (a foreign peer
//! as far as the bus can tell) that publishes bad or foreign samples onto a run's keys when the
//! clock reaches a tick. `floe testkit chain --inject KIND[:PARTICIPANT[/TOPIC]]@TICK` and
//! `floe run SCENARIO --inject …` (the target defaults to `chain2/value`; for a mission name a
//! topic such as `plant/truth`, `sensors/measurements`, `estimator/estimate`,
//! `controller/command`, `supervisor/mission`).
//!
//! | kind | what is published on `P/T` | documented outcome |
//! |---|---|---|
//! | `garbage` | the schema version, then 97 random bytes | fatal: bad sample from P on T (does not decode) |
//! | `truncated` | half a valid envelope | fatal: bad sample from P on T (truncated) |
//! | `oversized` | 1 MiB + 1 byte ([`floe_schemas::MAX_SAMPLE_BYTES`] + 1) | over links that fragment (`--loopback unix-batched`, `tcp`, a router): fatal, bad sample from P on T (exceeds the limit); on the default mesh, whose links carry one 64 KB frame, the receivers close their link to the injector and the run goes on unchanged |
//! | `version` | an envelope with schema version + 1 | fatal: bad sample from P on T (schema version) |
//! | `foreign-session` | valid envelopes of another session on P/T | rejected, counted |
//! | `unknown-sender` | valid envelopes on `intruder/T` | rejected, counted |
//! | `mismatch` | an envelope claiming sender `intruder` on P/T | rejected, counted |
//! | `stale` | an envelope for tick 0 on P/T | rejected, counted |
//! | `replay` | the last real sample seen on P/T, published again (a duplicated, out-of-order tick) | rejected, counted |
//! | `flood` | 2000 foreign-session and unknown-sender samples | rejected, counted; digest unchanged |
//! | `off-key` | a valid envelope of P/T on the session key itself (`floe/<s>`) and one on a key deeper than a participant's (`floe/<s>/intruder/T/deep`) | rejected, counted |
//!
//! Every fatal kind ends the run naming P, T and the tick the clock was at; every rejected kind
//! leaves the digest of the clean run unchanged.

use std::sync::{Arc, Mutex};

use floe_schemas::{encode, ChainValue, Envelope, MAX_SAMPLE_BYTES, SCHEMA_VERSION};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// The kinds `--inject` accepts.
pub const KINDS: &[&str] = &[
    "garbage",
    "truncated",
    "oversized",
    "version",
    "foreign-session",
    "unknown-sender",
    "mismatch",
    "stale",
    "replay",
    "flood",
    "off-key",
];

/// One injection.
#[derive(Debug, Clone, PartialEq)]
pub struct Injection {
    pub kind: String,
    /// The participant whose key is targeted.
    pub target: String,
    /// The topic on that participant's key.
    pub topic: String,
    pub tick: u64,
}

impl std::str::FromStr for Injection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (what, tick) = s
            .rsplit_once('@')
            .ok_or_else(|| format!("`{s}`: expected KIND[:PARTICIPANT[/TOPIC]]@TICK"))?;
        let tick = tick
            .parse()
            .map_err(|_| format!("`{s}`: tick `{tick}` is not a whole number"))?;
        let (kind, target) = what.split_once(':').unwrap_or((what, "chain2"));
        if !KINDS.contains(&kind) {
            return Err(format!("`{kind}`: expected one of {}", KINDS.join(", ")));
        }
        let (target, topic) = target.split_once('/').unwrap_or((target, "value"));
        let ok = |x: &str| {
            !x.is_empty()
                && x.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        };
        if !ok(target) || !ok(topic) {
            return Err(format!(
                "`{s}`: participant `{target}` and topic `{topic}` must be non-empty names of letters, digits, `-` or `_`"
            ));
        }
        Ok(Injection {
            kind: kind.into(),
            target: target.into(),
            topic: topic.into(),
            tick,
        })
    }
}

/// The last sample seen on one key, filled by its subscriber: (key, sample, subscriber).
type Seen = (
    String,
    Arc<Mutex<Option<Vec<u8>>>>,
    zenoh::pubsub::Subscriber<()>,
);

/// The foreign peer.
pub struct Injector {
    session: zenoh::Session,
    session_id: String,
    pending: Vec<Injection>,
    /// The last real sample seen on each replayed key (filled by subscribers).
    seen: Vec<Seen>,
    /// How many samples it published.
    pub published: u64,
}

fn envelope(session: &str, sender: &str, topic: &str, tick: u64) -> Envelope {
    let v = ChainValue {
        state: 0xdead_beef,
        inputs: vec![1, 2, 3],
        x: 0.5,
    };
    Envelope {
        schema_version: SCHEMA_VERSION,
        session: session.into(),
        sender: sender.into(),
        topic: topic.into(),
        tick,
        sim_time_ns: 0,
        flags: 0,
        payload: encode(&v).expect("chain value encodes"),
    }
}

fn bytes(e: &Envelope) -> Vec<u8> {
    e.to_bytes().expect("an injected envelope encodes")
}

impl Injector {
    pub fn new(
        opts: &floe_bus::BusOptions,
        pending: Vec<Injection>,
    ) -> Result<Self, floe_bus::BusError> {
        let mut o = opts.clone();
        o.listen = vec![];
        let session = floe_bus::open_session(&o)?;
        let mut seen = Vec::new();
        for i in pending.iter().filter(|i| i.kind == "replay") {
            let key = format!("floe/{}/{}/{}", opts.session, i.target, i.topic);
            let slot: Arc<Mutex<Option<Vec<u8>>>> = Arc::default();
            let s2 = slot.clone();
            let sub = session
                .declare_subscriber(key.clone())
                .callback(move |s| {
                    if let Ok(mut g) = s2.lock() {
                        *g = Some(s.payload().to_bytes().into_owned());
                    }
                })
                .wait()
                .map_err(|e| floe_bus::BusError::Zenoh(format!("injector on {key}: {e}")))?;
            seen.push((key, slot, sub));
        }
        Ok(Injector {
            session,
            session_id: opts.session.clone(),
            pending,
            seen,
            published: 0,
        })
    }

    fn put(&mut self, participant: &str, topic: &str, bytes: Vec<u8>) {
        let key = format!("floe/{}/{participant}/{topic}", self.session_id);
        self.put_on(key, bytes);
    }

    /// Publishes `bytes` on any key.
    fn put_on(&mut self, key: String, bytes: Vec<u8>) {
        let _ = self
            .session
            .put(key, bytes)
            .congestion_control(CongestionControl::Block)
            .wait();
        self.published += 1;
    }

    /// Publishes every injection due at `tick`. A `replay` with nothing seen yet on its key
    /// stays pending until a real sample has passed.
    pub fn at(&mut self, tick: u64) {
        let mut due: Vec<Injection> = Vec::new();
        let mut keep: Vec<Injection> = Vec::new();
        for i in std::mem::take(&mut self.pending) {
            if tick < i.tick {
                keep.push(i);
            } else if i.kind == "replay" {
                let key = format!("floe/{}/{}/{}", self.session_id, i.target, i.topic);
                let last = self
                    .seen
                    .iter()
                    .find(|(k, _, _)| *k == key)
                    .and_then(|(_, slot, _)| slot.lock().ok().and_then(|g| g.clone()));
                match last {
                    Some(b) => {
                        // Twice: once while the tick may still be open (a duplicate), once
                        // surely after it completed (out of order, stale).
                        self.put(&i.target, &i.topic, b.clone());
                        std::thread::sleep(std::time::Duration::from_millis(20));
                        self.put(&i.target, &i.topic, b);
                    }
                    None => keep.push(i),
                }
            } else {
                due.push(i);
            }
        }
        self.pending = keep;
        let s = self.session_id.clone();
        for inj in due {
            let (p, t) = (inj.target.as_str(), inj.topic.as_str());
            match inj.kind.as_str() {
                "garbage" => {
                    // A valid version prefix, then noise: exercises the decoder, not just the
                    // version check.
                    let mut x = 0x1234_5678_u64;
                    let mut b = SCHEMA_VERSION.to_le_bytes().to_vec();
                    b.extend((0..97).map(|_| {
                        x = floe_bus::testkit::splitmix64(x);
                        x as u8
                    }));
                    self.put(p, t, b);
                }
                "truncated" => {
                    let b = bytes(&envelope(&s, p, t, tick + 1));
                    self.put(p, t, b[..b.len() / 2].to_vec());
                }
                "oversized" => {
                    let mut b = bytes(&envelope(&s, p, t, tick + 1));
                    b.resize(MAX_SAMPLE_BYTES + 1, 0xAB);
                    self.put(p, t, b);
                }
                "version" => {
                    let mut e = envelope(&s, p, t, tick + 1);
                    e.schema_version = SCHEMA_VERSION + 1;
                    self.put(p, t, bytes(&e));
                }
                "foreign-session" => {
                    self.put(p, t, bytes(&envelope("another-session", p, t, tick + 1)))
                }
                "unknown-sender" => {
                    self.put("intruder", t, bytes(&envelope(&s, "intruder", t, tick + 1)))
                }
                "mismatch" => self.put(p, t, bytes(&envelope(&s, "intruder", t, tick + 1))),
                "stale" => self.put(p, t, bytes(&envelope(&s, p, t, 0))),
                "flood" => {
                    for i in 0..1000 {
                        self.put(p, t, bytes(&envelope("another-session", p, t, tick + i)));
                        self.put("intruder", t, bytes(&envelope(&s, "intruder", t, tick + i)));
                    }
                }
                "off-key" => {
                    let b = bytes(&envelope(&s, p, t, tick + 1));
                    self.put_on(format!("floe/{s}"), b.clone());
                    self.put_on(format!("floe/{s}/intruder/{t}/deep"), b);
                }
                _ => {}
            }
        }
    }
}
