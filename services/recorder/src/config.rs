//! What the recorder needs to know about a run besides its samples: the static scene (ice,
//! waypoints, hull) and the constants drawn as reference lines. The CLI builds it from the
//! scenario file; the recorder never reads files itself.

use floe_plant::IceField;

/// The static context of a recording.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    /// Scenario name (the recording's name in the viewer).
    pub scenario: String,
    /// Base step Δt [s] (tick k is at sim time k·Δt).
    pub dt_s: f64,
    /// The ice field the plant uses (drawn once as a mesh coloured by draft; also used to put
    /// the MPC's predicted altitudes under the ice in 3D).
    pub ice: IceField,
    /// Start position [m], NED: the first waypoint leg starts here.
    pub start_ned_m: [f64; 3],
    /// LOS waypoints [N, E] [m] (thesis Table C.2).
    pub waypoints_ne_m: Vec<[f64; 2]>,
    /// Depth at which the waypoints are drawn [m] (the survey depth; thesis Fig. 4.10 draws
    /// them at 15 m).
    pub waypoint_depth_m: f64,
    /// LOS radius of acceptance R_acc [m] (Table C.2: 10 m), drawn as circles (Fig. 4.7).
    pub acceptance_radius_m: f64,
    /// The radiance threshold L_min [W m⁻² sr⁻¹ nm⁻¹] of the UHI law (eq. 3.10), drawn in the
    /// radiance plot (Fig. 4.14).
    pub l_min: f64,
    /// Hull length [m] (REMUS 100: 1.6) and radius [m] (0.095).
    pub hull_length_m: f64,
    pub hull_radius_m: f64,
    /// MPC step h [s] (Table 4.3: 0.2 s): spacing of the predicted altitudes along track.
    pub mpc_dt_s: f64,
    /// Magnetic declination [rad]: the compass reads ψ − declination (Fig. 4.2 shows it as a
    /// constant bias, which the recorder keeps, as the thesis does).
    pub declination_rad: f64,
    /// `Some(g)` when the accelerometer reports the specific force (then its error is taken
    /// against f = v̇ + ω × v − Rᵀ g_n), `None` for the thesis' linear acceleration ν̇₁.
    pub accel_specific_force_g: Option<f64>,
    /// Approximate spacing of the ice mesh [m]; the recorder coarsens it so the mesh has at
    /// most [`MAX_MESH_SIDE`] nodes per side.
    pub ice_mesh_spacing_m: f64,
}

/// Largest number of mesh nodes along one side (200 × 200 nodes ≈ 80 000 triangles).
pub const MAX_MESH_SIDE: usize = 200;
