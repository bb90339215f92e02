use floe_plant::*;
use floe_plant::integrate::*;
use nalgebra::{Vector3, Vector6};

#[test]
fn probe() {
    let cfg = PlantConfig::remus100_thesis();
    let m = vehicle::VehicleModel::new(&cfg.vehicle).unwrap();
    let held = HeldInputs { actuators: ActuatorState { shaft_rev_s: 1.6, delta_s_rad: 0.01, delta_r_rad: 0.02 }, current_ned_mps: Vector3::zeros() };
    let mut eta = Vector6::new(1.0, 2.0, 3.0, 0.01, 0.02, 1.5);
    let mut nu = Vector6::new(1.3, 0.01, 0.02, 0.01, 0.02, 0.03);
    let t = std::time::Instant::now();
    for _ in 0..1_000_000 {
        let (e, n) = rk4_substep(&m, &eta, &nu, &held, 0.01, None);
        eta = e; nu = n;
    }
    println!("rk4: {:?}/call {eta}", t.elapsed() / 1_000_000);
    let init = InitialState::thesis(15.0, &cfg);
    let cmd = ActuatorCommand { shaft_rev_s: init.actuators.shaft_rev_s, delta_s_rad: 0.0, delta_r_rad: 0.05 };
    let mut p = Plant::new(&cfg, IceField::open_water(), init).unwrap();
    let t = std::time::Instant::now();
    for k in 0..25_000u64 { let o = p.step(k, &cmd).unwrap(); std::hint::black_box(o); }
    println!("step: {:?}/call", t.elapsed() / 25_000);
}
