//! The bus shell of the sensors service (feature `shell`): the only file of this crate that
//! knows the bus.
//!
//! Roster: the participant `sensors` runs every tick and reads, in this order,
//!
//! | input | from/topic | sample | edge |
//! |---|---|---|---|
//! | 0 | `plant/truth` | [`PlantTruth`] | same tick |
//!
//! and publishes on [`TOPIC`] (`measurements`) one [`SensorFrame`] every tick.
//!
//! Mapping ([`inputs_from_truth`], [`frame_from_outputs`]):
//!
//! * truth in: `t_s`, `η`, `ν`, `ν̇`, ice draft, altitude, look-ahead draft, ice drift and the
//!   sub-step truths (IMU) are copied into [`SensorInputs`]. The plant's `snow_m` is not used:
//!   the UHI's radiance law takes its snow thickness from `sensors.uhi.radiance`
//!   (`snow_thickness_m`), which the scenario must keep equal to the plant's.
//! * samples out, field by field (units unchanged): IMU batch → `imu`; depth → `depth`
//!   ([`ScalarSample`], m); magnetic heading → `heading` (rad); DVL → `dvl` ([`Vec3Sample`],
//!   m/s body); UHI → `uhi` (total radiance, sun/lamp/backscatter terms, altitude); look-ahead
//!   → `lookahead_draft` ([`ScalarSample`] of the draft, m; the distance is the configured one).
//! * GPS → `gps` [`PositionFix`]: `ned_m = [N, E, 0]` (the antenna at the surface) with
//!   `sigma_m = [σ, σ, GPS_DEPTH_SIGMA_M]`, `σ = √(σ_G² + σ_M²)` of `sensors.gps.noise` (the
//!   stationary standard deviation of the white + Gauss–Markov error per horizontal axis); the
//!   GPS measures no depth, so D carries an uninformative σ ([`GPS_DEPTH_SIGMA_M`]).
//! * USBL → `usbl` [`PositionFix`]: `sigma_m` = `√(std_m² + σ_M²)` per axis, with `std_m` the
//!   fix's range-dependent white σ and `σ_M` the Markov part of `sensors.usbl.noise`.
//!
//! A core error becomes [`StepError::Core`] with the core's message (it names the tick and the
//! field). The last core outputs, with the error each sensor added, stay readable through
//! [`SensorsShell::last_outputs`] / [`SensorsShell::last_errors`] for an in-process recorder.

use floe_bus::{Inputs, Output, Participant, StepError};
use floe_schemas::{
    ImuSample as BusImuSample, PlantTruth, PositionFix, ScalarSample, SensorFrame,
    UhiSample as BusUhiSample, Vec3Sample,
};

use crate::config::SensorsConfig;
use crate::suite::{
    SensorError, SensorErrors, SensorInputs, SensorOutputs, SensorSuite, SubstepTruth,
};

/// The output topic.
pub const TOPIC: &str = "measurements";

/// Standard deviation reported for the depth component of a GPS fix, m. The GPS measures only
/// north and east; D is reported as 0 (the antenna at the surface) with this σ, so that a filter
/// fusing all three components learns nothing about depth from it (the pressure gauge does).
pub const GPS_DEPTH_SIGMA_M: f64 = 1.0e3;

/// The sensors participant: the [`SensorSuite`] core behind the bus.
#[derive(Debug, Clone)]
pub struct SensorsShell {
    suite: SensorSuite,
    last: Option<SensorOutputs>,
}

impl SensorsShell {
    /// A shell around [`SensorSuite::new`] (same arguments, same errors).
    pub fn new(cfg: &SensorsConfig, seed: u64, declination_rad: f64) -> Result<Self, SensorError> {
        Ok(Self {
            suite: SensorSuite::new(cfg, seed, declination_rad)?,
            last: None,
        })
    }

    /// The core.
    pub fn suite(&self) -> &SensorSuite {
        &self.suite
    }

    /// One tick from a decoded truth: maps it, steps the core, maps the samples.
    pub fn step_truth(
        &mut self,
        tick: u64,
        truth: &PlantTruth,
    ) -> Result<SensorFrame, SensorError> {
        let out = self.suite.step(tick, &inputs_from_truth(truth))?;
        let frame = frame_from_outputs(truth.t_s, &out, self.suite.config());
        self.last = Some(out);
        Ok(frame)
    }

    /// The core outputs of the last successful tick (samples and errors).
    pub fn last_outputs(&self) -> Option<&SensorOutputs> {
        self.last.as_ref()
    }

