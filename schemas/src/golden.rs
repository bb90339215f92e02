//! Golden byte vectors: one representative value of every bus sample type (and the envelope),
//! checked in as `schemas/golden/<Type>.bin` with the value as `<Type>.json`. The Rust tests
//! round-trip them; the Python codec is tested on the same files, which keeps the two
//! byte-compatible. Values exercise every wire kind: `Some` and `None`, empty and full vectors,
//! negative and fractional floats, every enum position used.

use crate::*;
use serde_json::Value;

fn json<T: Serialize>(v: &T) -> Value {
    serde_json::to_value(v).expect("golden value serialises")
}

/// Through serde, the reference codec: the bus's own ([`encode`], bincode's `Encode`) is held
/// to these bytes by `tests/contract.rs`.
fn bytes<T: Serialize>(v: &T) -> Vec<u8> {
    encode_serde(v).expect("golden value encodes")
}

fn entry<T: Serialize>(name: &'static str, v: &T) -> (&'static str, Vec<u8>, Value) {
    (name, bytes(v), json(v))
}

/// A representative [`PlantTruth`].
pub fn plant_truth() -> PlantTruth {
    PlantTruth {
        t_s: 12.48,
        eta: [225.5, 50.25, 10.0, -0.01, 0.02, 1.5625],
        nu: [1.3, -0.02, 0.01, 0.001, -0.002, 0.003],
        nu_dot: [0.01, 0.0, -0.005, 0.0, 0.0001, -0.0001],
        actuators: [1.62, 0.05, -0.1],
        ice_draft_m: 2.75,
        snow_m: 0.1,
        altitude_m: 7.25,
        draft_ahead_m: Some(3.5),
        current_ned_mps: [0.05, -0.02, 0.0],
        ice_drift_ned_mps: [0.0, 0.0, 0.0],
        energy_tick_j: 0.75,
        energy_total_j: 234.5,
        collisions: vec![Collision {
            t_s: 12.47,
            position_ned_m: [225.4, 50.2, 2.9],
            speed_mps: 1.31,
            impact_angle_rad: 0.2,
            draft_m: 2.8,
        }],
        substeps: vec![TruthSubstep {
            t_s: 12.45,
            eta: [225.4, 50.2, 10.0, 0.0, 0.02, 1.57],
            nu: [1.3, 0.0, 0.0, 0.0, 0.0, 0.0],
            nu_dot: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        }],
    }
}

/// A representative [`SensorFrame`].
pub fn sensor_frame() -> SensorFrame {
    SensorFrame {
        t_s: 12.48,
        imu: vec![
            ImuSample {
                t_s: 12.45,
                gyro_radps: [0.001, -0.002, 0.003],
                accel_mps2: [0.01, 0.0, -0.005],
            },
            ImuSample {
                t_s: 12.46,
                gyro_radps: [0.0011, -0.0021, 0.0031],
                accel_mps2: [0.011, 0.001, -0.006],
            },
        ],
        depth: Some(ScalarSample {
            t_s: 12.48,
            value: 10.02,
        }),
        heading: Some(ScalarSample {
            t_s: 12.48,
            value: 1.2,
        }),
        dvl: None,
        uhi: Some(UhiSample {
            t_s: 12.48,
            radiance: 36.5,
            sun_term: 20.1,
            lamp_term: 11.4,
            backscatter: 5.0,
            altitude_m: 7.3,
        }),
        gps: None,
        usbl: Some(PositionFix {
            t_s: 12.0,
            ned_m: [225.0, 50.0, 10.0],
            sigma_m: [0.5, 0.5, 0.5],
        }),
        lookahead_draft: None,
    }
}

/// A representative [`StateEstimate`].
pub fn state_estimate() -> StateEstimate {
    StateEstimate {
        t_s: 12.48,
        eta: [225.6, 50.1, 10.01, -0.011, 0.021, 1.56],
        nu: [1.29, -0.01, 0.012, 0.001, -0.002, 0.003],
        cov_diag: vec![0.1, 0.1, 0.001, 0.01, 0.01, 0.02, 0.001, 0.001, 0.001],
        gyro_bias: None,
        accel_bias: Some([0.001, -0.002, 0.0]),
        perfect_state: false,
    }
}

