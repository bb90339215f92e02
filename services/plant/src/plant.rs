//! The plant: the REMUS 100 (eq. 2.30-2.39) integrated under an ice field.
//!
//! **Clock convention** (fixed by the lead): tick k is at t_k = k·Δt (never a float sum).
//! * `step(0, _)` publishes the initial state; nothing is integrated and the command is
//!   only checked for finiteness (it is not applied).
//! * `step(k ≥ 1, cmd)` integrates over [(k−1)Δt, kΔt] with `cmd` = the command the controller
//!   computed at tick k−1 (the loop's one delayed edge) and publishes the state at t_k.
//!
//! Within a tick: the ocean current is advanced once (Gauss–Markov) and held; then for each
//! of the `substeps` sub-steps of h = Δt/substeps: the actuators move towards the command
//! (saturation, lag, rate limit; held over the sub-step), one RK4 step, φ and ψ wrapped to
//! (−π, π], finiteness and pitch-limit checks, ν̇ at the sub-step end, propulsion energy
//! (trapezoid), and the ice-contact check with bisection refinement. The Euler-angle trig of
//! the RK4 stages and of the sub-step ends is carried by angle addition from the last exact
//! `sin_cos` (resynchronised at every tick end), which keeps a tick at ≈ 2.5 µs (`benches/plant.rs`, 2-core VM). The tick end
//! reuses the last sub-step's contact check (same state, trig and time) and, when a hull point
//! sits at the CO, its draft lookup. The truth at every sub-step end is reported for the
//! 100 Hz IMU. Ticks must be given in order 0, 1, 2, …;
//! on error the plant keeps its state from before the failing tick.

use nalgebra::{Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::actuators::{self, ActuatorCommand, ActuatorState, SaturationFlags};
use crate::collision::{self, CollisionEvent};
use crate::config::PlantConfig;
use crate::current::OceanCurrent;
use crate::error::PlantError;
use crate::ice::IceField;
use crate::integrate::{
    derivative, derivative_with_trig, rk4_step, rk4_substep, wrap_pi, Derivative, HeldInputs,
};
use crate::rng::derive_seed;
use crate::vehicle::{EulerTrig, VehicleModel};

/// Initial state of the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// η₀ = [N, E, D, φ, θ, ψ] (m, rad).
    pub eta: [f64; 6],
    /// ν₀ = [u, v, w, p, q, r] (m/s, rad/s).
    pub nu: [f64; 6],
    /// Applied actuator values at t = 0.
    pub actuators: ActuatorState,
}

impl InitialState {
    /// Thesis section 3.1: N = 225 m, E = 50 m, depth `depth_m` (15 m for the sensor cases,
    /// 10 m for the UHI cases), heading 90°, u = 1.3 m/s, everything else zero; the shaft
    /// runs at the speed that holds 1.3 m/s ([`crate::manoeuvre::steady_shaft_speed_rev_s`])
    /// so the run starts in trim.
    pub fn thesis(depth_m: f64, cfg: &PlantConfig) -> Self {
        Self {
            eta: [225.0, 50.0, depth_m, 0.0, 0.0, std::f64::consts::FRAC_PI_2],
            nu: [1.3, 0.0, 0.0, 0.0, 0.0, 0.0],
            actuators: ActuatorState {
                shaft_rev_s: crate::manoeuvre::steady_shaft_speed_rev_s(&cfg.vehicle, 1.3),
                delta_s_rad: 0.0,
                delta_r_rad: 0.0,
            },
        }
    }

    /// At rest at pose η, propeller stopped, fins level.
    pub fn at_rest(eta: [f64; 6]) -> Self {
        Self {
            eta,
            nu: [0.0; 6],
            actuators: ActuatorState::ZERO,
        }
    }
}

