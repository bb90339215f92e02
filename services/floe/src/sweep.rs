//! `floe sweep SCENARIO --seeds N --jobs J [--grid KEY=V1,V2 …]`: a Monte Carlo study.
//!
//! Every parameter point (the Cartesian product of the `--grid` values; one point without a
//! grid) is run with N seeds, `seed0, seed0 + 1, …` (default `seed0` = the scenario's seed).
//! A seed replaces `scenario.seed` (sensor noise) and, for a generated ice field, `ice.seed`
//! (a new ice field), exactly as `floe run --seed`. A grid key is a dotted scenario key
//! (`controller.uhi_law.radiance_threshold`, `supervisor.radiance.l_min_w_m2_sr_nm`,
//! `controller.uhi_law.min_desired_altitude_m`, …) that must exist in the file; the value
//! replaces it in the TOML text and the whole scenario is parsed and range-checked again, so a
//! bad grid value fails with the same error a bad file would. `--duration S` overrides
//! `scenario.duration_s` the same way (for short studies and CI).
//!
//! The runs are in-process (`floe run --in-process`: same cores, same digest as a distributed
//! run), one per worker thread, `--jobs` workers pulling from one queue. Outputs, in `--out`:
//! - `sweep.csv`: one row per run (point, seed, outcome, collisions, altitude min/mean/p5,
//!   radiance share, energy, waypoints, digest, wall time and worker);
//! - `summary.csv` (also printed): per point, the collision probability (share of runs with at
//!   least one collision) with its 95 % Wilson score interval, the altitude distribution
//!   (minimum over all runs, mean of the run means, 5th percentile of every under-ice sample of
//!   every run), the mean share of survey time with radiance ≥ L_min
//!   (`supervisor.radiance.l_min_w_m2_sr_nm`), mean energy and mean waypoints reached;
//! - `sweep.json`: the same summary plus the machine-side facts (wall time, process CPU time,
//!   the largest number of runs that overlapped in time).
//!
//! Ctrl-C (or SIGTERM) ends a sweep early without losing it: no new run starts, the runs in
//! flight stop at their next tick and are discarded (a run cut short is not a sample of the
//! study), the three files are written for the runs that completed, `sweep.json` says
//! `"interrupted": "interrupted by SIGINT"` with `runs_completed` of `runs_planned`, and the
//! exit status is 130. A second Ctrl-C exits at once.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{bail, Context, Result};

use crate::run::{build_all, set_seed, RunWriter};
use crate::scenario::Scenario;
use crate::services;

/// Options of `floe sweep`.
#[derive(clap::Args, Clone, Debug)]
pub struct SweepArgs {
    /// The scenario file (TOML).
    pub scenario: PathBuf,
    /// Seeds per parameter point.
    #[arg(long, default_value_t = 20)]
    pub seeds: u64,
    /// First seed (default: the scenario's seed).
    #[arg(long)]
    pub seed0: Option<u64>,
    /// Worker threads (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// A parameter axis: a dotted scenario key and its values, KEY=V1,V2,… (repeatable; the
    /// points are the Cartesian product).
    #[arg(long)]
    pub grid: Vec<String>,
    /// Override `scenario.duration_s` [s].
    #[arg(long)]
    pub duration: Option<f64>,
    /// Output directory (default: runs/sweep-<scenario>-<time>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No per-run lines on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// One `--grid` axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub key: String,
    pub values: Vec<String>,
}

/// Parses `KEY=V1,V2,…`.
pub fn parse_axis(s: &str) -> Result<Axis> {
    let (key, values) = s
        .split_once('=')
        .with_context(|| format!("--grid {s}: expected KEY=V1,V2,… (a dotted scenario key)"))?;
    let key = key.trim().to_string();
    let values: Vec<String> = values
        .split(',')
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .collect();
    if key.is_empty() || values.is_empty() {
        bail!("--grid {s}: expected KEY=V1,V2,… with at least one value");
    }
    Ok(Axis { key, values })
}

