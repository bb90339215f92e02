//! `floe sweep` (issue 6 item 4), through the real binary: 20 seeds of the thesis' risk-willing
//! UHI case (`scenarios/thesis/uhi-risk-willing.toml`, Table 4.2) report a collision
//! probability with its 95 % Wilson interval, and the runs use both cores.
//!
//! The missions are shortened to 500 s with `--duration 500` (the first half of the Table B.1
//! track, under the same ice) to keep this test near 20 s of wall time on the 2-core CI machine;
//! the statistics are the same code path as for the full 1000 s.
//!
//! "Uses both cores" is checked robustly: the sweep records when each run started and ended
//! and on which worker; with `--jobs 2` two runs must have overlapped in time, and both workers
//! must have run missions. (Process CPU time ÷ wall, also recorded, depends on what else the
//! machine does, so it is printed, not asserted.) Determinism across scheduling is checked by
//! re-running three of the seeds with `--jobs 1`: same digests.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn sweep(out: &std::path::Path, extra: &[&str]) -> Value {
    let _ = std::fs::remove_dir_all(out);
    let o = Command::new(env!("CARGO_BIN_EXE_floe"))
        .current_dir(root())
        .args([
            "sweep",
            "scenarios/thesis/uhi-risk-willing.toml",
            "--duration",
            "500",
            "--quiet",
            "--out",
        ])
        .arg(out)
        .args(extra)
        .output()
        .expect("floe sweep starts");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "floe sweep failed: {}\n{stdout}",
        String::from_utf8_lossy(&o.stderr)
    );
    println!("{stdout}");
    serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).expect("sweep.json"))
        .expect("sweep.json parses")
}

/// The 95 % Wilson score interval, written out independently of the implementation.
fn wilson(k: f64, n: f64) -> (f64, f64) {
    let z = 1.96_f64;
    let p = k / n;
    let c = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let h = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    (c - h, c + h)
}

