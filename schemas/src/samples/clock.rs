//! clock → every participant: the lockstep grant and the end of the run.

use crate::{codec::BusSample, schema_enum, schema_struct};

schema_enum! {
    /// What the clock tells the participants.
    pub enum ClockState {
        /// Run every tick up to and including `through_tick`.
        Running,
        /// The run is over after `through_tick`: finish it and exit cleanly.
        Finished,
        /// The run failed: exit now.
        Failed,
    }
}

schema_struct! {
    /// The clock's grant: participants may compute ticks up to `through_tick`. Grants are
    /// idempotent and monotone, so a repeated or late one is harmless.
    pub struct StepGrant {
        /// Highest tick participants may compute.
        pub through_tick: u64,
        /// Running, finished or failed.
        pub state: ClockState,
        /// Why the run ended (empty while running).
        pub reason: String,
    }
}

impl BusSample for StepGrant {
    const NAME: &'static str = "StepGrant";
    const SENDER: &'static str = "clock";
    const TOPIC: &'static str = "step";
    const RATE: &'static str = "every few ticks";
}
