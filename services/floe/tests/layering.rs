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
