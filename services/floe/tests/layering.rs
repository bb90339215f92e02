//! Layering checked by the dependency graph, not by prose: `schemas` depends on no workspace
//! crate; the service cores (without their `shell` feature) depend on no transport, async
//! runtime or viewer crate.

use std::process::Command;

fn tree(package: &str, features: &[&str]) -> String {
    let mut args = vec![
        "tree",
        "--offline",
        "-p",
        package,
        "-e",
        "normal",
        "--prefix",
        "none",
        "--no-default-features",
    ];
    let joined = features.join(",");
    if !features.is_empty() {
        args.extend(["--features", &joined]);
    }
    let out = Command::new(env!("CARGO"))
        .args(&args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree -p {package}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn crates(tree: &str) -> Vec<String> {
    tree.lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_string)
        .collect()
}

const FORBIDDEN_IN_CORES: &[&str] = &["zenoh", "tokio", "rerun", "floe-bus", "async-std"];

#[test]
fn schemas_depend_on_no_workspace_crate() {
    let deps = crates(&tree("floe-schemas", &[]));
    let ws: Vec<&String> = deps
        .iter()
        .filter(|d| d.starts_with("floe-") && *d != "floe-schemas")
        .collect();
    assert!(ws.is_empty(), "floe-schemas depends on {ws:?}");
    assert!(!deps.iter().any(|d| d == "zenoh"));
}

#[test]
fn service_cores_know_nothing_about_the_bus() {
    for core in [
        "floe-plant",
        "floe-sensors",
        "floe-estimator",
        "floe-controller",
        "floe-supervisor",
    ] {
        let deps = crates(&tree(core, &[]));
        for bad in FORBIDDEN_IN_CORES {
            assert!(
                !deps.iter().any(|d| d == bad),
                "{core} (core, no shell feature) depends on {bad}"
            );
        }
        let ws: Vec<&String> = deps
            .iter()
            .filter(|d| d.starts_with("floe-") && *d != core && *d != "floe-schemas")
            .collect();
        assert!(ws.is_empty(), "{core} depends on workspace crates {ws:?}");
    }
}

#[test]
fn shells_are_where_the_bus_comes_in() {
    let deps = crates(&tree("floe-plant", &["shell"]));
    assert!(
        deps.iter().any(|d| d == "floe-bus"),
        "the plant shell should use floe-bus"
    );
}

fn features_of(args: &[&str]) -> std::collections::BTreeMap<String, String> {
    let mut all = vec!["tree", "--offline", "--prefix", "none", "-f", "{p} [{f}]"];
    all.extend(args);
    let out = Command::new(env!("CARGO"))
        .args(&all)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo {}: {}",
        all.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    let mut m: std::collections::BTreeMap<String, String> = Default::default();
    for l in String::from_utf8_lossy(&out.stdout).lines() {
        let l = l.trim_end_matches(" (*)");
        // "name vX.Y.Z [(path)] [features]": one package can appear as a host and a target
        // dependency with two feature sets; keep both, joined.
        if let (Some(name_ver), Some(i)) = (l.split(" [").next(), l.rfind('[')) {
            let key = name_ver.split(" (").next().unwrap_or(name_ver).to_string();
            let e = m.entry(key).or_default();
            if !e.split(' ').any(|f| f == &l[i..]) {
                e.push(' ');
                e.push_str(&l[i..]);
            }
        }
    }
    m
}

/// `cargo run --release` (the floe binary, no dev-dependencies) and the test command's
/// `cargo test --release --workspace` resolve every dependency they share with the same
/// features, so one build of zenoh and rerun serves both (a dev-dependency that turns a feature
/// on would make the second command rebuild them; services/floe/Cargo.toml turns such features
/// on for the binary too).
#[test]
fn the_binary_and_the_tests_share_one_build_of_the_dependencies() {
    let run = features_of(&["-p", "floe", "-e", "no-dev"]);
    let test = features_of(&["--workspace"]);
    let mut differ = vec![];
    for (pkg, f) in &run {
        let mut a: Vec<&str> = f.split_whitespace().collect();
        a.sort();
        if let Some(g) = test.get(pkg) {
            let mut b: Vec<&str> = g.split_whitespace().collect();
            b.sort();
            if a != b {
                differ.push(format!("{pkg}: run {a:?}, test {b:?}"));
            }
        }
    }
    assert!(run.len() > 100, "cargo tree listed {} packages", run.len());
    assert!(
        differ.is_empty(),
        "features differ between `cargo run` and `cargo test --workspace`:\n{}",
        differ.join("\n")
    );
}
