use floe_controller::mpc::*;
use floe_controller::MpcConfig;
use std::time::Instant;
fn main() {
    let cfg = MpcConfig::thesis();
    for (th0, d0, dref) in [(12f64.to_radians(), 8.0, 12.0), (0.0, 10.0, 10.05), (0.0,10.0,5.0)] {
        let n = cfg.horizon_steps;
        let mut mpc = AltitudeMpc::new(&cfg, n);
        let r = vec![dref; n]; let lo = vec![0.0; n]; let hi = vec![15.0; n]; let dr = vec![0.0; n+1];
        let sol = mpc.solve(&MpcProblem{theta0_rad: th0, depth0_m: d0, surge_mps: 1.3, depth_ref_m:&r, depth_lower_m:&lo, depth_upper_m:&hi, draft_m:&dr});
        println!("{:?} sqp {} it {}", sol.status, sol.sqp_iterations, sol.solver_iterations);
        println!("q = {:?}", sol.q_rad_s.iter().map(|x| x.to_degrees()).collect::<Vec<_>>());
        println!("th = {:?}", sol.predicted.iter().map(|p| p.theta_rad.to_degrees()).collect::<Vec<_>>());
        println!("d = {:?}", sol.predicted.iter().map(|p| p.depth_m).collect::<Vec<_>>());
    }
    for n in [10usize, 25, 50] {
        let mut c = cfg; c.horizon_steps = n;
        let mut mpc = AltitudeMpc::new(&c, n);
        let mut times = vec![]; let mut hist = [0u32; 5];
        for i in 0..2000 {
            let err = ((i % 21) as f64 - 10.0) * 0.2;
            let r = vec![10.0 + err; n]; let lo = vec![0.0; n]; let hi = vec![15.0; n]; let dr = vec![4.0; n+1];
            let t = Instant::now();
            let sol = mpc.solve(&MpcProblem{theta0_rad: 0.02*((i%7) as f64 - 3.0), depth0_m: 10.0, surge_mps: 1.3, depth_ref_m:&r, depth_lower_m:&lo, depth_upper_m:&hi, draft_m:&dr});
            times.push(t.elapsed().as_secs_f64()*1e6);
            assert!(sol.status.is_ok()); hist[sol.sqp_iterations as usize] += 1;
        }
        times.sort_by(|a,b| a.partial_cmp(b).unwrap());
        println!("hist {:?}", hist); println!("N={n}: median {:.0} us p99 {:.0} us max {:.0}", times[1000], times[1980], times[1999]);
    }
}
