//! The test chain's sample: five seeded test participants, no physics (backbone tests).

use crate::{codec::BusSample, schema_struct};

schema_struct! {
    /// Output of a test-chain participant at tick k.
    pub struct ChainValue {
        /// The participant's seeded state after this tick.
        pub state: u64,
        /// The values of its inputs it mixed in, in input order.
        pub inputs: Vec<u64>,
        /// A float derived from the state, to exercise f64 encoding.
        pub x: f64,
    }
}

impl BusSample for ChainValue {
    const NAME: &'static str = "ChainValue";
    const SENDER: &'static str = "*";
    const TOPIC: &'static str = "value";
    const RATE: &'static str = "every tick";
}
