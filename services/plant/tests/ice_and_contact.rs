//! Ice field (generator, grid format, lookups) and hull–ice contact tests.

use floe_plant::ice::generator::{
    draw, generate, keel_draft, truncated_exponential_mean, IceConfig,
};
use floe_plant::*;

const STOP: ActuatorCommand = ActuatorCommand {
    shaft_rev_s: 0.0,
    delta_s_rad: 0.0,
    delta_r_rad: 0.0,
};

fn small_ice(seed: u64) -> IceConfig {
    let mut c = IceConfig::thesis_like(seed);
    c.area = Extent {
        n_min_m: 0.0,
        n_max_m: 60.0,
        e_min_m: -20.0,
        e_max_m: 30.0,
    };
    c
}

#[test]
fn generator_is_deterministic_per_seed() {
    let a = generate(&small_ice(11)).unwrap();
    let b = generate(&small_ice(11)).unwrap();
    let c = generate(&small_ice(12)).unwrap();
    assert_eq!(a, b);
    assert_ne!(a.field, c.field);
    assert_ne!(a.draws.keels, c.draws.keels);
}

/// Keel statistics over ≈ 2400 keels drawn for a 100 km × 100 km area:
/// * draft − cut-off follows the exponential (mean 1.5 m) truncated at the 10 m cap, whose
///   mean is s − L e^{−L/s}/(1 − e^{−L/s}) = 1.5 − 5·0.0357/0.9643 = 1.315 m (L = 5 m);
///   the fraction of excesses above s is (e^{−1} − e^{−L/s})/(1 − e^{−L/s}) = 0.3445;
/// * ln(spacing) ~ N(μ, σ²) with σ = 0.7, μ = ln 120 − σ²/2 = 4.5426 (so E[spacing] = 120 m);
/// * width = 3.9 × draft for every keel.
///
/// Tolerances: 4 standard errors of each estimate (σ/√n, √(p(1−p)/n), σ/√(2n)).
#[test]
fn keel_statistics_match_their_parameters() {
    let mut cfg = IceConfig::thesis_like(5);
    cfg.area = Extent {
        n_min_m: 0.0,
        n_max_m: 100_000.0,
        e_min_m: 0.0,
        e_max_m: 100_000.0,
    };
    cfg.grid_spacing_m = 20.0;
    let d = draw(&cfg).unwrap();
    let k = &cfg.keels;
    let n = d.keels.len() as f64;
    assert!(n > 2000.0, "{n} keels");
    let ex: Vec<f64> = d
        .keels
        .iter()
        .map(|kl| kl.draft_m - k.cutoff_draft_m)
        .collect();
    assert!(ex
        .iter()
        .all(|x| (0.0..=k.max_draft_m - k.cutoff_draft_m).contains(x)));
    let mean = ex.iter().sum::<f64>() / n;
    let sd = (ex.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let want = truncated_exponential_mean(1.5, 5.0);
    assert!((want - 1.315).abs() < 1e-3);
    println!("keels: {n}, mean excess draft {mean:.4} m (truncated exponential {want:.4} m)");
    assert!((mean - want).abs() < 4.0 * sd / n.sqrt());
    let q = (-5.0f64 / 1.5).exp();
    let p = ((-1.0f64).exp() - q) / (1.0 - q);
    let frac = ex.iter().filter(|x| **x > 1.5).count() as f64 / n;
    assert!(
        (frac - p).abs() < 4.0 * (p * (1.0 - p) / n).sqrt(),
        "{frac} vs {p}"
    );
    let ln: Vec<f64> = d.keels.iter().map(|kl| kl.spacing_m.ln()).collect();
    let mu = ln.iter().sum::<f64>() / n;
    let sig = (ln.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / n).sqrt();
    let mu_want = 120f64.ln() - 0.5 * 0.7 * 0.7;
    println!("ln spacing: mean {mu:.4} (want {mu_want:.4}), sd {sig:.4} (want 0.7)");
    assert!((mu - mu_want).abs() < 4.0 * 0.7 / n.sqrt());
    assert!((sig / 0.7 - 1.0).abs() < 4.0 / (2.0 * n).sqrt());
    assert!(d
        .keels
        .iter()
        .all(|kl| (kl.width_m - 3.9 * kl.draft_m).abs() < 1e-12));
}

/// Keel cross-sections on the raster: for a triangular keel of draft d over level ice of
/// draft t₀ and width W = 3.9 d at the level-ice underside, the draft exceeds
/// t₀ + (d − t₀)/2 over a width W/2. Measured on the 0.25 m grid (bilinear) along the keel
/// normal, away from other keels; 2 × that width / d must be 3.9 within 3 % (grid error
/// ≲ 0.25 m on widths of 20-39 m), and the apex draft d within 0.1 m (slope × h/2).
#[test]
fn keel_cross_sections_have_the_timco_burden_width_ratio() {
    let mut cfg = IceConfig::thesis_like(3);
    cfg.area = Extent {
        n_min_m: 0.0,
        n_max_m: 400.0,
        e_min_m: 0.0,
        e_max_m: 400.0,
    };
    cfg.grid_spacing_m = 0.25;
    cfg.level.roughness_std_m = 0.0;
    cfg.keels.along_variation = 0.0;
    cfg.keels.spacing_mean_m = 120.0;
    let g = generate(&cfg).unwrap();
    let level = cfg.level.draft_m;
    let mut checked = 0;
    for (idx, kl) in g.draws.keels.iter().enumerate() {
        let (sb, cb) = kl.direction_rad.sin_cos();
        let normal = [-sb, cb];
        // Foot of the perpendicular from the area centre onto the axis.
        let [pn, pe] = kl.axis_point_ne_m;
        let (cn, ce) = (200.0 - pn, 200.0 - pe);
        let along = cn * cb + ce * sb;
        let foot = [pn + along * cb, pe + along * sb];
        let w = kl.width_m;
        let inside = |n: f64, e: f64| (0.0..=400.0).contains(&n) && (0.0..=400.0).contains(&e);
        let at = |x: f64| [foot[0] + x * normal[0], foot[1] + x * normal[1]];
        let samples: Vec<f64> = (-100..=100).map(|i| f64::from(i) * 0.01 * w).collect();
        let clean = samples.iter().all(|&x| {
            let [n, e] = at(x);
            inside(n, e)
                && g.draws
                    .keels
                    .iter()
                    .enumerate()
                    .all(|(j, other)| j == idx || keel_draft(&cfg, other, n, e).is_none())
        });
        if !clean {
            continue;
        }
        let draft = |x: f64| {
            let [n, e] = at(x);
            g.field.draft_at(n, e).unwrap()
        };
        let half_relief = level + 0.5 * (kl.draft_m - level);
        let edge = |sign: f64| {
            let mut x = 0.0;
            while draft(sign * (x + 0.01)) >= half_relief {
                x += 0.01;
            }
            // Linear interpolation between x and x + 0.01.
            let (a, b) = (draft(sign * x), draft(sign * (x + 0.01)));
            x + 0.01 * (a - half_relief) / (a - b)
        };
        let width_half_relief = edge(1.0) + edge(-1.0);
        let ratio = 2.0 * width_half_relief / kl.draft_m;
        println!(
            "keel {idx}: draft {:.2} m, apex on grid {:.2} m, width ratio {ratio:.3}",
            kl.draft_m,
            draft(0.0)
        );
        assert!((ratio / 3.9 - 1.0).abs() < 0.03);
        assert!((draft(0.0) - kl.draft_m).abs() < 0.1);
        checked += 1;
    }
    assert!(checked >= 3, "only {checked} isolated keels");
}

#[test]
fn grid_file_round_trips_exactly_and_is_exact_at_nodes() {
    let g = generate(&small_ice(4)).unwrap();
    let text = g.field.to_grid_text().unwrap();
    let back = IceField::parse_grid(&text).unwrap();
    assert_eq!(back, g.field, "bit-identical round trip");
    assert_eq!(back.freeboard_m(), Some(0.1));
    let IceSource::Grid(grid) = back.source() else {
        panic!("a grid")
    };
    for i in 0..grid.rows() {
        for j in 0..grid.cols() {
            let n = grid.origin_n_m() + i as f64 * grid.spacing_m();
            let e = grid.origin_e_m() + j as f64 * grid.spacing_m();
            assert_eq!(back.draft_at(n, e).unwrap(), grid.node(i, j));
        }
    }
    assert!(text.starts_with("# floe ice draft grid"));
}

/// The thesis-like field covers the Table B.1 mission area, its modal draft (fullest 0.1 m
/// histogram bin) is the level draft (3 m, roughness σ = 0.1 m), deformed ice (draft > 3.5 m)
/// covers a minority of the area, and no draft exceeds the 10 m cap.
#[test]
fn thesis_like_field_covers_the_mission() {
    let cfg = IceConfig::thesis_like(4);
    let g = generate(&cfg).unwrap();
    let ext = g.field.extent().unwrap();
    assert!(
        ext.n_min_m <= 0.0 && ext.n_max_m >= 300.0 && ext.e_min_m <= 0.0 && ext.e_max_m >= 300.0
    );
    let IceSource::Grid(grid) = g.field.source() else {
        panic!("a grid")
    };
    let d = grid.drafts();
    let mut hist = [0usize; 120];
    for x in d {
        hist[((x / 0.1) as usize).min(119)] += 1;
    }
    let mode = (0..120).max_by_key(|&i| hist[i]).unwrap() as f64 * 0.1 + 0.05;
    let max = d.iter().copied().fold(0.0, f64::max);
    let deformed = d.iter().filter(|x| **x > 3.5).count() as f64 / d.len() as f64;
    println!(
        "thesis-like field: modal draft {mode:.2} m, max {max:.2} m, deformed fraction {deformed:.3}, {} keels",
        g.draws.keels.len()
    );
    assert!((mode - 3.0).abs() <= 0.1);
    assert!(max <= 10.0 + 1e-12);
    assert!(max > 7.0, "the survey area has deep keels");
    assert!(deformed > 0.05 && deformed < 0.5);
    let mesh = g.field.mesh(5.0).unwrap();
    assert_eq!((mesh.rows, mesh.cols), (81, 81));
    assert_eq!(mesh.draft_m[0], g.field.draft_at(-50.0, -50.0).unwrap());
}

#[test]
fn leaving_the_map_is_an_error_or_open_water() {
    let mut cfg = small_ice(1);
    let f = generate(&cfg).unwrap().field;
    match f.draft_at(61.0, 0.0) {
        Err(IceError::OutsideMap { n_m, e_m, .. }) => assert_eq!((n_m, e_m), (61.0, 0.0)),
        other => panic!("{other:?}"),
    }
    assert!(f.draft_ahead(59.0, 0.0, 0.0, 5.0).is_err());
    cfg.outside = OutsidePolicy::OpenWater;
    let f = generate(&cfg).unwrap().field;
    assert_eq!(f.draft_at(61.0, 0.0).unwrap(), 0.0);
    // Round trip keeps the policy.
    let back = IceField::parse_grid(&f.to_grid_text().unwrap()).unwrap();
    assert_eq!(back.draft_at(-5.0, 0.0).unwrap(), 0.0);
}

/// A linear ramp of ice: draft t(N) = 2 + 0.1 N on N ∈ [−10, 60], E ∈ [−10, 10].
fn ramp(outside: OutsidePolicy) -> IceField {
    let (rows, cols) = (71, 21);
    let mut d = Vec::new();
    for i in 0..rows {
        for _ in 0..cols {
            d.push(2.0 + 0.1 * (i as f64 - 10.0));
        }
    }
    IceField::from_grid(
        IceGrid::new(-10.0, -10.0, 1.0, rows, cols, d, outside).unwrap(),
        Some(0.1),
    )
    .unwrap()
}

/// A vehicle with no forces at all (no damping, no fins, no thrust, W = B, r_b = r_g): it keeps
/// its initial velocity exactly (C(ν)ν = 0 for pure surge or pure heave).
fn free_body() -> PlantConfig {
    let mut c = PlantConfig::remus100_thesis();
    let z = DampingConfig {
        d11: 0.0,
        d22: 0.0,
        d26: 0.0,
        d33: 0.0,
        d35: 0.0,
        d44: 0.0,
        d53: 0.0,
        d55: 0.0,
        d62: 0.0,
        d66: 0.0,
    };
    c.vehicle.damping = z;
    c.vehicle.buoyancy_n = c.vehicle.weight_n;
    c.vehicle.r_b_m = c.vehicle.r_g_m;
    c.vehicle.fins.cl_alpha = 0.0;
    c
}

fn run(p: &mut Plant, ticks: u64) -> Vec<PlantOutputs> {
    (0..=ticks).map(|k| p.step(k, &STOP).unwrap()).collect()
}

/// Rising at a constant w = −0.5 m/s from 5 m under flat ice of draft 3 m: the hull top
/// (depth − 0.095 m) reaches the ice at t* = (5 − 0.095 − 3)/0.5 = 3.81 s, inside tick 96's
/// interval (3.80, 3.84]. Bisection places it within 1e-9 s (far inside one 0.01 s sub-step);
/// velocity is normal to the ice: impact angle 90°, speed 0.5 m/s. One event only, though the
/// vehicle stays in contact (it is not stopped: the caller decides).
#[test]
fn rising_under_flat_ice_contact_time() {
    let init = InitialState {
        nu: [0.0, 0.0, -0.5, 0.0, 0.0, 0.0],
        ..InitialState::at_rest([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    };
    let mut p = Plant::new(&free_body(), IceField::flat(3.0, None).unwrap(), init).unwrap();
    let out = run(&mut p, 150);
    let events: Vec<&CollisionEvent> = out.iter().flat_map(|o| &o.collisions).collect();
    assert_eq!(events.len(), 1);
    let e = events[0];
    println!("contact: {e:?}");
    assert_eq!(e.tick, 96);
    assert!((e.t_s - 3.81).abs() < 1e-9, "t = {}", e.t_s);
    assert!((e.speed_mps - 0.5).abs() < 1e-12);
    assert!((e.impact_angle_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    assert_eq!(e.draft_m, 3.0);
    assert!((e.contact_point_ned_m[2] - 3.095).abs() < 1e-9);
    assert!(!out[95].in_contact && out[96].in_contact && out[150].in_contact);
    assert!((out[150].hull_clearance_m - (5.0 - 0.5 * 6.0 - 0.095 - 3.0)).abs() < 1e-9);
}

/// Level at 5 m, surging at 1 m/s north under the ramp t = 2 + 0.1 N: the nose (x = 0.8 m)
/// touches first, when 5 − 0.095 = 2 + 0.1 (N + 0.8), i.e. N = 28.25 m, t* = 28.25 s
/// (tick 707: 28.25/0.04 = 706.25). The velocity is horizontal and the ice underside slopes at
/// 0.1: impact angle atan(0.1) = 5.71°. Later the nose leaves the map (N + 0.8 > 60 at
/// t > 59.2 s): a typed error naming the tick and the position.
#[test]
fn nose_hits_sloping_ice_then_the_map_ends() {
    let init = InitialState {
        nu: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..InitialState::at_rest([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    };
    let mut p = Plant::new(&free_body(), ramp(OutsidePolicy::Error), init).unwrap();
    let mut events = Vec::new();
    let mut failure = None;
    for k in 0..2000 {
        match p.step(k, &STOP) {
            Ok(o) => events.extend(o.collisions),
            Err(e) => {
                failure = Some((k, e));
                break;
            }
        }
    }
    assert_eq!(events.len(), 1);
    let e = &events[0];
    println!("contact: {e:?}");
    assert_eq!(e.tick, 707);
    assert!((e.t_s - 28.25).abs() < 1e-9);
    assert_eq!(e.hull_point_x_m, 0.8);
    assert!((e.impact_angle_rad - 0.1f64.atan()).abs() < 1e-9);
    assert!((e.draft_m - 4.905).abs() < 1e-9);
    let (k, err) = failure.expect("the vehicle leaves the map");
    assert!((1480..=1481).contains(&k), "tick {k}");
    match &err {
        PlantError::Ice {
            tick,
            source: IceError::OutsideMap { n_m, .. },
            ..
        } => {
            assert_eq!(*tick, k);
            assert!(*n_m > 60.0);
        }
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains(&format!("tick {k}")), "{err}");
}

/// Two trapezoidal keels (draft 2 → 6 m, 2 m ramps) at N 20-30 and 50-60 over a vehicle
/// surging at 1 m/s at 5 m depth: two entries, so exactly two events, and the contact flag
/// clears between them.
#[test]
fn one_event_per_contact_entry() {
    let bump = |n: f64| -> f64 {
        let one = |a: f64| ((n - a + 2.0).min(a + 12.0 - n) * 2.0).clamp(0.0, 4.0);
        2.0 + one(20.0).max(one(50.0))
    };
    let (rows, cols) = (111, 11);
    let mut d = Vec::new();
    for i in 0..rows {
        for _ in 0..cols {
            d.push(bump(i as f64 - 10.0));
        }
    }
    let ice = IceField::from_grid(
        IceGrid::new(-10.0, -5.0, 1.0, rows, cols, d, OutsidePolicy::Error).unwrap(),
        None,
    )
    .unwrap();
    let init = InitialState {
        nu: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ..InitialState::at_rest([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    };
    let mut p = Plant::new(&free_body(), ice, init).unwrap();
    let out = run(&mut p, 2000); // 80 s: the nose reaches N = 80.8
    let events: Vec<&CollisionEvent> = out.iter().flat_map(|o| &o.collisions).collect();
    assert_eq!(events.len(), 2);
    // Nose meets the first ramp where 2 + 2 (N + 0.8 − 18) = 4.905: N = 18.6525, t = 18.6525 s.
    assert!((events[0].t_s - 18.6525).abs() < 1e-9, "{}", events[0].t_s);
    assert!((events[1].t_s - 48.6525).abs() < 1e-9, "{}", events[1].t_s);
    let idx = (40.0f64 / 0.04) as usize;
    assert!(!out[idx].in_contact);
}

/// Ice drift: the field moves with (v_N, v_E) = (0.1, 0) m/s, so at t = 10 s the draft above
/// a vehicle at rest at N = 20 is t₀(20 − 0.1·10) = 2 + 0.1·19 = 3.9 m.
#[test]
fn drifting_ice_moves_under_a_vehicle_at_rest() {
    let mut cfg = free_body();
    cfg.environment.ice_drift_ne_mps = [0.1, 0.0];
    let mut p = Plant::new(
        &cfg,
        ramp(OutsidePolicy::Error),
        InitialState::at_rest([20.0, 0.0, 8.0, 0.0, 0.0, 0.0]),
    )
    .unwrap();
    let out = run(&mut p, 250);
    assert!((out[0].ice_draft_m - 4.0).abs() < 1e-12);
    assert!((out[250].ice_draft_m - 3.9).abs() < 1e-9);
    assert!((out[250].altitude_m - 4.1).abs() < 1e-9);
}

/// The look-ahead draft is the draft `d` ahead along the heading.
#[test]
fn draft_ahead_is_reported_when_configured() {
    let mut cfg = free_body();
    cfg.draft_ahead_distance_m = Some(10.0);
    let mut p = Plant::new(
        &cfg,
        ramp(OutsidePolicy::Error),
        InitialState::at_rest([20.0, 0.0, 8.0, 0.0, 0.0, 0.0]),
    )
    .unwrap();
    let o = p.step(0, &STOP).unwrap();
    assert!((o.draft_ahead_m.unwrap() - (2.0 + 0.1 * 30.0)).abs() < 1e-12);
}

/// The tick's published contact check and CO draft are those of its last sub-step's state
/// (the plant reuses that sub-step's lookups): they equal, bit for bit, a fresh
/// `collision::clearance` at the published pose with exact trig and a fresh `draft_at` of the
/// CO, with and without ice drift, with and without a hull point at the CO, and from N = 0
/// exactly (where a hull point at x = 0 may give −0 + 0 = +0, a different lookup position).
#[test]
fn published_clearance_and_draft_equal_fresh_lookups() {
    let field = generate(&small_ice(3)).unwrap().field;
    for (drift, points, start) in [
        ([0.0, 0.0], vec![0.8, 0.0, -0.8], [10.0, 0.0, 4.0]),
        ([0.05, -0.02], vec![0.8, 0.0, -0.8], [10.0, 0.0, 4.0]),
        ([0.0, 0.0], vec![0.8, -0.8], [10.0, 0.0, 4.0]),
        ([0.0, 0.0], vec![0.0, 0.3], [0.0, -0.0, 4.0]),
    ] {
        let mut cfg = PlantConfig::remus100_thesis();
        cfg.environment.ice_drift_ne_mps = drift;
        cfg.hull.contact_points_x_m = points;
        let init = InitialState {
            eta: [start[0], start[1], start[2], 0.0, 0.05, 0.6],
            ..InitialState::thesis(start[2], &cfg)
        };
        let mut p = Plant::new(&cfg, field.clone(), init).unwrap();
        for k in 0..400 {
            let cmd = ActuatorCommand {
                shaft_rev_s: 1.6,
                delta_s_rad: 0.05 * (k as f64 * 0.05).sin(),
                delta_r_rad: 0.1 * (k as f64 * 0.03).cos(),
            };
            let o = p.step(k, &cmd).unwrap();
            let eta = nalgebra::Vector6::from(o.eta);
            let trig = vehicle::EulerTrig::new(o.eta[3], o.eta[4], o.eta[5]);
            let c = collision::clearance(p.ice(), &cfg.hull, &eta, &trig, o.t_s, drift).unwrap();
            let (sn, se) = (drift[0] * o.t_s, drift[1] * o.t_s);
            let t = p.ice().draft_at(o.eta[0] - sn, o.eta[1] - se).unwrap();
            assert_eq!(
                o.hull_clearance_m.to_bits(),
                c.clearance_m.to_bits(),
                "tick {k}"
            );
            assert_eq!(o.ice_draft_m.to_bits(), t.to_bits(), "tick {k}");
            assert_eq!(o.altitude_m.to_bits(), (o.eta[2] - t).to_bits(), "tick {k}");
        }
    }
}