    /// `measurement − truth` of every sample of the last successful tick (Figs. 4.1–4.5).
    pub fn last_errors(&self) -> Option<&SensorErrors> {
        self.last.as_ref().map(|o| &o.errors)
    }
}

impl Participant for SensorsShell {
    fn step(
        &mut self,
        tick: u64,
        _sim_time_ns: u64,
        inputs: &Inputs<'_>,
    ) -> Result<Vec<Output>, StepError> {
        let truth: PlantTruth = inputs.require(0)?;
        let frame = self
            .step_truth(tick, &truth)
            .map_err(|e| StepError::Core(e.to_string()))?;
        Ok(vec![Output::of(TOPIC, &frame, 0)?])
    }
}

/// The core's inputs from the plant's truth sample (see the module doc).
pub fn inputs_from_truth(truth: &PlantTruth) -> SensorInputs {
    SensorInputs {
        t_s: truth.t_s,
        eta: truth.eta,
        nu: truth.nu,
        nu_dot: truth.nu_dot,
        ice_draft_m: truth.ice_draft_m,
        altitude_m: truth.altitude_m,
        draft_ahead_m: truth.draft_ahead_m,
        ice_drift_ned_mps: truth.ice_drift_ned_mps,
        substeps: truth
            .substeps
            .iter()
            .map(|s| SubstepTruth {
                t_s: s.t_s,
                eta: s.eta,
                nu: s.nu,
                nu_dot: s.nu_dot,
            })
            .collect(),
    }
}

