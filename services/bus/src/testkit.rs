//! The test chain: five participants with seeded state and no physics, wired like the real
//! loop (chain0 → chain1 → … → chain4, and chain4 back to chain0 across the tick). It exercises
//! the backbone alone: determinism across transports, failure detection, foreign samples.

use floe_schemas::{ChainValue, FLAG_END_OF_RUN};

use crate::{InputSpec, Inputs, Output, Participant, ParticipantSpec, Roster, StepError};

/// Number of participants in the chain.
pub const CHAIN_LEN: usize = 5;

/// The name of chain participant `i`.
pub fn chain_name(i: usize) -> String {
    format!("chain{i}")
}

/// The chain's roster. With `decimate`, chain3 runs every 2nd tick (exercising rates).
pub fn chain_roster(decimate: bool) -> Roster {
    let participants = (0..CHAIN_LEN)
        .map(|i| {
            let inputs = if i == 0 {
                vec![InputSpec {
                    from: chain_name(CHAIN_LEN - 1),
                    topic: "value".into(),
                    delayed: true,
                }]
            } else {
                vec![InputSpec {
                    from: chain_name(i - 1),
                    topic: "value".into(),
                    delayed: false,
                }]
            };
            ParticipantSpec {
                name: chain_name(i),
                every: if decimate && i == 3 { 2 } else { 1 },
                inputs,
                outputs: vec!["value".into()],
            }
        })
        .collect();
    Roster {
        participants,
        observers: vec![],
    }
}

/// SplitMix64: the seed mixer used across floe (documented, stable, platform independent).
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A chain participant: mixes its inputs into a seeded state each tick.
pub struct ChainParticipant {
    pub index: usize,
    pub state: u64,
    /// Ends the run after this tick (sets FLAG_END_OF_RUN), if set.
    pub end_at: Option<u64>,
    /// Fails (a typed core error) at this tick, if set.
    pub fail_at: Option<u64>,
    /// Payload filler bytes, to size samples like the real run's.
    pub pad: usize,
}

impl ChainParticipant {
    pub fn new(index: usize, seed: u64) -> Self {
        ChainParticipant {
            index,
            state: splitmix64(seed ^ splitmix64(index as u64 + 1)),
            end_at: None,
            fail_at: None,
            pad: 0,
        }
    }
}

impl Participant for ChainParticipant {
    fn step(
        &mut self,
        tick: u64,
        _sim_time_ns: u64,
        inputs: &Inputs<'_>,
    ) -> Result<Vec<Output>, StepError> {
        if self.fail_at == Some(tick) {
            return Err(StepError::Core(format!(
                "injected failure in chain{}",
                self.index
            )));
        }
        let mut seen = Vec::new();
        for i in 0..inputs.specs.len() {
            if let Some(v) = inputs.get::<ChainValue>(i)? {
                seen.push(v.state);
            }
        }
        let mut s = self.state ^ tick;
        for v in &seen {
            s = splitmix64(s ^ v);
        }
        self.state = splitmix64(s);
        let mut all = seen;
        all.extend(std::iter::repeat_n(self.state, self.pad / 8));
        let value = ChainValue {
            state: self.state,
            inputs: all,
            x: (self.state >> 11) as f64 / (1u64 << 53) as f64,
        };
        let flags = if self.end_at == Some(tick) {
            FLAG_END_OF_RUN
        } else {
            0
        };
        Ok(vec![Output::of("value", &value, flags)?])
    }
}