/// Replaces the existing value at dotted `key` in a TOML document by `raw` (parsed as a TOML
/// value; a bare word is a string; an integer replacing a float becomes a float).
pub fn set_key(doc: &mut toml_edit::DocumentMut, key: &str, raw: &str) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    let mut item = doc.as_item_mut();
    for (i, p) in parts.iter().enumerate() {
        let found = item.as_table_like_mut().and_then(|t| t.get_mut(p));
        item = found.with_context(|| {
            format!(
                "unknown scenario key `{}` (no `{p}` there); the grid replaces a value the file already states",
                parts[..=i].join(".")
            )
        })?;
    }
    let Some(old) = item.as_value() else {
        bail!("scenario key `{key}` is a table, expected a key with a value");
    };
    let mut new: toml_edit::Value = raw.parse().unwrap_or_else(|_| toml_edit::Value::from(raw));
    if let (toml_edit::Value::Float(_), toml_edit::Value::Integer(i)) = (old, &new) {
        new = toml_edit::Value::from(*i.value() as f64);
    }
    *item = toml_edit::Item::Value(new);
    Ok(())
}

/// One parameter point: its label and its validated scenario (before the seed).
struct Point {
    label: String,
    scenario: Scenario,
}

fn points(text: &str, file: &str, axes: &[Axis], duration: Option<f64>) -> Result<Vec<Point>> {
    let mut combos: Vec<Vec<(String, String)>> = vec![vec![]];
    for a in axes {
        combos = combos
            .into_iter()
            .flat_map(|c| {
                a.values.iter().map(move |v| {
                    let mut c = c.clone();
                    c.push((a.key.clone(), v.clone()));
                    c
                })
            })
            .collect();
    }
    combos
        .into_iter()
        .map(|combo| {
            let mut doc: toml_edit::DocumentMut = text
                .parse()
                .with_context(|| format!("{file}: not valid TOML"))?;
            if let Some(d) = duration {
                set_key(&mut doc, "scenario.duration_s", &format!("{d:?}"))
                    .with_context(|| format!("{file}: --duration"))?;
            }
            for (k, v) in &combo {
                set_key(&mut doc, k, v).with_context(|| format!("{file}: --grid {k}={v}"))?;
            }
            let label = if combo.is_empty() {
                "base".to_string()
            } else {
                combo
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            let scenario = Scenario::parse(&doc.to_string(), file)
                .map_err(|e| anyhow::anyhow!("{e}"))
                .with_context(|| format!("grid point {label}"))?;
            Ok(Point { label, scenario })
        })
        .collect()
}

/// One run of the sweep.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunRow {
    pub point: usize,
    pub seed: u64,
    pub outcome: String,
    pub collisions: u64,
    pub min_altitude_m: f64,
    pub mean_altitude_m: f64,
    pub p5_altitude_m: f64,
    pub radiance_ok_share: f64,
    pub energy_wh: f64,
    pub waypoints_reached: usize,
    pub waypoints_total: usize,
    pub digest: String,
    pub wall_s: f64,
    pub worker: usize,
    pub start_s: f64,
    pub end_s: f64,
    #[serde(skip)]
    altitudes: Vec<f64>,
}

/// The 95 % Wilson score interval of k successes in n trials (z = 1.96).
pub fn wilson(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n, z) = (k as f64, n as f64, 1.959_963_984_540_054);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The nearest-rank percentile `q` ∈ (0, 1] of `v` (sorted in place); NaN when empty.
pub fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let rank = (q * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// One in-process run: its outcome, its metrics and its digest, or None when Ctrl-C (or
/// SIGTERM) stopped it part-way: an interrupted run is not a sample of the study.
fn one_run(p: &Point, base: &Path, seed: u64) -> Result<Option<(String, RunWriter, String)>> {
    let mut s = p.scenario.clone();
    set_seed(&mut s, seed);
    let mut writer = RunWriter::metrics_only(&s)?;
    let mut parts = build_all(&s, base)?;
    let roster = services::roster(vec![]);
    let r = floe_bus::run_in_process(&roster, &mut parts, s.last_tick(), s.dt_ns(), &mut writer);
    let (summary, error) = match r {
        Ok(s) => (s, None),
        Err((floe_bus::BusError::ClockFailed(_), _)) if crate::launch::interrupted().is_some() => {
            return Ok(None)
        }
        Err((e, s)) => (s, Some(e)),
    };
    let m = &writer.metrics;
    let outcome = match (&error, m.phase.as_str()) {
        (Some(e), _) => format!("failed: {e}"),
        (None, "Abort") => format!("aborted: {}", m.abort_reason),
        (None, _) => "completed".to_string(),
    };
    Ok(Some((outcome, writer, summary.digest)))
}

/// Largest number of [start, end) intervals that overlap.
pub fn max_overlap(intervals: &[(f64, f64)]) -> usize {
    let mut ev: Vec<(f64, i32)> = intervals
        .iter()
        .flat_map(|(a, b)| [(*a, 1), (*b, -1)])
        .collect();
    // Ends before starts at equal times: touching intervals do not overlap.
    ev.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (mut cur, mut best) = (0i32, 0i32);
    for (_, d) in ev {
        cur += d;
        best = best.max(cur);
    }
    best as usize
}

/// Process CPU time (user + system, all threads) [s].
pub fn cpu_time_s() -> f64 {
    rusage_cpu_s(libc::RUSAGE_SELF)
}

/// CPU time of every child process waited for so far, and of their waited-for children [s].
pub fn children_cpu_time_s() -> f64 {
    rusage_cpu_s(libc::RUSAGE_CHILDREN)
}

fn rusage_cpu_s(who: libc::c_int) -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(who, &mut ru) } != 0 {
        return f64::NAN;
    }
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

