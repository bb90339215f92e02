//! Plant-core step benchmark: the thesis plant ([`PlantConfig::remus100_thesis`], Δt = 0.04 s,
//! 4 RK4 sub-steps) under the generated sea-ice field of the uhi-general scenario
//! (`scenarios/thesis/uhi-general.toml` [ice] = [`IceConfig::thesis_like`] with seed 1), from
//! the scenario's initial state (N 225 m, E 50 m, depth 10 m, heading 90°, 1.3 m/s).
//!
//! The command comes from a small deterministic autopilot in this file (no randomness): the
//! thesis lawn-mower waypoints with line-of-sight heading, and an altitude hold under the ice
//! whose set-point drops to zero for 20 s in every 100 s so the hull meets the ice (contacts,
//! bisection refinement and the contact-point gradient are exercised, not just open water).
//!
//! Pass 0 hashes the bit pattern of every output field of every tick (FNV-1a 64) and prints the
//! checksum: an optimisation of the core must leave it unchanged. The timed passes repeat the
//! same run without hashing and report steps/s and × real time, by wall clock and by the
//! thread's CPU time (`/proc/thread-self/schedstat`, so a busy machine shows in the gap).
//!
//! The checksum of this workload is 396fa6f02094a270 (x86-64, glibc libm; first recorded when
//! the bench was added, unchanged by the bit-identical optimisations that followed). A change
//! that alters it changes results and must say so.
//!
//! ```text
//! cargo bench -p floe-plant --bench plant
//! PLANT_BENCH_STEPS=25000 PLANT_BENCH_REPS=5 cargo bench -p floe-plant --bench plant
//! ```

use std::hint::black_box;
use std::time::Instant;

use floe_plant::ice::generator::{generate, IceConfig};
use floe_plant::{ActuatorCommand, IceField, InitialState, Plant, PlantConfig, PlantOutputs};

/// The uhi-general waypoints [N, E] (m), `[controller.los] waypoints_ne_m`.
const WAYPOINTS_NE_M: [[f64; 2]; 13] = [
    [225.0, 250.0],
    [195.0, 250.0],
    [195.0, 40.0],
    [165.0, 40.0],
    [165.0, 250.0],
    [135.0, 250.0],
    [135.0, 40.0],
    [105.0, 40.0],
    [105.0, 250.0],
    [75.0, 250.0],
    [75.0, 40.0],
    [45.0, 40.0],
    [45.0, 250.0],
];

fn env_usize(name: &str, default: usize) -> usize {
    match std::env::var(name) {
        Ok(s) => s
            .parse()
            .unwrap_or_else(|_| panic!("{name} = {s:?}: expected a non-negative integer")),
        Err(_) => default,
    }
}

/// CPU time of this thread \[s\] (first field of schedstat: ns on the CPU).
fn thread_cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
    s.split_whitespace()
        .next()
        .and_then(|x| x.parse::<u64>().ok())
        .map_or(f64::NAN, |ns| ns as f64 * 1e-9)
}

fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI {
        r + TAU
    } else {
        r
    }
}

/// A deterministic autopilot (thesis-like PD gains, Table C.1 form) over the plant's truth.
struct Autopilot {
    shaft_rev_s: f64,
    wp: usize,
}

impl Autopilot {
    fn command(&mut self, tick: u64, o: &PlantOutputs) -> ActuatorCommand {
        let [n, e, z, _phi, theta, psi] = o.eta;
        let [_u, _v, _w, _p, q, r] = o.nu;
        let target = WAYPOINTS_NE_M[self.wp];
        if (target[0] - n).hypot(target[1] - e) < 10.0 {
            self.wp = (self.wp + 1) % WAYPOINTS_NE_M.len();
        }
        let target = WAYPOINTS_NE_M[self.wp];
        let psi_d = (target[1] - e).atan2(target[0] - n);
        // Altitude set-point: 3 m, but 0 m for 20 s of every 100 s (hull into the ice).
        let t_s = tick as f64 * 0.04;
        let altitude_d = if t_s % 100.0 >= 60.0 && t_s % 100.0 < 80.0 {
            0.0
        } else {
            3.0
        };
        let depth_error = (altitude_d - o.altitude_m).clamp(-20.0, 20.0);
        let _ = z;
        let theta_d = (-0.2 * depth_error).clamp(-0.26, 0.26);
        ActuatorCommand {
            shaft_rev_s: self.shaft_rev_s,
            delta_s_rad: 1.5 * (theta - theta_d) + 1.9 * q,
            delta_r_rad: 1.6 * wrap(psi - psi_d) + 1.5 * r,
        }
    }
}

