//! Small types shared by several samples.

use crate::{schema_enum, schema_struct};

schema_struct! {
    /// A scalar measurement with its sample time.
    pub struct ScalarSample {
        /// Sample time [s].
        pub t_s: f64,
        /// The value (unit given by the field that holds it).
        pub value: f64,
    }
}

schema_struct! {
    /// A 3-vector measurement with its sample time.
    pub struct Vec3Sample {
        /// Sample time [s].
        pub t_s: f64,
        /// The value (unit and frame given by the field that holds it).
        pub value: [f64; 3],
    }
}

schema_struct! {
    /// A position fix (GPS at the surface, USBL under water).
    pub struct PositionFix {
        /// Sample time [s].
        pub t_s: f64,
        /// Position [m], NED.
        pub ned_m: [f64; 3],
        /// Standard deviation of each component [m].
        pub sigma_m: [f64; 3],
    }
}

schema_enum! {
    /// Severity of an event.
    pub enum Severity {
        Info,
        Warning,
        Error,
    }
}

schema_struct! {
    /// Something that happened, for the events log (waypoints, modes, low radiance, aborts,
    /// collisions).
    pub struct EventRecord {
        /// Sim time [s].
        pub t_s: f64,
        /// Machine-readable kind, snake_case (e.g. `waypoint_reached`, `mode_change`,
        /// `low_radiance`, `abort`, `collision`, `phase_change`).
        pub kind: String,
        /// How serious it is.
        pub severity: Severity,
        /// One human-readable line.
        pub message: String,
        /// Where it happened, if it has a place [m], NED.
        pub position_ned_m: Option<[f64; 3]>,
        /// Numbers that go with it, named (e.g. `radiance`, `waypoint`), in a stable order.
        pub values: Vec<NamedValue>,
    }
}

schema_struct! {
    /// A named number.
    pub struct NamedValue {
        /// Name, snake_case with unit suffix (`speed_mps`).
        pub name: String,
        /// Value.
        pub value: f64,
    }
}
