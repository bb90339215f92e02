//! floe-sensors: the navigation sensor models of the thesis (section 3.2) as a pure core.
//!
//! The plant's truth at tick k goes in ([`SensorInputs`]); every sensor due at that tick adds
//! its error (Gauss–Markov + white noise, eqs. 3.1–3.2, Table 3.2) and reports a sample
//! stamped with its sample time ([`SensorOutputs`]), together with the error it added
//! ([`SensorErrors`], for the Figs. 4.1–4.5 error plots).
//!
//! Sensors: IMU (gyroscope + accelerometer, 100 Hz, one sample per plant sub-step), pressure
//! gauge, magnetic compass (magnetic heading, declination from the World Magnetic Model,
//! section 3.2.2), DVL (relative to the drifting ice or to the ground), UHI (radiance eq. 3.5,
//! altitude eq. 3.6, section 3.2.3), GPS (surface, open water), USBL (range-dependent noise)
//! and a look-ahead ice sensor; every one with a fault hook (silent / freeze / NaN).
//!
//! Module map, in the order a step runs:
//! * [`config`]: [`SensorsConfig`] with [`SensorsConfig::thesis`] and `validate`, rates;
//! * [`seed`]: per-channel seed derivation (SplitMix64 over the scenario seed and the name);
//! * [`noise`]: the exactly discretised Gauss–Markov process and white noise (eq. 3.1–3.2);
//! * [`declination`]: [`declination_rad`] from the World Magnetic Model;
//! * [`uhi`]: the radiance law (eq. 3.5, with a Beer–Lambert option);
//! * [`faults`]: the fault hooks;
//! * [`suite`]: [`SensorSuite::new`] / [`SensorSuite::step`];
//! * `shell` (feature `shell`): the bus participant, the only module that knows the bus.
//!
//! Architecture invariant: this library (the core, everything but `shell`) knows nothing about
//! the bus, files, clocks or global randomness; the same seed and inputs give the same bytes.

pub mod config;
pub mod declination;
pub mod faults;
pub mod noise;
pub mod seed;
#[cfg(feature = "shell")]
pub mod shell;
pub mod suite;
pub mod uhi;

pub use config::{
    AccelOutput, ConfigError, DvlConfig, DvlTrack, GpsConfig, ImuConfig, LookaheadConfig,
    ScalarSensorConfig, SensorsConfig, UhiConfig, UsblConfig,
};
pub use declination::{
    declination_rad, declination_rad_at_height, CalendarDate, DeclinationError, THESIS_DATE,
    THESIS_SITE_LAT_DEG, THESIS_SITE_LON_DEG,
};
pub use faults::{FaultConfig, FaultKind};
pub use noise::NoiseParams;
pub use seed::derive_seed;
pub use suite::{
    accel_truth, ned_to_body, wrap_pi, DepthSample, DvlSample, GpsSample, HeadingSample, ImuSample,
    LookaheadSample, SensorError, SensorErrors, SensorInputs, SensorOutputs, SensorSuite,
    SubstepTruth, UhiSample, UsblSample,
};
pub use uhi::{radiance, RadianceBreakdown, RadianceModel, RadianceParams};