/// The bus frame of one tick from the core's outputs; `t_s` is the tick's sim time and `cfg` the
/// suite's configuration (for the fixes' standard deviations). Pure; see the module doc.
pub fn frame_from_outputs(t_s: f64, out: &SensorOutputs, cfg: &SensorsConfig) -> SensorFrame {
    let gps_sigma = cfg.gps.noise.white_std.hypot(cfg.gps.noise.markov_std);
    let usbl_markov = cfg.usbl.noise.markov_std;
    SensorFrame {
        t_s,
        imu: out
            .imu
            .iter()
            .map(|s| BusImuSample {
                t_s: s.t_s,
                gyro_radps: s.gyro_radps,
                accel_mps2: s.accel_mps2,
            })
            .collect(),
        depth: out.depth.as_ref().map(|s| ScalarSample {
            t_s: s.t_s,
            value: s.depth_m,
        }),
        heading: out.heading.as_ref().map(|s| ScalarSample {
            t_s: s.t_s,
            value: s.heading_rad,
        }),
        dvl: out.dvl.as_ref().map(|s| Vec3Sample {
            t_s: s.t_s,
            value: s.v_body_mps,
        }),
        uhi: out.uhi.as_ref().map(|s| BusUhiSample {
            t_s: s.t_s,
            radiance: s.radiance,
            sun_term: s.sun,
            lamp_term: s.lamp,
            backscatter: s.backscatter,
            altitude_m: s.altitude_m,
        }),
        gps: out.gps.as_ref().map(|s| PositionFix {
            t_s: s.t_s,
            ned_m: [s.position_ne_m[0], s.position_ne_m[1], 0.0],
            sigma_m: [gps_sigma, gps_sigma, GPS_DEPTH_SIGMA_M],
        }),
        usbl: out.usbl.as_ref().map(|s| {
            let sigma = s.std_m.hypot(usbl_markov);
            PositionFix {
                t_s: s.t_s,
                ned_m: s.position_ned_m,
                sigma_m: [sigma; 3],
            }
        }),
        lookahead_draft: out.lookahead.as_ref().map(|s| ScalarSample {
            t_s: s.t_s,
            value: s.draft_m,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::suite::{
        DepthSample, DvlSample, GpsSample, HeadingSample, ImuSample, LookaheadSample, UhiSample,
        UsblSample,
    };
    use floe_bus::InputSpec;
    use floe_schemas::{decode, encode, TruthSubstep};

    fn no_errors() -> SensorErrors {
        SensorErrors {
            imu: vec![],
            depth: None,
            heading: None,
            dvl: None,
            uhi: None,
            gps: None,
            usbl: None,
            lookahead: None,
        }
    }

    /// Every field lands in its bus slot unchanged; the fixes carry the documented σ:
    /// GPS √(1.0² + 1.5²) m (thesis config) and the uninformative depth σ, USBL √(0.3² + 0.4²) = 0.5 m.
    #[test]
    fn frame_from_outputs_maps_every_sensor() {
        let mut cfg = SensorsConfig::thesis();
        cfg.usbl.noise.markov_std = 0.4;
        let out = SensorOutputs {
            tick: 7,
            imu: vec![ImuSample {
                t_s: 0.27,
                gyro_radps: [0.1, 0.2, 0.3],
                accel_mps2: [1.0, 2.0, 3.0],
            }],
            depth: Some(DepthSample {
                t_s: 0.28,
                depth_m: 10.5,
            }),
            heading: Some(HeadingSample {
                t_s: 0.28,
                heading_rad: -1.25,
            }),
            dvl: Some(DvlSample {
                t_s: 0.28,
                v_body_mps: [1.3, 0.01, -0.02],
            }),
            uhi: Some(UhiSample {
                t_s: 0.28,
                radiance: 42.0,
                sun: 20.0,
                lamp: 17.0,
                backscatter: 5.0,
                altitude_m: 3.5,
            }),
            gps: Some(GpsSample {
                t_s: 0.28,
                position_ne_m: [225.5, 49.5],
            }),
            usbl: Some(UsblSample {
                t_s: 0.28,
                position_ned_m: [100.0, 50.0, 10.0],
                std_m: 0.3,
            }),
            lookahead: Some(LookaheadSample {
                t_s: 0.28,
                distance_m: 10.0,
                draft_m: 2.75,
            }),
            errors: no_errors(),
        };
        let f = frame_from_outputs(0.28, &out, &cfg);
        // σ = √(σ_G² + σ_M²): 1.803 m (GPS, Table-free floe values), 0.5 m (USBL, 3-4-5);
        // hypot is within an ulp of the square root, 1e-15 m.
        let (gps_sigma, usbl_sigma) = (1.0f64.hypot(1.5), 0.3f64.hypot(0.4));
        assert!((gps_sigma - 3.25f64.sqrt()).abs() < 1e-15 && (usbl_sigma - 0.5).abs() < 1e-15);
        let expected = SensorFrame {
            t_s: 0.28,
            imu: vec![BusImuSample {
                t_s: 0.27,
                gyro_radps: [0.1, 0.2, 0.3],
                accel_mps2: [1.0, 2.0, 3.0],
            }],
            depth: Some(ScalarSample {
                t_s: 0.28,
                value: 10.5,
            }),
            heading: Some(ScalarSample {
                t_s: 0.28,
                value: -1.25,
            }),
            dvl: Some(Vec3Sample {
                t_s: 0.28,
                value: [1.3, 0.01, -0.02],
            }),
            uhi: Some(BusUhiSample {
                t_s: 0.28,
                radiance: 42.0,
                sun_term: 20.0,
                lamp_term: 17.0,
                backscatter: 5.0,
                altitude_m: 3.5,
            }),
            gps: Some(PositionFix {
                t_s: 0.28,
                ned_m: [225.5, 49.5, 0.0],
                sigma_m: [gps_sigma, gps_sigma, GPS_DEPTH_SIGMA_M],
            }),
            usbl: Some(PositionFix {
                t_s: 0.28,
                ned_m: [100.0, 50.0, 10.0],
                sigma_m: [usbl_sigma; 3],
            }),
            lookahead_draft: Some(ScalarSample {
                t_s: 0.28,
                value: 2.75,
            }),
        };
        assert_eq!(f, expected);

        // A tick where nothing but the IMU sampled maps to empty slots.
        let imu_only = SensorOutputs {
            depth: None,
            heading: None,
            dvl: None,
            uhi: None,
            gps: None,
            usbl: None,
            lookahead: None,
            ..out
        };
        let f = frame_from_outputs(0.28, &imu_only, &cfg);
        assert_eq!(f.imu.len(), 1);
        assert!(f.depth.is_none() && f.heading.is_none() && f.dvl.is_none() && f.uhi.is_none());
        assert!(f.gps.is_none() && f.usbl.is_none() && f.lookahead_draft.is_none());
    }

    /// A still vehicle at 10 m under 2 m of ice, level, heading east.
    fn truth(tick: u64, dt: f64) -> PlantTruth {
        let t = tick as f64 * dt;
        let eta = [225.0, 50.0, 10.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2];
        let nu = [1.3, 0.0, 0.0, 0.0, 0.0, 0.0];
        PlantTruth {
            t_s: t,
            eta,
            nu,
            nu_dot: [0.0; 6],
            actuators: [20.0, 0.0, 0.0],
            ice_draft_m: 2.0,
            snow_m: 0.1,
            altitude_m: 8.0,
            draft_ahead_m: None,
            current_ned_mps: [0.0; 3],
            ice_drift_ned_mps: [0.0; 3],
            energy_tick_j: 1.0,
            energy_total_j: tick as f64,
            collisions: vec![],
            // The plant reports no sub-step at tick 0 and 4 (100 Hz) afterwards.
            substeps: if tick == 0 {
                vec![]
            } else {
                (1..=4)
                    .map(|i| TruthSubstep {
                        t_s: t - dt + i as f64 * dt / 4.0,
                        eta,
                        nu,
                        nu_dot: [0.0; 6],
                    })
                    .collect()
            },
        }
    }

    fn specs() -> Vec<InputSpec> {
        vec![InputSpec {
            from: "plant".into(),
            topic: "truth".into(),
            delayed: false,
        }]
    }

    /// Encoded truths through `floe_bus::Inputs` give the frames of the core run directly on the
    /// same truths (same seed), one `measurements` output per tick, no flags.
    #[test]
    fn participant_step_decodes_truth_and_encodes_the_frame() {
        let cfg = SensorsConfig::thesis();
        let decl = 0.3;
        let mut shell = SensorsShell::new(&cfg, 42, decl).unwrap();
        let mut core = SensorSuite::new(&cfg, 42, decl).unwrap();
        let specs = specs();
        for tick in 0..6 {
            let tr = truth(tick, cfg.dt_s);
            let bytes = encode(&tr).unwrap();
            let payloads = [Some(bytes.as_slice())];
            let inputs = Inputs {
                specs: &specs,
                payloads: &payloads,
            };
            let outs = shell.step(tick, 0, &inputs).unwrap();
            assert_eq!(outs.len(), 1);
            assert_eq!(outs[0].topic, "measurements");
            assert_eq!(outs[0].type_name, "SensorFrame");
            assert_eq!(outs[0].flags, 0);
            let frame: SensorFrame = decode(&outs[0].payload, "SensorFrame").unwrap();

            let direct = core.step(tick, &inputs_from_truth(&tr)).unwrap();
            assert_eq!(frame, frame_from_outputs(tr.t_s, &direct, &cfg));
            assert_eq!(shell.last_errors(), Some(&direct.errors));

            assert_eq!(frame.t_s, tr.t_s);
            // IMU: none at tick 0, the 4 sub-steps afterwards; DVL at 5 Hz (ticks 0 and 5).
            assert_eq!(frame.imu.len(), if tick == 0 { 0 } else { 4 });
            assert_eq!(frame.dvl.is_some(), tick % 5 == 0);
            // 10 m deep under ice: no GPS fix; USBL and look-ahead are off in the thesis.
            assert!(frame.gps.is_none() && frame.usbl.is_none() && frame.lookahead_draft.is_none());
            let depth = frame.depth.unwrap();
            let err = shell.last_errors().unwrap().depth.as_ref().unwrap().depth_m;
            // The reported depth is truth + the error the core says it added (exact up to one
            // rounding of the subtraction, 1e-12 m).
            assert!((depth.value - 10.0 - err).abs() < 1e-12);
            let uhi = frame.uhi.unwrap();
            assert_eq!(
                uhi.radiance,
                (uhi.sun_term + uhi.lamp_term + uhi.backscatter).min(100.0)
            );
        }
    }

    #[test]
    fn step_errors_name_the_input_or_the_core_error() {
        let cfg = SensorsConfig::thesis();
        let mut shell = SensorsShell::new(&cfg, 1, 0.0).unwrap();
        let specs = specs();
        let missing = [None];
        let e = shell
            .step(
                0,
                0,
                &Inputs {
                    specs: &specs,
                    payloads: &missing,
                },
            )
            .unwrap_err();
        assert_eq!(e.to_string(), "input `plant/truth` is missing");

        let garbage = [Some(&[1u8, 2, 3][..])];
        let e = shell
            .step(
                0,
                0,
                &Inputs {
                    specs: &specs,
                    payloads: &garbage,
                },
            )
            .unwrap_err();
        assert!(matches!(e, StepError::BadInput { .. }), "{e}");

        let mut bad = truth(0, cfg.dt_s);
        bad.eta[2] = f64::NAN;
        let bytes = encode(&bad).unwrap();
        let payloads = [Some(bytes.as_slice())];
        let e = shell
            .step(
                0,
                0,
                &Inputs {
                    specs: &specs,
                    payloads: &payloads,
                },
            )
            .unwrap_err();
        assert_eq!(
            e,
            StepError::Core("sensors tick 0: input eta[2] = NaN is not finite".into())
        );
        assert!(shell.last_outputs().is_none());
    }
}