/// What a sweep measured (also written as sweep.json).
#[derive(Debug, Clone, serde::Serialize)]
pub struct SweepResult {
    pub scenario: String,
    pub seeds: u64,
    pub jobs: usize,
    pub wall_s: f64,
    pub cpu_s: f64,
    pub max_concurrent_runs: usize,
    pub points: Vec<serde_json::Value>,
    /// Runs planned (points × seeds) and completed: fewer when the sweep was interrupted.
    pub runs_planned: usize,
    pub runs_completed: usize,
    /// "interrupted by SIGINT" when Ctrl-C (or SIGTERM) ended the sweep early: the files then
    /// hold the runs that had completed, and the runs in flight are discarded.
    pub interrupted: Option<String>,
}

/// Runs the sweep, writes its files and returns what it measured.
pub fn sweep(a: &SweepArgs) -> Result<SweepResult> {
    let file = a.scenario.display().to_string();
    let text =
        std::fs::read_to_string(&a.scenario).with_context(|| format!("reading scenario {file}"))?;
    let base = a.scenario.parent().unwrap_or(Path::new(".")).to_path_buf();
    let axes = a
        .grid
        .iter()
        .map(|g| parse_axis(g))
        .collect::<Result<Vec<_>>>()?;
    let pts = points(&text, &file, &axes, a.duration)?;
    anyhow::ensure!(a.seeds >= 1, "--seeds {}: expected at least 1", a.seeds);
    let seed0 = a.seed0.unwrap_or(pts[0].scenario.scenario.seed);
    let jobs = a
        .jobs
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        })
        .max(1);
    let name = pts[0].scenario.scenario.name.clone();
    let out = a.out.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        PathBuf::from("runs").join(format!("sweep-{name}-{t}"))
    });
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;

    let tasks: Vec<(usize, u64)> = (0..pts.len())
        .flat_map(|p| (0..a.seeds).map(move |i| (p, seed0 + i)))
        .collect();
    let next = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<RunRow>>> = Mutex::new(vec![None; tasks.len()]);
    let errors: Mutex<Vec<String>> = Mutex::new(vec![]);
    let t0 = Instant::now();
    let cpu0 = cpu_time_s();
    // Ctrl-C: no new run starts, the runs in flight stop at their next tick, and the files are
    // written with the runs that completed (a second Ctrl-C exits at once).
    crate::launch::catch_interrupts();
    std::thread::scope(|scope| {
        for worker in 0..jobs.min(tasks.len()) {
            let (tasks, next, rows, errors, pts, base) =
                (&tasks, &next, &rows, &errors, &pts, &base);
            scope.spawn(move || loop {
                if crate::launch::interrupted().is_some() {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(p, seed)) = tasks.get(i) else {
                    break;
                };
                let start = t0.elapsed().as_secs_f64();
                match one_run(&pts[p], base, seed) {
                    Ok(None) => break,
                    Ok(Some((outcome, w, digest))) => {
                        let end = t0.elapsed().as_secs_f64();
                        let m = &w.metrics;
                        let mut alts = m.altitudes.clone();
                        let row = RunRow {
                            point: p,
                            seed,
                            outcome,
                            collisions: m.collisions,
                            min_altitude_m: m.min_altitude_m,
                            mean_altitude_m: m.mean_altitude_m,
                            p5_altitude_m: percentile(&mut alts, 0.05),
                            radiance_ok_share: m.radiance_ok_share,
                            energy_wh: m.energy_j / 3600.0,
                            waypoints_reached: m.waypoints_reached.len(),
                            waypoints_total: pts[p].scenario.controller.los.waypoints_ne_m.len(),
                            digest,
                            wall_s: end - start,
                            worker,
                            start_s: start,
                            end_s: end,
                            altitudes: alts,
                        };
                        if !a.quiet {
                            eprintln!(
                                "sweep: [{}/{}] point {} seed {seed}: {} ({} collisions, min altitude {:.2} m) in {:.2} s on worker {worker}",
                                i + 1,
                                tasks.len(),
                                p,
                                row.outcome,
                                row.collisions,
                                row.min_altitude_m,
                                row.wall_s
                            );
                        }
                        rows.lock().expect("rows")[i] = Some(row);
                    }
                    Err(e) => errors
                        .lock()
                        .expect("errors")
                        .push(format!("point {p} seed {seed}: {e:#}")),
                }
            });
        }
    });
    let wall_s = t0.elapsed().as_secs_f64();
    let cpu_s = cpu_time_s() - cpu0;
    let errors = errors.into_inner().expect("errors");
    if !errors.is_empty() {
        bail!(
            "floe sweep: {} run(s) could not start: {}",
            errors.len(),
            errors.join("; ")
        );
    }
    crate::launch::release_interrupts();
    let interrupted = crate::launch::interrupt_reason();
    let rows: Vec<RunRow> = rows
        .into_inner()
        .expect("rows")
        .into_iter()
        .flatten()
        .collect();
    if interrupted.is_none() {
        anyhow::ensure!(
            rows.len() == tasks.len(),
            "floe sweep: a run did not report"
        );
    }

    // sweep.csv
    let mut csv = String::from(
        "point,label,seed,outcome,collisions,min_altitude_m,mean_altitude_m,p5_altitude_m,radiance_ok_share,energy_wh,waypoints_reached,waypoints_total,digest,wall_s,worker\n",
    );
    for r in &rows {
        csv.push_str(&format!(
            "{},\"{}\",{},\"{}\",{},{},{},{},{},{},{},{},{},{:.3},{}\n",
            r.point,
            pts[r.point].label,
            r.seed,
            r.outcome.replace('"', "'"),
            r.collisions,
            r.min_altitude_m,
            r.mean_altitude_m,
            r.p5_altitude_m,
            r.radiance_ok_share,
            r.energy_wh,
            r.waypoints_reached,
            r.waypoints_total,
            r.digest,
            r.wall_s,
            r.worker
        ));
    }
    std::fs::write(out.join("sweep.csv"), csv)?;

    // summary per point
    let mut summary = String::from(
        "point,label,runs,collided_runs,p_collision,p_collision_lo95,p_collision_hi95,min_altitude_m,mean_altitude_m,p5_altitude_m,radiance_ok_share,energy_wh,waypoints_reached,aborted,failed\n",
    );
    let mut points_json = vec![];
    println!(
        "floe sweep {name}: {} point(s) × {} seeds, {jobs} jobs, {:.1} s wall, CPU {:.1} s ({:.2}× wall), up to {} runs at once",
        pts.len(),
        a.seeds,
        wall_s,
        cpu_s,
        cpu_s / wall_s.max(1e-9),
        max_overlap(&rows.iter().map(|r| (r.start_s, r.end_s)).collect::<Vec<_>>())
    );
    println!(
        "{:<40} {:>4} {:>22} {:>8} {:>8} {:>8} {:>7} {:>8} {:>6}",
        "point", "runs", "P(collision) [95 %]", "alt min", "mean", "p5", "L≥Lmin", "energy", "wpts"
    );
    for (pi, p) in pts.iter().enumerate() {
        let rs: Vec<&RunRow> = rows.iter().filter(|r| r.point == pi).collect();
        let n = rs.len() as u64;
        if n == 0 {
            // Only when interrupted: this point has no completed run to summarise.
            continue;
        }
        let k = rs.iter().filter(|r| r.collisions > 0).count() as u64;
        let (lo, hi) = wilson(k, n);
        let pc = k as f64 / n as f64;
        let mean = |f: &dyn Fn(&RunRow) -> f64| rs.iter().map(|r| f(r)).sum::<f64>() / n as f64;
        let min_alt = rs
            .iter()
            .map(|r| r.min_altitude_m)
            .fold(f64::INFINITY, f64::min);
        let mean_alt = mean(&|r| r.mean_altitude_m);
        let mut pooled: Vec<f64> = rs
            .iter()
            .flat_map(|r| r.altitudes.iter().copied())
            .collect();
        let p5 = percentile(&mut pooled, 0.05);
        let rad = mean(&|r| r.radiance_ok_share);
        let energy = mean(&|r| r.energy_wh);
        let wpts = mean(&|r| r.waypoints_reached as f64);
        let aborted = rs
            .iter()
            .filter(|r| r.outcome.starts_with("aborted"))
            .count();
        let failed = rs
            .iter()
            .filter(|r| r.outcome.starts_with("failed"))
            .count();
        summary.push_str(&format!(
            "{pi},\"{}\",{n},{k},{pc},{lo},{hi},{min_alt},{mean_alt},{p5},{rad},{energy},{wpts},{aborted},{failed}\n",
            p.label
        ));
        println!(
            "{:<40} {:>4} {:>5.2} [{:.2}, {:.2}] {:>6.2} m {:>6.2} m {:>6.2} m {:>6.1} % {:>5.1} Wh {:>6.1}",
            p.label,
            n,
            pc,
            lo,
            hi,
            min_alt,
            mean_alt,
            p5,
            100.0 * rad,
            energy,
            wpts
        );
        points_json.push(serde_json::json!({
            "label": p.label, "runs": n, "collided_runs": k, "p_collision": pc,
            "p_collision_ci95": [lo, hi], "min_altitude_m": min_alt, "mean_altitude_m": mean_alt,
            "p5_altitude_m": p5, "radiance_ok_share": rad, "energy_wh": energy,
            "waypoints_reached": wpts, "aborted": aborted, "failed": failed,
        }));
    }
    std::fs::write(out.join("summary.csv"), summary)?;
    let result = SweepResult {
        scenario: name,
        seeds: a.seeds,
        jobs,
        wall_s,
        cpu_s,
        max_concurrent_runs: max_overlap(
            &rows
                .iter()
                .map(|r| (r.start_s, r.end_s))
                .collect::<Vec<_>>(),
        ),
        points: points_json,
        runs_planned: tasks.len(),
        runs_completed: rows.len(),
        interrupted,
    };
    let mut j = serde_json::to_value(&result)?;
    j["runs"] = serde_json::to_value(&rows)?;
    std::fs::write(
        out.join("sweep.json"),
        serde_json::to_string_pretty(&j)? + "\n",
    )?;
    println!(
        "wrote {}/{{sweep.csv,summary.csv,sweep.json}}",
        out.display()
    );
    if let Some(why) = &result.interrupted {
        eprintln!(
            "floe sweep: {why} after {} of {} runs; the files hold the {} completed runs (the runs in flight were discarded)",
            result.runs_completed, result.runs_planned, result.runs_completed
        );
    }
    Ok(result)
}

