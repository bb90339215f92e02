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

    /// The participants of the longest feedback loop, in causal order: a delayed edge
    /// `u → v` (v reads u's previous tick) closes a loop with the longest same-tick path
    /// `v → … → u`, and the loop with the most participants is returned (the first such in
    /// roster order on a tie). Empty when no delayed edge closes a loop of two or more.
    ///
    /// A loop runs strictly one participant after another, tick after tick (each tick of `v`
    /// waits for `u`'s previous one), so its members never compute at the same time: `floe
    /// run` places them on one CPU (`services/floe/src/placement.rs`), where each hand-off
    /// wakes a thread on the CPU that just went idle instead of another, halted, one. In the
    /// thesis mission it is plant → sensors → estimator → controller (the actuator command
    /// closes it); the supervisor's loop through the controller is shorter.
    pub fn longest_loop(&self) -> Vec<String> {
        let n = self.participants.len();
        let index = |name: &str| self.participants.iter().position(|q| q.name == name);
        let mut best: Vec<usize> = Vec::new();
        for (v, pv) in self.participants.iter().enumerate() {
            for edge in pv.inputs.iter().filter(|i| i.delayed) {
                let Some(u) = index(&edge.from) else { continue };
                if u < v {
                    continue; // a same-tick path only runs forward in the causal order
                }
                // Longest same-tick path from v to every later participant (count, previous).
                let mut len: Vec<Option<(usize, usize)>> = vec![None; n];
                len[v] = Some((1, v));
                for w in v + 1..=u {
                    len[w] = self.participants[w]
                        .inputs
                        .iter()
                        .filter(|i| !i.delayed)
                        .filter_map(|i| index(&i.from))
                        .filter_map(|x| len[x].map(|(l, _)| (l + 1, x)))
                        .max_by_key(|&(l, x)| (l, std::cmp::Reverse(x)));
                }
                let Some((l, _)) = len[u] else { continue };
                if l > best.len() {
                    let mut path = vec![u];
                    let mut at = u;
                    while at != v {
                        at = len[at].map(|(_, prev)| prev).unwrap_or(v);
                        path.push(at);
                    }
                    path.reverse();
                    best = path;
                }
            }
        }
        if best.len() < 2 {
            return Vec::new();
        }
        best.into_iter()
            .map(|i| self.participants[i].name.clone())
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

    fn part(name: &str, inputs: &[(&str, bool)]) -> ParticipantSpec {
        ParticipantSpec {
            name: name.into(),
            every: 1,
            inputs: inputs
                .iter()
                .map(|&(from, delayed)| InputSpec {
                    from: from.into(),
                    topic: "out".into(),
                    delayed,
                })
                .collect(),
            outputs: vec!["out".into()],
        }
    }

    fn roster(participants: Vec<ParticipantSpec>) -> Roster {
        let r = Roster {
            participants,
            observers: vec!["recorder".into()],
        };
        r.validate().expect("valid roster");
        r
    }

    /// The test chain is one loop of all five.
    #[test]
    fn the_chain_is_one_loop() {
        let names: Vec<String> = (0..5).map(crate::testkit::chain_name).collect();
        assert_eq!(crate::testkit::chain_roster(false).longest_loop(), names);
        assert_eq!(crate::testkit::chain_roster(true).longest_loop(), names);
    }

    /// The mission's shape: the command closes plant → sensors → estimator → controller; the
    /// supervisor's loop through the controller (its mission command) is shorter, and the
    /// supervisor reads everyone without being on the longest loop.
    #[test]
    fn the_longest_loop_of_the_mission_leaves_the_supervisor_out() {
        let r = roster(vec![
            part("plant", &[("controller", true)]),
            part("sensors", &[("plant", false)]),
            part("estimator", &[("sensors", false)]),
            part("controller", &[("estimator", false), ("supervisor", true)]),
            part(
                "supervisor",
                &[
                    ("plant", false),
                    ("sensors", false),
                    ("estimator", false),
                    ("controller", false),
                ],
            ),
        ]);
        assert_eq!(
            r.longest_loop(),
            ["plant", "sensors", "estimator", "controller"]
        );
    }

    /// The longest same-tick path is taken, not the direct edge; a shortcut does not shorten it.
    #[test]
    fn the_longest_path_closes_the_loop() {
        let r = roster(vec![
            part("a", &[("d", true)]),
            part("b", &[("a", false)]),
            part("c", &[("b", false), ("a", false)]),
            part("d", &[("a", false), ("c", false)]),
        ]);
        assert_eq!(r.longest_loop(), ["a", "b", "c", "d"]);
    }

    /// Without a delayed edge there is no loop, and a participant reading only its own
    /// previous tick is no loop of two.
    #[test]
    fn no_loop_without_feedback() {
        let open = roster(vec![
            part("a", &[]),
            part("b", &[("a", false)]),
            part("c", &[("b", false)]),
        ]);
        assert!(open.longest_loop().is_empty());
        let own = roster(vec![part("a", &[("a", true)]), part("b", &[("a", false)])]);
        assert!(own.longest_loop().is_empty());
        // A delayed edge from an earlier participant closes no same-tick path.
        let back = roster(vec![part("a", &[]), part("b", &[("a", true)])]);
        assert!(back.longest_loop().is_empty());
    }
}