/// A representative [`ControlOutput`].
pub fn control_output() -> ControlOutput {
    ControlOutput {
        t_s: 12.48,
        command: [1.65, 0.04, -0.2],
        desired_heading_rad: 1.5,
        desired_pitch_rad: -0.05,
        desired_altitude_m: 6.5,
        desired_depth_m: 9.25,
        desired_speed_mps: 1.3,
        mode: AltitudeMode::Retreat,
        active_waypoint: 2,
        cross_track_m: -1.25,
        lookahead_point_ne_m: [200.0, 60.0],
        altitude_conflict: false,
        mpc: Some(MpcDiagnostics {
            status: MpcStatus::BudgetExceeded,
            iterations: 17,
            sqp_passes: 2,
            first_move_q_radps: -0.01,
            inputs: [1.3, 7.25, 0.02, 6.5],
            predicted_altitude_m: vec![7.2, 7.1, 7.0],
            predicted_pitch_rad: vec![0.02, 0.018, 0.016],
            fallbacks_total: 3,
        }),
        events: vec![EventRecord {
            t_s: 12.48,
            kind: "waypoint_reached".into(),
            severity: Severity::Info,
            message: "waypoint 2 reached".into(),
            position_ned_m: Some([195.0, 249.0, 9.5]),
            values: vec![NamedValue {
                name: "waypoint".into(),
                value: 2.0,
            }],
        }],
    }
}

/// A representative [`MissionStatus`].
pub fn mission_status() -> MissionStatus {
    MissionStatus {
        t_s: 12.48,
        phase: MissionPhase::Abort,
        abort_reason: AbortReason::RadianceConflict,
        target_depth_m: 14.0,
        return_waypoints_ne_m: vec![[195.0, 250.0], [225.0, 250.0], [225.0, 50.0]],
        state_of_charge: 0.87,
        events: vec![EventRecord {
            t_s: 12.48,
            kind: "abort".into(),
            severity: Severity::Error,
            message: "abort: radiance conflict".into(),
            position_ned_m: None,
            values: vec![],
        }],
        end_of_run: true,
    }
}

/// A representative [`StepGrant`].
pub fn step_grant() -> StepGrant {
    StepGrant {
        through_tick: 42,
        state: ClockState::Finished,
        reason: "mission completed".into(),
    }
}

/// A representative [`TickJournal`]: the last of a run, two ticks (one carrying a golden
/// [`ChainValue`]'s bytes as a payload: any payload travels unchanged) and the golden
/// [`StepGrant`] that ends the run.
pub fn tick_journal() -> TickJournal {
    TickJournal {
        ticks: vec![
            JournalTick {
                tick: 41,
                samples: vec![JournalSample {
                    sender: "chain0".into(),
                    topic: "value".into(),
                    encoding: "floe.ChainValue.v1".into(),
                    flags: 0,
                    payload: bytes(&chain_value()),
                }],
            },
            JournalTick {
                tick: 42,
                samples: vec![],
            },
        ],
        end: Some(step_grant()),
    }
}

/// A representative [`OutputBatch`]: a member's two ticks (the second with two samples, one
/// carrying the end-of-run flag).
pub fn output_batch() -> OutputBatch {
    let sample = |flags| JournalSample {
        sender: "chain0".into(),
        topic: "value".into(),
        encoding: "application/octet-stream;floe.ChainValue.v1".into(),
        flags,
        payload: bytes(&chain_value()),
    };
    OutputBatch {
        ticks: vec![
            JournalTick {
                tick: 40,
                samples: vec![sample(0)],
            },
            JournalTick {
                tick: 41,
                samples: vec![sample(0), sample(FLAG_END_OF_RUN)],
            },
        ],
    }
}

/// A representative [`ChainValue`].
pub fn chain_value() -> ChainValue {
    ChainValue {
        state: 0x0123_4567_89ab_cdef,
        inputs: vec![1, 2, u64::MAX],
        x: -0.125,
    }
}

/// A representative [`Envelope`] (carrying the golden [`StepGrant`]).
pub fn envelope() -> Envelope {
    Envelope {
        schema_version: SCHEMA_VERSION,
        session: "golden".into(),
        sender: "clock".into(),
        topic: "step".into(),
        tick: 42,
        sim_time_ns: 1_680_000_000,
        flags: FLAG_END_OF_RUN,
        payload: bytes(&step_grant()),
    }
}

/// Every golden vector: (type name, bytes, value as JSON).
pub fn all() -> Vec<(&'static str, Vec<u8>, Value)> {
    vec![
        entry("PlantTruth", &plant_truth()),
        entry("SensorFrame", &sensor_frame()),
        entry("StateEstimate", &state_estimate()),
        entry("ControlOutput", &control_output()),
        entry("MissionStatus", &mission_status()),
        entry("StepGrant", &step_grant()),
        entry("TickJournal", &tick_journal()),
        entry("OutputBatch", &output_batch()),
        entry("ChainValue", &chain_value()),
        entry("Envelope", &envelope()),
    ]
}