/// `floe sweep` (exit status 128 + the signal when interrupted, the shell's convention).
pub fn run(a: SweepArgs) -> Result<i32> {
    let r = sweep(&a)?;
    Ok(match r.interrupted {
        Some(_) => crate::launch::interrupted().map_or(1, |sig| 128 + sig),
        None => 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wilson interval for 0/20 and 10/20 (values from the closed form, z = 1.96).
    #[test]
    fn wilson_interval() {
        let (lo, hi) = wilson(0, 20);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.1611).abs() < 1e-3, "{hi}");
        let (lo, hi) = wilson(10, 20);
        assert!(
            (lo - 0.2993).abs() < 1e-3 && (hi - 0.7007).abs() < 1e-3,
            "{lo} {hi}"
        );
    }

    #[test]
    fn overlap_and_percentile() {
        assert_eq!(max_overlap(&[(0.0, 1.0), (1.0, 2.0)]), 1);
        assert_eq!(max_overlap(&[(0.0, 1.5), (1.0, 2.0), (1.2, 1.3)]), 3);
        let mut v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&mut v, 0.05), 5.0);
    }

    #[test]
    fn grid_keys_replace_existing_values_only() {
        let mut doc: toml_edit::DocumentMut = "[a]\nx = 1.0\nname = \"n\"\n".parse().unwrap();
        set_key(&mut doc, "a.x", "3").unwrap();
        assert_eq!(doc["a"]["x"].as_float(), Some(3.0));
        set_key(&mut doc, "a.name", "word").unwrap();
        assert_eq!(doc["a"]["name"].as_str(), Some("word"));
        let e = set_key(&mut doc, "a.y", "1").unwrap_err().to_string();
        assert!(e.contains("unknown scenario key `a.y`"), "{e}");
        assert!(set_key(&mut doc, "a", "1").is_err());
    }
}
