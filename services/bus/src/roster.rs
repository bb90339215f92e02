//! The roster: who takes part in a run, at what rate, reading what from whom.
//!
//! The roster order is the causal order within a tick (plant → sensors → estimator →
//! controller → supervisor). A same-tick input must come from an earlier participant; an edge
//! declared `delayed` reads the sender's output of the previous tick it ran (the actuator
//! command back to the plant), so the loop closes without a cycle inside a tick.
//!
//! Rates are whole multiples of the base step: a participant with `every = d` runs at ticks
//! k ≡ 0 (mod d). At tick k it reads, from an input with rate d_u, the sample of tick
//! ⌊k/d_u⌋·d_u (same-tick) or ⌊(k−1)/d_u⌋·d_u (delayed; none at k = 0). Which sample a
//! participant reads is therefore fixed by the roster, never by arrival order.

use crate::BusError;

/// One input edge of a participant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputSpec {
    /// Sending participant.
    pub from: String,
    /// Its topic.
    pub topic: String,
    /// True for an edge that crosses into the next tick.
    pub delayed: bool,
}

/// A participant that computes every `every` ticks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParticipantSpec {
    pub name: String,
    /// Decimation: runs at ticks that are multiples of this (≥ 1).
    pub every: u64,
    /// Inputs, in the order the participant's `step` receives them.
    pub inputs: Vec<InputSpec>,
    /// Topics it publishes at every tick it runs.
    pub outputs: Vec<String>,
}

/// The whole roster of a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Roster {
    /// Participants in causal order.
    pub participants: Vec<ParticipantSpec>,
    /// Read-only observers (e.g. the recorder) that must be present before tick 0.
    pub observers: Vec<String>,
}

/// The tick of the sample a participant reads from an input at tick `k`, if any.
pub fn input_tick(k: u64, sender_every: u64, delayed: bool) -> Option<u64> {
    if delayed {
        if k == 0 {
            None
        } else {
            Some((k - 1) / sender_every * sender_every)
        }
    } else {
        Some(k / sender_every * sender_every)
    }
}

/// Names that the bus reserves for itself.
pub const RESERVED: &[&str] = &["clock", "floe"];

/// Topic names that the bus uses on a participant's own keys (`floe/<s>/<name>/<topic>`): the
/// liveliness tokens, the status queryable and the batch a mesh member sends the clock.
pub const RESERVED_TOPICS: &[&str] = &["alive", "ready", "status", "batch"];

/// Checks a name is usable as a key-expression chunk.
pub fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

impl Roster {
    /// Validates names, rates and the causal order of every same-tick edge.
    pub fn validate(&self) -> Result<(), BusError> {
        let bad = |m: String| Err(BusError::Roster(m));
        let mut seen: Vec<&str> = Vec::new();
        for p in &self.participants {
            if !valid_name(&p.name) || RESERVED.contains(&p.name.as_str()) {
                return bad(format!(
                    "participant name `{}`: expected 1-64 characters of [A-Za-z0-9_-], not `clock`/`floe`",
                    p.name
                ));
            }
            if seen.contains(&p.name.as_str()) {
                return bad(format!("participant `{}` is declared twice", p.name));
            }
            if p.every == 0 {
                return bad(format!(
                    "participant `{}`: rate `every` must be ≥ 1 tick",
                    p.name
                ));
            }
            if p.outputs.is_empty() {
                return bad(format!("participant `{}` declares no output topic", p.name));
            }
            for t in &p.outputs {
                if !valid_name(t) {
                    return bad(format!("participant `{}`: bad topic name `{t}`", p.name));
                }
                if RESERVED_TOPICS.contains(&t.as_str()) {
                    return bad(format!(
                        "participant `{}`: topic name `{t}` is the bus's own (reserved: {})",
                        p.name,
                        RESERVED_TOPICS.join(", ")
                    ));
                }
            }
            for i in &p.inputs {
                let Some(src) = self.participants.iter().find(|q| q.name == i.from) else {
                    return bad(format!(
                        "participant `{}` reads from `{}`, which is not in the roster",
                        p.name, i.from
                    ));
                };
                if !src.outputs.contains(&i.topic) {
                    return bad(format!(
                        "participant `{}` reads topic `{}` that `{}` does not publish",
                        p.name, i.topic, i.from
                    ));
                }
                if !i.delayed && !seen.contains(&i.from.as_str()) {
                    return bad(format!(
                        "participant `{}` reads `{}/{}` within the tick, but `{}` does not come before it \
                         in the causal order: declare the edge delayed or reorder the roster",
                        p.name, i.from, i.topic, i.from
                    ));
                }
            }
            seen.push(&p.name);
        }
        for o in &self.observers {
            if !valid_name(o) || seen.contains(&o.as_str()) {
                return bad(format!("observer name `{o}` is invalid or taken"));
            }
        }
        Ok(())
    }

    /// The participant called `name`.
    pub fn get(&self, name: &str) -> Option<&ParticipantSpec> {
        self.participants.iter().find(|p| p.name == name)
    }

    /// Everyone the clock waits for before tick 0 (participants, then observers).
    pub fn members(&self) -> Vec<String> {
        self.participants
            .iter()
            .map(|p| p.name.clone())
            .chain(self.observers.iter().cloned())
            .collect()
    }

    /// Participants that run at tick `k`, in causal order.
    pub fn scheduled(&self, k: u64) -> impl Iterator<Item = &ParticipantSpec> {
        self.participants
            .iter()
            .filter(move |p| k.is_multiple_of(p.every))
    }

    /// The (sender, topic) pairs a complete tick `k` must contain, in causal order.
    pub fn expected_outputs(&self, k: u64) -> Vec<(String, String)> {
        self.scheduled(k)
            .flat_map(|p| p.outputs.iter().map(|t| (p.name.clone(), t.clone())))
            .collect()
    }

    /// Number of sequential hops on the longest same-tick chain plus the delayed edge that
    /// closes the loop (for the bus-floor benchmark).
    pub fn critical_hops(&self) -> usize {
        let mut depth: Vec<usize> = Vec::new();
        for (idx, p) in self.participants.iter().enumerate() {
            let d = p
                .inputs
                .iter()
                .filter(|i| !i.delayed)
                .filter_map(|i| self.participants.iter().position(|q| q.name == i.from))
                .map(|j| depth[j] + 1)
                .max()
                .unwrap_or(0);
            let _ = idx;
            depth.push(d);
        }
        let has_loop = self
            .participants
            .iter()
            .any(|p| p.inputs.iter().any(|i| i.delayed));
        depth.into_iter().max().unwrap_or(0) + usize::from(has_loop)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A participant cannot declare a topic the bus uses on its keys (the Python roster words
    /// it the same: `python/tests/test_roster.py`).
    #[test]
    fn the_bus_topics_are_reserved() {
        for t in RESERVED_TOPICS {
            let r = Roster {
                participants: vec![ParticipantSpec {
                    name: "a".into(),
                    every: 1,
                    inputs: vec![],
                    outputs: vec![t.to_string()],
                }],
                observers: vec![],
            };
            let e = r.validate().expect_err(t).to_string();
            assert!(
                e.contains(&format!("topic name `{t}` is the bus's own")),
                "{e}"
            );
        }
    }
}
