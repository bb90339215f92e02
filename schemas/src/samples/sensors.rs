//! sensors → estimator, controller (UHI, look-ahead), supervisor (health), recorder.

use crate::{
    codec::BusSample,
    samples::common::{PositionFix, ScalarSample, Vec3Sample},
    schema_struct,
};

schema_struct! {
    /// One IMU sample (gyroscope + accelerometer), 100 Hz.
    pub struct ImuSample {
        /// Sample time [s].
        pub t_s: f64,
        /// Angular rate [p, q, r] [rad/s], body frame.
        pub gyro_radps: [f64; 3],
        /// Acceleration [m/s²], body frame: ν̇ linear (thesis eq. 3.7) or specific force, as the
        /// scenario's `sensors.accelerometer.model` says.
        pub accel_mps2: [f64; 3],
    }
}

schema_struct! {
    /// One UHI sample (thesis section 3.2.3), 25 Hz.
    pub struct UhiSample {
        /// Sample time [s].
        pub t_s: f64,
        /// Total radiance L [W m⁻² sr⁻¹ nm⁻¹], saturated at the sensor maximum (eq. 3.5).
        pub radiance: f64,
        /// Sunlight term of eq. 3.5, before saturation.
        pub sun_term: f64,
        /// External-lamp term of eq. 3.5, before saturation.
        pub lamp_term: f64,
        /// Backscatter term β.
        pub backscatter: f64,
        /// UHI altitude a_UHI = a + a_e [m] (eq. 3.6).
        pub altitude_m: f64,
    }
}

schema_struct! {
    /// All measurements produced during tick k (sensors service output, every tick).
    /// A sensor that has no sample this tick (its rate, or a silent fault) is `None`.
    pub struct SensorFrame {
        /// Sim time of the tick [s].
        pub t_s: f64,
        /// IMU samples of this tick, in time order (4 at 100 Hz with Δt = 0.04 s).
        pub imu: Vec<ImuSample>,
        /// Pressure gauge depth [m].
        pub depth: Option<ScalarSample>,
        /// Magnetic compass heading [rad], magnetic north (true heading − declination).
        pub heading: Option<ScalarSample>,
        /// DVL velocity [m/s], body frame, relative to the ice (or the ground) it tracks.
        pub dvl: Option<Vec3Sample>,
        /// Underwater hyperspectral imager.
        pub uhi: Option<UhiSample>,
        /// GPS fix (only at the surface in open water).
        pub gps: Option<PositionFix>,
        /// USBL acoustic position fix.
        pub usbl: Option<PositionFix>,
        /// Look-ahead ice sensor: ice draft a configured distance ahead [m].
        pub lookahead_draft: Option<ScalarSample>,
    }
}

impl BusSample for SensorFrame {
    const NAME: &'static str = "SensorFrame";
    const SENDER: &'static str = "sensors";
    const TOPIC: &'static str = "measurements";
    const RATE: &'static str = "every tick; each sensor at its own rate";
}
