use floe_controller::mpc::*;
use floe_controller::MpcConfig;
use std::time::Instant;
fn main() {
    let cfg = MpcConfig::thesis();
    let n = 10;
    // closed-loop-like: slowly varying reference, state follows prediction
    let mut mpc = AltitudeMpc::new(&cfg, n);
    let (mut th, mut d) = (0.0f64, 10.0f64);
    let mut times = vec![]; let mut hist = [0u32; 5]; let mut its = 0;
    for i in 0..3000 {
        let dref = 10.0 + 2.0 * ((i as f64) * 0.01).sin();
        let r = vec![dref; n]; let lo = vec![0.0; n]; let hi = vec![15.0; n]; let dr = vec![4.0; n+1];
        let t = Instant::now();
        let sol = mpc.solve(&MpcProblem{theta0_rad: th, depth0_m: d, surge_mps: 1.3, depth_ref_m:&r, depth_lower_m:&lo, depth_upper_m:&hi, draft_m:&dr});
        times.push(t.elapsed().as_secs_f64()*1e6);
        assert!(sol.status.is_ok());
        hist[sol.sqp_iterations as usize] += 1; its += sol.solver_iterations;
        th = sol.predicted[1].theta_rad; d = sol.predicted[1].depth_m;
    }
    times.sort_by(|a,b| a.partial_cmp(b).unwrap());
    println!("hist {:?} mean clarabel its/solve {:.1}", hist, its as f64 / 3000.0);
    println!("N={n}: median {:.0} us p90 {:.0} p99 {:.0} us max {:.0}", times[1500], times[2700], times[2970], times[2999]);
}
