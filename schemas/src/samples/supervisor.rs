//! supervisor → controller (the mission command, applied at tick k+1), recorder, clock.

use crate::{codec::BusSample, samples::common::EventRecord, schema_enum, schema_struct};

schema_enum! {
    /// Mission phase (thesis section 3.3: abort strategies).
    pub enum MissionPhase {
        Descent,
        Survey,
        Return,
        Abort,
        Completed,
    }
}

schema_enum! {
    /// Why a mission was aborted.
    pub enum AbortReason {
        None,
        LossOfContact,
        Collision,
        HardwareFailure,
        LowBattery,
        RadianceConflict,
    }
}

schema_struct! {
    /// Supervisor output at tick k (every tick).
    pub struct MissionStatus {
        /// Sim time [s].
        pub t_s: f64,
        /// Current phase.
        pub phase: MissionPhase,
        /// Abort reason (`None` unless aborted).
        pub abort_reason: AbortReason,
        /// Target depth of the abort/return manoeuvre [m] (NaN when not aborting).
        pub target_depth_m: f64,
        /// Waypoints [N, E] [m] of the return leg, in order (empty unless returning).
        pub return_waypoints_ne_m: Vec<[f64; 2]>,
        /// Battery state of charge [0..1].
        pub state_of_charge: f64,
        /// Events of this tick.
        pub events: Vec<EventRecord>,
        /// True when the mission is over; the envelope then also carries FLAG_END_OF_RUN.
        pub end_of_run: bool,
    }
}

impl BusSample for MissionStatus {
    const NAME: &'static str = "MissionStatus";
    const SENDER: &'static str = "supervisor";
    const TOPIC: &'static str = "mission";
    const RATE: &'static str = "every tick";
}