/// The truth at the end of one RK4 sub-step (for the 100 Hz IMU).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SubstepTruth {
    /// Absolute time \[s\] = (k−1)Δt + (j+1)h.
    pub t_s: f64,
    /// Time since the start of the tick's interval \[s\] = (j+1)h.
    pub t_offset_s: f64,
    /// η at that time.
    pub eta: [f64; 6],
    /// ν at that time.
    pub nu: [f64; 6],
    /// ν̇ at that time: time derivative of the body-frame components [m/s², rad/s²].
    pub nu_dot: [f64; 6],
    /// Acceleration of the CO relative to NED, in body axes: v̇ + ω × v [m/s²]
    /// (gravity not included; an accelerometer measures this minus Rᵀ[0, 0, g]).
    pub accel_body_mps2: [f64; 3],
}

/// Everything the plant publishes at a tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantOutputs {
    /// The tick.
    pub tick: u64,
    /// t_k = k·Δt \[s\].
    pub t_s: f64,
    /// True η = [N, E, D, φ, θ, ψ] (m, rad), φ and ψ in (−π, π].
    pub eta: [f64; 6],
    /// True ν = [u, v, w, p, q, r] over ground (m/s, rad/s).
    pub nu: [f64; 6],
    /// ν̇ at t_k (with the actuators of the last sub-step).
    pub nu_dot: [f64; 6],
    /// Acceleration of the CO in body axes v̇ + ω × v [m/s²].
    pub accel_body_mps2: [f64; 3],
    /// ν_r = ν − ν_c: velocity through the water (m/s, rad/s).
    pub nu_r: [f64; 6],
    /// Applied actuators at the end of the interval.
    pub actuators: ActuatorState,
    /// Which commanded values were clamped by saturation during this tick.
    pub saturation: SaturationFlags,
    /// Ice draft t above the CO \[m\] (drift included).
    pub ice_draft_m: f64,
    /// Snow/freeboard thickness t_s of the field, if known \[m\].
    pub freeboard_m: Option<f64>,
    /// Altitude a = z − t of the CO under the ice \[m\] (eq. 2.44).
    pub altitude_m: f64,
    /// Draft at `draft_ahead_distance_m` ahead along the heading, when configured \[m\].
    pub draft_ahead_m: Option<f64>,
    /// Smallest hull clearance to the ice over the contact points \[m\] (≤ 0 in contact).
    pub hull_clearance_m: f64,
    /// Whether the hull is in contact with the ice at t_k.
    pub in_contact: bool,
    /// Contacts that began during this tick (one per entry).
    pub collisions: Vec<CollisionEvent>,
    /// Mean electrical propulsion power over the interval \[W\].
    pub propulsion_power_w: f64,
    /// Propulsion energy drawn during this tick's interval \[J\].
    pub propulsion_energy_tick_j: f64,
    /// Propulsion energy drawn since t = 0 \[J\].
    pub propulsion_energy_total_j: f64,
    /// Ocean current in NED that acted over this tick's interval [m/s] (tick 0: the initial).
    pub current_ned_mps: [f64; 3],
    /// Ice drift (north, east) [m/s].
    pub ice_drift_ne_mps: [f64; 2],
    /// Truth at each sub-step end of the interval (empty at tick 0).
    pub substeps: Vec<SubstepTruth>,
}

/// The plant state.
#[derive(Debug, Clone)]
pub struct Plant {
    cfg: PlantConfig,
    model: VehicleModel,
    ice: IceField,
    eta: Vector6<f64>,
    nu: Vector6<f64>,
    act: ActuatorState,
    current: OceanCurrent,
    next_tick: u64,
    in_contact: bool,
    energy_total_j: f64,
    h: f64,
    /// Derivative at the present state with the inputs it was computed for (reused as the
    /// next RK4 k1 when the held inputs are bit-identical).
    last: Option<(HeldInputs, Derivative)>,
}

fn arr(v: &Vector6<f64>) -> [f64; 6] {
    [v[0], v[1], v[2], v[3], v[4], v[5]]
}

