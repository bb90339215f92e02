//! clock → every participant: the lockstep grant and the end of the run; clock → observers:
//! the journal of complete ticks; a member of a local run's mesh → clock: its batched samples.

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

schema_struct! {
    /// One sample of a complete tick as the clock journals it for observers: the sender's
    /// envelope fields the clock checked, and the payload bytes unchanged.
    pub struct JournalSample {
        /// The participant that published it.
        pub sender: String,
        /// Its topic (the last key segment).
        pub topic: String,
        /// The Zenoh encoding schema it travelled with (`floe.<Type>.v<N>`).
        pub encoding: String,
        /// The envelope's flags (e.g. end of run).
        pub flags: u32,
        /// The payload, as the sender encoded it.
        #[serde(with = "crate::codec::bytes")]
        pub payload: Vec<u8>,
    }
}

schema_struct! {
    /// Every sample of one complete tick, sorted by `sender/topic`.
    pub struct JournalTick {
        /// The tick (sim time = tick · Δt).
        pub tick: u64,
        /// Its samples.
        pub samples: Vec<JournalSample>,
    }
}

schema_struct! {
    /// clock → observers: consecutive complete ticks, in order, exactly as the clock fed them
    /// to its digest and bus log. The clock sends one when it holds 250 ticks or 256 KiB, every
    /// 50 ms of wall time, and a last one carrying the grant that ends the run, just before it
    /// publishes that grant to the participants. So an observer (the recorder) gets every
    /// sample, and how the run ended, from this one key: no participant publishes to it and it
    /// does not wake for the clock's running grants.
    pub struct TickJournal {
        /// The ticks, ascending and without gaps.
        pub ticks: Vec<JournalTick>,
        /// In the clock's last journal: its `Finished` or `Failed` grant, the same one it then
        /// publishes on `clock/step`. `None` in every other journal.
        pub end: Option<StepGrant>,
    }
}

impl BusSample for TickJournal {
    const NAME: &'static str = "TickJournal";
    const SENDER: &'static str = "clock";
    const TOPIC: &'static str = "ticks";
    const RATE: &'static str = "every 250 ticks or 50 ms of wall time";
}

schema_struct! {
    /// A member of a local run's mesh → clock, on `floe/<s>/<member>/batch`: the samples the
    /// member published for consecutive ticks of its own (every `every`-th), each exactly as it
    /// published it (`sender` is the member, `encoding` the Zenoh encoding it travelled with,
    /// the payload unchanged). On a mesh a member's `put`s do not go to the clock one by one
    /// (an egress rule of its Zenoh access control): the clock has them from these batches,
    /// one delivery per batch instead of one per sample. A member sends one when it spans 16
    /// ticks, before it waits for a grant, and after 100 ms without events.
    pub struct OutputBatch {
        /// The member's ticks, ascending, each with the samples it published for it.
        pub ticks: Vec<JournalTick>,
    }
}

impl BusSample for OutputBatch {
    const NAME: &'static str = "OutputBatch";
    const SENDER: &'static str = "*";
    const TOPIC: &'static str = "batch";
    const RATE: &'static str =
        "on a local run's mesh: every 16 ticks, before waiting for a grant, after 100 ms idle";
}
