use crate::common::*;
use floe_estimator::*;

fn probe(cfg: &EstimatorConfig, plan: &Plan, secs: f64, label: &str) {
    let truth = Truth::new(Traj::standard(), secs + 1.0, plan.h_imu());
    let ticks = (secs / plan.tick_s).round() as u64;
    let mut max = [0.0f64; 9];
    run(cfg, &truth, plan, &Noise::default(), 1, ticks, |e, _, x| {
        let err = error(e, x);
        for i in 0..9 { max[i] = max[i].max(err[i].abs()); }
    });
    println!("{label}: {:?}", max.map(|v| format!("{v:.2e}")));
}

#[test]
fn probe_all() {
    let plan = Plan::standard();
    for lin in [Linearisation::Frozen, Linearisation::Jacobian] {
        for acc in [AccelModel::BodyLinear, AccelModel::SpecificForce] {
            let mut cfg = EstimatorConfig::thesis(0.0);
            cfg.linearisation = lin; cfg.accel_model = acc;
            let mut p = plan; p.accel_model = acc;
            probe(&cfg, &p, 300.0, &format!("{lin:?} {acc:?}"));
            if lin == Linearisation::Frozen && acc == AccelModel::SpecificForce { continue; }
            let mut cfg = EstimatorConfig::thesis_aided(0.0);
            cfg.linearisation = lin; cfg.accel_model = acc;
            probe(&cfg, &p, 300.0, &format!("aided {lin:?} {acc:?}"));
        }
    }
    let mut p = plan; p.depth_every = None; p.heading_every = None; p.dvl_every = None;
    let cfg = EstimatorConfig::thesis(0.0);
    probe(&cfg, &p, 60.0, "DR 100Hz");
    p.imu_per_tick = 8;
    probe(&cfg, &p, 60.0, "DR 200Hz");
    p.imu_per_tick = 16;
    probe(&cfg, &p, 60.0, "DR 400Hz");
}