#[test]
fn risk_willing_twenty_seeds_on_two_cores() {
    let tmp = std::env::temp_dir().join(format!("floe-sweep-test-{}", std::process::id()));
    let j = sweep(&tmp.join("jobs2"), &["--seeds", "20", "--jobs", "2"]);

    // The collision probability and its interval.
    let point = &j["points"][0];
    let n = point["runs"].as_f64().unwrap();
    let k = point["collided_runs"].as_f64().unwrap();
    assert_eq!(n, 20.0, "{point}");
    let p = point["p_collision"].as_f64().unwrap();
    assert_eq!(p, k / n);
    let lo = point["p_collision_ci95"][0].as_f64().unwrap();
    let hi = point["p_collision_ci95"][1].as_f64().unwrap();
    let (wlo, whi) = wilson(k, n);
    // 1e-3: z = 1.96 here against 1.95996… in floe.
    assert!(
        (lo - wlo.max(0.0)).abs() < 1e-3 && (hi - whi.min(1.0)).abs() < 1e-3,
        "interval [{lo}, {hi}] for {k}/{n}, expected [{wlo}, {whi}]"
    );
    assert!(
        lo <= p && p <= hi && hi > lo,
        "[{lo}, {hi}] must contain {p}"
    );

    // One row per run; every seed draws its own ice and noise.
    let runs = j["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 20);
    let mut seeds: Vec<u64> = runs.iter().map(|r| r["seed"].as_u64().unwrap()).collect();
    seeds.sort();
    assert_eq!(seeds, (1..=20).collect::<Vec<u64>>());
    let mut digests: Vec<&str> = runs.iter().map(|r| r["digest"].as_str().unwrap()).collect();
    digests.sort();
    digests.dedup();
    assert_eq!(digests.len(), 20, "every seed must give a different run");
    let collided = runs
        .iter()
        .filter(|r| r["collisions"].as_u64().unwrap() > 0)
        .count();
    assert_eq!(collided as f64, k);
    let csv = std::fs::read_to_string(tmp.join("jobs2/sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 21, "header + one row per run");
    let summary = std::fs::read_to_string(tmp.join("jobs2/summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 2, "header + one row per point");

    // The altitude distribution is consistent: min ≤ p5 ≤ mean of the run means.
    let (amin, ap5, amean) = (
        point["min_altitude_m"].as_f64().unwrap(),
        point["p5_altitude_m"].as_f64().unwrap(),
        point["mean_altitude_m"].as_f64().unwrap(),
    );
    assert!(amin <= ap5 && ap5 <= amean, "{amin} {ap5} {amean}");

    // Both cores: two runs overlapped in time, and both workers ran missions.
    let cpu = j["cpu_s"].as_f64().unwrap();
    let wall = j["wall_s"].as_f64().unwrap();
    println!("CPU {cpu:.1} s over {wall:.1} s wall = {:.2}×", cpu / wall);
    assert_eq!(j["max_concurrent_runs"].as_u64(), Some(2), "{j}");
    for w in [0, 1] {
        assert!(
            runs.iter().any(|r| r["worker"].as_u64() == Some(w)),
            "worker {w} ran no mission"
        );
    }

    // Scheduling does not change results: three seeds again with one job.
    let again = sweep(
        &tmp.join("jobs1"),
        &["--seeds", "3", "--seed0", "4", "--jobs", "1"],
    );
    for r in again["runs"].as_array().unwrap() {
        let seed = r["seed"].as_u64().unwrap();
        let first = runs
            .iter()
            .find(|x| x["seed"].as_u64() == Some(seed))
            .unwrap();
        assert_eq!(r["digest"], first["digest"], "seed {seed}");
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// A grid key that the file does not state, and a grid value out of range, fail with errors
/// naming the key and the range.
#[test]
fn grid_errors_name_the_key() {
    let run = |grid: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_floe"))
            .current_dir(root())
            .args([
                "sweep",
                "scenarios/thesis/uhi-risk-willing.toml",
                "--seeds",
                "1",
                "--grid",
                grid,
                "--out",
            ])
            .arg(std::env::temp_dir().join("floe-sweep-grid-error"))
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let e = run("controller.uhi_law.no_such_key=1");
    assert!(
        e.contains("unknown scenario key `controller.uhi_law.no_such_key`"),
        "{e}"
    );
    let e = run("scenario.dt_s=-1");
    assert!(
        e.contains("scenario.dt_s: got -1 s, expected 0 s < dt_s <= 1 s"),
        "{e}"
    );
}

/// `floe sweep` of the risk-willing case cut to 100 s, writing to `out`.
fn short_sweep(extra: &[&str], out: &std::path::Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_floe"));
    c.current_dir(root())
        .args([
            "sweep",
            "scenarios/thesis/uhi-risk-willing.toml",
            "--duration",
            "100",
        ])
        .args(extra)
        .arg("--out")
        .arg(out);
    c
}

/// Ctrl-C on a sweep keeps the study it has: no new run starts, the runs in flight are
/// discarded, the files hold exactly the runs that completed (each as its own clean run would
/// give it), `sweep.json` says it was interrupted, and the exit status is 130.
#[test]
fn an_interrupted_sweep_writes_the_runs_that_completed() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let out = std::env::temp_dir().join(format!("floe-sweep-interrupt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut child = short_sweep(&["--seeds", "200", "--jobs", "2"], &out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("floe sweep starts");
    let pid = child.id();
    let stdout = child.stdout.take().unwrap();
    let out_reader = std::thread::spawn(move || std::io::read_to_string(stdout).unwrap());
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut err_text = String::new();
    let mut done = 0;
    let mut line = String::new();
    while done < 3 {
        line.clear();
        assert!(
            stderr.read_line(&mut line).unwrap() > 0,
            "sweep ended early: {err_text}"
        );
        err_text.push_str(&line);
        if line.starts_with("sweep: [") {
            done += 1;
        }
    }
    let t = std::time::Instant::now();
    assert!(Command::new("kill")
        .arg("-INT")
        .arg(pid.to_string())
        .status()
        .unwrap()
        .success());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    err_text.push_str(&rest);
    let status = child.wait().unwrap();
    let took = t.elapsed().as_secs_f64();
    let stdout = out_reader.join().unwrap();
    assert_eq!(status.code(), Some(130), "{err_text}\n{stdout}");
    assert!(took < 10.0, "the interrupted sweep took {took:.1} s to end");

    let j: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(j["interrupted"], "interrupted by SIGINT", "{j}");
    assert_eq!(j["runs_planned"], 200);
    let m = j["runs_completed"].as_u64().unwrap();
    assert!((3..200).contains(&m), "{m} runs completed");
    assert!(
        err_text.contains(&format!(
            "floe sweep: interrupted by SIGINT after {m} of 200 runs"
        )),
        "{err_text}"
    );
    let runs = j["runs"].as_array().unwrap();
    assert_eq!(runs.len() as u64, m);
    assert_eq!(
        j["points"][0]["runs"].as_u64(),
        Some(m),
        "the summary covers them"
    );
    for r in runs {
        let outcome = r["outcome"].as_str().unwrap();
        assert!(!outcome.starts_with("failed"), "a cut run was kept: {r}");
    }
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count() as u64, m + 1, "{csv}");
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 2, "{summary}");

    // A kept run is whole: its digest is the one a sweep of that seed alone gives.
    let seed = runs[0]["seed"].as_u64().unwrap().to_string();
    let o = short_sweep(
        &["--seeds", "1", "--seed0", &seed, "--quiet"],
        &out.join("alone"),
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let alone: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("alone/sweep.json")).unwrap())
            .unwrap();
    assert_eq!(alone["runs"][0]["digest"], runs[0]["digest"]);
    let _ = std::fs::remove_dir_all(&out);
}