/// FNV-1a 64 over 64-bit words.
struct Fnv(u64);

impl Fnv {
    fn word(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f(&mut self, x: f64) {
        self.word(x.to_bits());
    }
    fn fs(&mut self, xs: &[f64]) {
        for &x in xs {
            self.f(x);
        }
    }
    fn b(&mut self, x: bool) {
        self.word(u64::from(x));
    }
    fn opt(&mut self, x: Option<f64>) {
        match x {
            Some(v) => {
                self.word(1);
                self.f(v);
            }
            None => self.word(0),
        }
    }

    /// Every field of the outputs (destructured, so a new field fails to compile here).
    fn outputs(&mut self, o: &PlantOutputs) {
        let PlantOutputs {
            tick,
            t_s,
            eta,
            nu,
            nu_dot,
            accel_body_mps2,
            nu_r,
            actuators,
            saturation,
            ice_draft_m,
            freeboard_m,
            altitude_m,
            draft_ahead_m,
            hull_clearance_m,
            in_contact,
            collisions,
            propulsion_power_w,
            propulsion_energy_tick_j,
            propulsion_energy_total_j,
            current_ned_mps,
            ice_drift_ne_mps,
            substeps,
        } = o;
        self.word(*tick);
        self.f(*t_s);
        self.fs(eta);
        self.fs(nu);
        self.fs(nu_dot);
        self.fs(accel_body_mps2);
        self.fs(nu_r);
        self.fs(&[
            actuators.shaft_rev_s,
            actuators.delta_s_rad,
            actuators.delta_r_rad,
        ]);
        self.b(saturation.shaft);
        self.b(saturation.stern);
        self.b(saturation.rudder);
        self.f(*ice_draft_m);
        self.opt(*freeboard_m);
        self.f(*altitude_m);
        self.opt(*draft_ahead_m);
        self.f(*hull_clearance_m);
        self.b(*in_contact);
        self.word(collisions.len() as u64);
        for c in collisions {
            let floe_plant::CollisionEvent {
                tick,
                t_s,
                hull_point_x_m,
                contact_point_ned_m,
                eta,
                speed_mps,
                impact_angle_rad,
                draft_m,
            } = c;
            self.word(*tick);
            self.f(*t_s);
            self.f(*hull_point_x_m);
            self.fs(contact_point_ned_m);
            self.fs(eta);
            self.f(*speed_mps);
            self.f(*impact_angle_rad);
            self.f(*draft_m);
        }
        self.f(*propulsion_power_w);
        self.f(*propulsion_energy_tick_j);
        self.f(*propulsion_energy_total_j);
        self.fs(current_ned_mps);
        self.fs(ice_drift_ne_mps);
        self.word(substeps.len() as u64);
        for s in substeps {
            let floe_plant::SubstepTruth {
                t_s,
                t_offset_s,
                eta,
                nu,
                nu_dot,
                accel_body_mps2,
            } = s;
            self.f(*t_s);
            self.f(*t_offset_s);
            self.fs(eta);
            self.fs(nu);
            self.fs(nu_dot);
            self.fs(accel_body_mps2);
        }
    }
}

struct Run {
    checksum: u64,
    final_eta: [f64; 6],
    collisions: usize,
    contact_ticks: usize,
    saturated_ticks: usize,
    min_altitude_m: f64,
    max_depth_m: f64,
}

/// One run of `steps` ticks after tick 0; `hash` decides whether outputs are hashed.
fn run(cfg: &PlantConfig, ice: &IceField, init: &InitialState, steps: u64, hash: bool) -> Run {
    let mut plant = Plant::new(cfg, ice.clone(), init.clone()).expect("thesis config is valid");
    let mut ap = Autopilot {
        shaft_rev_s: init.actuators.shaft_rev_s,
        wp: 0,
    };
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    let mut r = Run {
        checksum: 0,
        final_eta: [0.0; 6],
        collisions: 0,
        contact_ticks: 0,
        saturated_ticks: 0,
        min_altitude_m: f64::INFINITY,
        max_depth_m: f64::NEG_INFINITY,
    };
    let hold = ActuatorCommand {
        shaft_rev_s: init.actuators.shaft_rev_s,
        delta_s_rad: init.actuators.delta_s_rad,
        delta_r_rad: init.actuators.delta_r_rad,
    };
    let mut o = plant.step(0, &hold).expect("tick 0");
    for k in 1..=steps {
        if hash {
            h.outputs(&o);
            r.collisions += o.collisions.len();
            r.contact_ticks += usize::from(o.in_contact);
            let s = o.saturation;
            r.saturated_ticks += usize::from(s.shaft || s.stern || s.rudder);
            r.min_altitude_m = r.min_altitude_m.min(o.altitude_m);
            r.max_depth_m = r.max_depth_m.max(o.eta[2]);
        }
        let cmd = ap.command(k - 1, &o);
        o = plant
            .step(k, black_box(&cmd))
            .unwrap_or_else(|e| panic!("tick {k}: {e}"));
        black_box(&o);
    }
    if hash {
        h.outputs(&o);
    }
    r.checksum = h.0;
    r.final_eta = o.eta;
    r
}

fn main() {
    let steps = env_usize("PLANT_BENCH_STEPS", 25_000) as u64;
    let reps = env_usize("PLANT_BENCH_REPS", 5);
    let cfg = PlantConfig::remus100_thesis();
    let t = Instant::now();
    let ice = generate(&IceConfig::thesis_like(1))
        .expect("thesis-like ice config is valid")
        .field;
    let gen_s = t.elapsed().as_secs_f64();
    // The uhi-general [mission]: start [225, 50, 10] m, heading 90°, 1.3 m/s.
    let init = InitialState::thesis(10.0, &cfg);
    let sim_s = steps as f64 * cfg.dt_s;
    println!(
        "plant bench: {steps} steps of {} s ({sim_s} s simulated), {} sub-steps, ice generated in {gen_s:.3} s",
        cfg.dt_s, cfg.substeps
    );

    let r0 = run(&cfg, &ice, &init, steps, true);
    println!(
        "checksum {:016x}  (collisions {}, ticks in contact {}, ticks saturated {}, min altitude {:.3} m, max depth {:.2} m, final eta {:?})",
        r0.checksum,
        r0.collisions,
        r0.contact_ticks,
        r0.saturated_ticks,
        r0.min_altitude_m,
        r0.max_depth_m,
        r0.final_eta
    );

    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    for rep in 0..reps {
        let (t, c) = (Instant::now(), thread_cpu_s());
        let r = run(&cfg, &ice, &init, steps, false);
        let (w, c) = (t.elapsed().as_secs_f64(), thread_cpu_s() - c);
        assert_eq!(
            r.final_eta.map(f64::to_bits),
            r0.final_eta.map(f64::to_bits),
            "timed pass differs from the hashed pass"
        );
        println!(
            "pass {rep}: {w:.4} s wall, {c:.4} s CPU: {:.0} steps/s wall, {:.0} steps/s CPU",
            steps as f64 / w,
            steps as f64 / c
        );
        wall.push(w);
        cpu.push(c);
    }
    if reps > 0 {
        let best = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let median = |v: &[f64]| {
            let mut s = v.to_vec();
            s.sort_by(f64::total_cmp);
            s[s.len() / 2]
        };
        for (what, v) in [("wall", &wall), ("CPU", &cpu)] {
            let (b, m) = (best(v), median(v));
            println!(
                "{what:>4}: best {:.0} steps/s = {:.0}x real time ({:.3} us/step); median {:.0} steps/s = {:.0}x real time",
                steps as f64 / b,
                sim_s / b,
                b / steps as f64 * 1e6,
                steps as f64 / m,
                sim_s / m
            );
        }
    }
}
