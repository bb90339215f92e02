//! Hostile-input manipulators for the failure tests: a separate Zenoh session (a foreign peer
//! as far as the bus can tell) that publishes bad or foreign samples onto a run's keys when the
//! clock reaches a tick. `floe testkit chain --inject KIND@TICK`.
//!
//! | kind | what is published | documented outcome |
//! |---|---|---|
//! | `garbage:P` | random bytes on `P/value` | fatal: bad sample from P (does not decode) |
//! | `truncated:P` | half an envelope on `P/value` | fatal: bad sample from P (truncated) |
//! | `version:P` | an envelope with schema version + 1 | fatal: bad sample from P (schema version) |
//! | `foreign-session` | valid envelopes of another session on chain2's key | rejected, counted |
//! | `unknown-sender` | valid envelopes on `intruder/value` | rejected, counted |
//! | `mismatch` | an envelope claiming chain1 on chain2's key | rejected, counted |
//! | `stale` | an envelope for tick 0 on chain2's key | rejected, counted |
//! | `flood` | 2000 foreign-session and unknown-sender samples | rejected, counted; digest unchanged |

use floe_schemas::{encode, ChainValue, Envelope, SCHEMA_VERSION};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// One injection.
#[derive(Debug, Clone, PartialEq)]
pub struct Injection {
    pub kind: String,
    pub target: String,
    pub tick: u64,
}

impl std::str::FromStr for Injection {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (what, tick) = s
            .rsplit_once('@')
            .ok_or_else(|| format!("`{s}`: expected KIND[:PARTICIPANT]@TICK"))?;
        let tick = tick
            .parse()
            .map_err(|_| format!("`{s}`: tick `{tick}` is not a whole number"))?;
        let (kind, target) = what.split_once(':').unwrap_or((what, "chain2"));
        const KINDS: &[&str] = &[
            "garbage",
            "truncated",
            "version",
            "foreign-session",
            "unknown-sender",
            "mismatch",
            "stale",
            "flood",
        ];
        if !KINDS.contains(&kind) {
            return Err(format!("`{kind}`: expected one of {}", KINDS.join(", ")));
        }
        Ok(Injection {
            kind: kind.into(),
            target: target.into(),
            tick,
        })
    }
}

/// The foreign peer.
pub struct Injector {
    session: zenoh::Session,
    session_id: String,
    pending: Vec<Injection>,
    /// How many samples it published.
    pub published: u64,
}

fn envelope(session: &str, sender: &str, tick: u64) -> Envelope {
    let v = ChainValue {
        state: 0xdead_beef,
        inputs: vec![1, 2, 3],
        x: 0.5,
    };
    Envelope {
        schema_version: SCHEMA_VERSION,
        session: session.into(),
        sender: sender.into(),
        topic: "value".into(),
        tick,
        sim_time_ns: 0,
        flags: 0,
        payload: encode(&v).expect("chain value encodes"),
    }
}

impl Injector {
    pub fn new(
        opts: &floe_bus::BusOptions,
        pending: Vec<Injection>,
    ) -> Result<Self, floe_bus::BusError> {
        let mut o = opts.clone();
        o.listen = vec![];
        let session = floe_bus::open_session(&o)?;
        Ok(Injector {
            session,
            session_id: opts.session.clone(),
            pending,
            published: 0,
        })
    }

    fn put(&mut self, participant: &str, bytes: Vec<u8>) {
        let key = format!("floe/{}/{participant}/value", self.session_id);
        let _ = self
            .session
            .put(key, bytes)
            .congestion_control(CongestionControl::Block)
            .wait();
        self.published += 1;
    }

    /// Publishes every injection due at `tick`.
    pub fn at(&mut self, tick: u64) {
        let due: Vec<Injection> = self
            .pending
            .iter()
            .filter(|i| tick >= i.tick)
            .cloned()
            .collect();
        self.pending.retain(|i| tick < i.tick);
        let s = self.session_id.clone();
        for inj in due {
            let t = inj.target.as_str();
            match inj.kind.as_str() {
                "garbage" => {
                    // A valid version prefix, then noise: exercises the decoder, not just the
                    // version check.
                    let mut x = 0x1234_5678_u64;
                    let mut bytes = SCHEMA_VERSION.to_le_bytes().to_vec();
                    bytes.extend((0..97).map(|_| {
                        x = floe_bus::testkit::splitmix64(x);
                        x as u8
                    }));
                    self.put(t, bytes);
                }
                "truncated" => {
                    let b = envelope(&s, t, tick + 1).to_bytes().unwrap();
                    self.put(t, b[..b.len() / 2].to_vec());
                }
                "version" => {
                    let mut e = envelope(&s, t, tick + 1);
                    e.schema_version = SCHEMA_VERSION + 1;
                    self.put(t, e.to_bytes().unwrap());
                }
                "foreign-session" => self.put(
                    t,
                    envelope("another-session", t, tick + 1).to_bytes().unwrap(),
                ),
                "unknown-sender" => self.put(
                    "intruder",
                    envelope(&s, "intruder", tick + 1).to_bytes().unwrap(),
                ),
                "mismatch" => self.put(t, envelope(&s, "chain1", tick + 1).to_bytes().unwrap()),
                "stale" => self.put(t, envelope(&s, t, 0).to_bytes().unwrap()),
                "flood" => {
                    for i in 0..1000 {
                        self.put(
                            t,
                            envelope("another-session", t, tick + i).to_bytes().unwrap(),
                        );
                        self.put(
                            "intruder",
                            envelope(&s, "intruder", tick + i).to_bytes().unwrap(),
                        );
                    }
                }
                _ => {}
            }
        }
    }
}