fn trig_of(eta: &Vector6<f64>) -> EulerTrig {
    EulerTrig::new(eta[3], eta[4], eta[5])
}

fn accel_body(nu: &Vector6<f64>, nu_dot: &Vector6<f64>) -> [f64; 3] {
    let v = Vector3::new(nu[0], nu[1], nu[2]);
    let w = Vector3::new(nu[3], nu[4], nu[5]);
    let a = Vector3::new(nu_dot[0], nu_dot[1], nu_dot[2]) + w.cross(&v);
    [a.x, a.y, a.z]
}

impl Plant {
    /// Build a plant; validates the config and the initial state (finite, |θ| below the
    /// limit, actuators within their saturation limits).
    pub fn new(
        cfg: &PlantConfig,
        ice: IceField,
        initial: InitialState,
    ) -> Result<Self, PlantError> {
        cfg.validate()?;
        let model = VehicleModel::new(&cfg.vehicle)?;
        for (name, v) in [("eta", &initial.eta), ("nu", &initial.nu)] {
            for (i, x) in v.iter().enumerate() {
                if !x.is_finite() {
                    return Err(PlantError::InitialState {
                        field: format!("{name}[{i}]"),
                        value: *x,
                        expected: "a finite number".into(),
                    });
                }
            }
        }
        if initial.eta[4].abs() > cfg.max_pitch_rad {
            return Err(PlantError::InitialState {
                field: "eta[4] (pitch)".into(),
                value: initial.eta[4],
                expected: format!("|theta| <= max_pitch_rad = {} rad", cfg.max_pitch_rad),
            });
        }
        let a = &initial.actuators;
        let am = &cfg.actuators;
        for (field, x, lim, unit) in [
            (
                "actuators.shaft_rev_s",
                a.shaft_rev_s,
                am.shaft_max_rev_s,
                "rev/s",
            ),
            (
                "actuators.delta_s_rad",
                a.delta_s_rad,
                am.fin_max_rad,
                "rad",
            ),
            (
                "actuators.delta_r_rad",
                a.delta_r_rad,
                am.fin_max_rad,
                "rad",
            ),
        ] {
            if !(x.is_finite() && x.abs() <= lim) {
                return Err(PlantError::InitialState {
                    field: field.into(),
                    value: x,
                    expected: format!("|value| <= {lim} {unit} (the saturation limit)"),
                });
            }
        }
        let mut eta = Vector6::from(initial.eta);
        eta[3] = wrap_pi(eta[3]);
        eta[5] = wrap_pi(eta[5]);
        Ok(Self {
            current: OceanCurrent::new(
                &cfg.environment.current,
                derive_seed(cfg.seed, "plant/current"),
                cfg.dt_s,
            ),
            h: cfg.substep_s(),
            cfg: cfg.clone(),
            model,
            ice,
            eta,
            nu: Vector6::from(initial.nu),
            act: initial.actuators,
            next_tick: 0,
            in_contact: false,
            energy_total_j: 0.0,
            last: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.cfg
    }

    /// The vehicle model (matrices, coefficients).
    pub fn model(&self) -> &VehicleModel {
        &self.model
    }

    /// The ice field.
    pub fn ice(&self) -> &IceField {
        &self.ice
    }

    /// Present η.
    pub fn eta(&self) -> [f64; 6] {
        arr(&self.eta)
    }

    /// Present ν.
    pub fn nu(&self) -> [f64; 6] {
        arr(&self.nu)
    }

    /// The tick the next `step` call must carry.
    pub fn next_tick(&self) -> u64 {
        self.next_tick
    }

    fn ice_err(tick: u64, what: String) -> impl FnOnce((crate::ice::IceError, f64)) -> PlantError {
        move |(source, x)| PlantError::Ice {
            tick,
            what: format!("{what} (hull point x = {x} m)"),
            source,
        }
    }

    /// Advance one tick (see the module doc for the convention).
    pub fn step(&mut self, tick: u64, cmd: &ActuatorCommand) -> Result<PlantOutputs, PlantError> {
        if tick != self.next_tick {
            return Err(PlantError::TickOutOfOrder {
                expected: self.next_tick,
                got: tick,
            });
        }
        for (field, value) in [
            ("shaft_rev_s", cmd.shaft_rev_s),
            ("delta_s_rad", cmd.delta_s_rad),
            ("delta_r_rad", cmd.delta_r_rad),
        ] {
            if !value.is_finite() {
                return Err(PlantError::NonFiniteCommand { tick, field, value });
            }
        }
        let cfg = &self.cfg;
        let drift = cfg.environment.ice_drift_ne_mps;
        let hull = &cfg.hull;
        let h = self.h;
        // The advanced current is committed with the rest; a constant current does not change
        // (its `advance` is a no-op), so it is not copied.
        let advanced = (tick > 0 && !self.current.is_constant()).then(|| {
            let mut c = self.current.clone();
            c.advance();
            c
        });
        let current_ned_mps = advanced.as_ref().unwrap_or(&self.current).velocity_ned();
        let held_current = Vector3::from(current_ned_mps);
        let mut eta = self.eta;
        let mut nu = self.nu;
        let mut act = self.act;
        let mut in_contact = self.in_contact;
        let mut last = self.last;
        let mut sat = SaturationFlags::default();
        let mut energy_j = 0.0;
        let mut collisions = Vec::new();
        let mut substeps = Vec::with_capacity(cfg.substeps as usize);
        // The CO's draft lookup position at time t (as the tick end computes it below).
        let co_lookup = |eta: &Vector6<f64>, t: f64| [eta[0] - drift[0] * t, eta[1] - drift[1] * t];
        // The contact check of the state that ends up published: the tick end's check has the
        // same arguments (state, trig, time) and is reused, with the CO's draft when a hull
        // point was looked up at the CO's position.
        let mut end_check: Option<(collision::Clearance, Option<f64>)> = None;

        if tick == 0 {
            let held = HeldInputs {
                actuators: act,
                current_ned_mps: held_current,
            };
            let d = derivative(&self.model, &eta, &nu, &held);
            let (c, co_draft) = collision::clearance_probed(
                &self.ice,
                hull,
                &eta,
                &d.trig,
                0.0,
                drift,
                Some(co_lookup(&eta, 0.0)),
            )
            .map_err(Self::ice_err(0, "contact check".into()))?;
            if c.clearance_m <= 0.0 {
                collisions.push(self.event(0, 0.0, &eta, &nu, c)?);
                in_contact = true;
            }
            end_check = Some((c, co_draft));
            last = Some((held, d));
        } else {
            let t0 = (tick - 1) as f64 * cfg.dt_s;
            // actuators::advance per sub-step, its saturation (the same every sub-step) hoisted.
            let (target, f) = actuators::saturate(&cfg.actuators, cmd);
            for j in 0..cfg.substeps {
                act = actuators::advance_towards(&cfg.actuators, &act, &target, h);
                sat.shaft |= f.shaft;
                sat.stern |= f.stern;
                sat.rudder |= f.rudder;
                let held = HeldInputs {
                    actuators: act,
                    current_ned_mps: held_current,
                };
                let k1 = match last {
                    Some((hl, d)) if hl == held => d,
                    _ => derivative(&self.model, &eta, &nu, &held),
                };
                let p0 = actuators::propulsion_power_w(
                    &self.model,
                    &cfg.power,
                    act.shaft_rev_s,
                    k1.nu_r[0],
                );
                let step = rk4_step(&self.model, &eta, &nu, &held, h, &k1);
                let (mut eta1, nu1) = (step.eta1, step.nu1);
                eta1[3] = wrap_pi(eta1[3]);
                eta1[5] = wrap_pi(eta1[5]);
                if !(eta1.iter().all(|x| x.is_finite()) && nu1.iter().all(|x| x.is_finite())) {
                    return Err(PlantError::NonFiniteState {
                        tick,
                        substep: j,
                        eta: arr(&eta1),
                        nu: arr(&nu1),
                    });
                }
                if eta1[4].abs() > cfg.max_pitch_rad {
                    return Err(PlantError::PitchLimit {
                        tick,
                        substep: j,
                        theta_rad: eta1[4],
                        limit_rad: cfg.max_pitch_rad,
                        eta: arr(&eta1),
                    });
                }
                // Trig of the end state: by angle addition within the tick, exact at its end
                // (bounds the rounding drift to a few ulp; deterministic either way).
                let trig1 = if j + 1 == cfg.substeps {
                    trig_of(&eta1)
                } else {
                    step.trig1()
                };
                let d1 = derivative_with_trig(&self.model, &nu1, &held, trig1);
                if !d1.nu_dot.iter().all(|x| x.is_finite()) {
                    return Err(PlantError::NonFiniteState {
                        tick,
                        substep: j,
                        eta: arr(&eta1),
                        nu: arr(&nu1),
                    });
                }
                let p1 = actuators::propulsion_power_w(
                    &self.model,
                    &cfg.power,
                    act.shaft_rev_s,
                    d1.nu_r[0],
                );
                energy_j += 0.5 * (p0 + p1) * h;
                let t_start = t0 + f64::from(j) * h;
                let t_end = if j + 1 == cfg.substeps {
                    tick as f64 * cfg.dt_s
                } else {
                    t0 + f64::from(j + 1) * h
                };
                let last_substep = j + 1 == cfg.substeps;
                let (c, co_draft) = collision::clearance_probed(
                    &self.ice,
                    hull,
                    &eta1,
                    &d1.trig,
                    t_end,
                    drift,
                    last_substep.then(|| co_lookup(&eta1, t_end)),
                )
                .map_err(Self::ice_err(tick, "contact check".into()))?;
                if !in_contact && c.clearance_m <= 0.0 {
                    collisions.push(self.refine_contact(tick, t_start, &eta, &nu, &held, &k1)?);
                    in_contact = true;
                } else if in_contact && c.clearance_m > hull.contact_exit_hysteresis_m {
                    in_contact = false;
                }
                substeps.push(SubstepTruth {
                    t_s: t_end,
                    t_offset_s: f64::from(j + 1) * h,
                    eta: arr(&eta1),
                    nu: arr(&nu1),
                    nu_dot: arr(&d1.nu_dot),
                    accel_body_mps2: accel_body(&nu1, &d1.nu_dot),
                });
                if last_substep {
                    end_check = Some((c, co_draft));
                }
                eta = eta1;
                nu = nu1;
                last = Some((held, d1));
            }
        }

        let t_s = tick as f64 * cfg.dt_s;
        let (sn, se) = (drift[0] * t_s, drift[1] * t_s);
        let (clearance, co_draft) = end_check.expect("contact checked in every tick");
        let ice_draft_m = match co_draft {
            Some(t) => t,
            None => self
                .ice
                .draft_at(eta[0] - sn, eta[1] - se)
                .map_err(|source| PlantError::Ice {
                    tick,
                    what: "the vehicle (CO)".into(),
                    source,
                })?,
        };
        let draft_ahead_m = match cfg.draft_ahead_distance_m {
            Some(d) => Some(
                self.ice
                    .draft_ahead(eta[0] - sn, eta[1] - se, eta[5], d)
                    .map_err(|source| PlantError::Ice {
                        tick,
                        what: format!("the look-ahead point {d} m ahead"),
                        source,
                    })?,
            ),
            None => None,
        };
        let (_, d) = last.expect("derivative computed in every tick");
        let energy_total_j = self.energy_total_j + energy_j;
        let out = PlantOutputs {
            tick,
            t_s,
            eta: arr(&eta),
            nu: arr(&nu),
            nu_dot: arr(&d.nu_dot),
            accel_body_mps2: accel_body(&nu, &d.nu_dot),
            nu_r: arr(&d.nu_r),
            actuators: act,
            saturation: sat,
            ice_draft_m,
            freeboard_m: self.ice.freeboard_m(),
            altitude_m: eta[2] - ice_draft_m,
            draft_ahead_m,
            hull_clearance_m: clearance.clearance_m,
            in_contact,
            collisions,
            propulsion_power_w: if tick == 0 { 0.0 } else { energy_j / cfg.dt_s },
            propulsion_energy_tick_j: energy_j,
            propulsion_energy_total_j: energy_total_j,
            current_ned_mps,
            ice_drift_ne_mps: drift,
            substeps,
        };
        // Commit.
        self.eta = eta;
        self.nu = nu;
        self.act = act;
        if let Some(c) = advanced {
            self.current = c;
        }
        self.in_contact = in_contact;
        self.energy_total_j = energy_total_j;
        self.last = last;
        self.next_tick = tick + 1;
        Ok(out)
    }

    /// Bisection for the contact time within the sub-step starting at `t_start` from
    /// (η, ν): 40 halvings of h (0.01 s / 2⁴⁰ ≈ 1e-14 s), each re-integrating one RK4 step of
    /// the trial length. Returns the event at the first time found in contact.
    fn refine_contact(
        &self,
        tick: u64,
        t_start: f64,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        held: &HeldInputs,
        k1: &Derivative,
    ) -> Result<CollisionEvent, PlantError> {
        let cfg = &self.cfg;
        let drift = cfg.environment.ice_drift_ne_mps;
        let (mut lo, mut hi) = (0.0, self.h);
        let mut at_hi = None;
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            let (e, n, _) = rk4_substep(&self.model, eta, nu, held, mid, Some(k1));
            let c =
                collision::clearance(&self.ice, &cfg.hull, &e, &trig_of(&e), t_start + mid, drift)
                    .map_err(Self::ice_err(tick, "contact refinement".into()))?;
            if c.clearance_m <= 0.0 {
                hi = mid;
                at_hi = Some((e, n, c));
            } else {
                lo = mid;
            }
        }
        let (e, n, c) = match at_hi {
            Some(x) => x,
            None => {
                let (e, n, _) = rk4_substep(&self.model, eta, nu, held, hi, Some(k1));
                let c = collision::clearance(
                    &self.ice,
                    &cfg.hull,
                    &e,
                    &trig_of(&e),
                    t_start + hi,
                    drift,
                )
                .map_err(Self::ice_err(tick, "contact refinement".into()))?;
                (e, n, c)
            }
        };
        self.event(tick, t_start + hi, &e, &n, c)
    }

    fn event(
        &self,
        tick: u64,
        t_s: f64,
        eta: &Vector6<f64>,
        nu: &Vector6<f64>,
        c: collision::Clearance,
    ) -> Result<CollisionEvent, PlantError> {
        let drift = self.cfg.environment.ice_drift_ne_mps;
        let x_p = self.cfg.hull.contact_points_x_m[c.point];
        let p = c.position_ned_m;
        let grad = self
            .ice
            .gradient(p[0] - drift[0] * t_s, p[1] - drift[1] * t_s)
            .map_err(|source| PlantError::Ice {
                tick,
                what: format!("the contact point (hull point x = {x_p} m)"),
                source,
            })?;
        let (speed_mps, impact_angle_rad) = collision::impact(eta, nu, x_p, grad, drift);
        Ok(CollisionEvent {
            tick,
            t_s,
            hull_point_x_m: x_p,
            contact_point_ned_m: p,
            eta: arr(eta),
            speed_mps,
            impact_angle_rad,
            draft_m: c.draft_m,
        })
    }
}
