//! Scenario files through the real `floe scenario check` and `floe scenario write`.
//!
//! - The malformed-scenario table `tests/scenarios/malformed/expected.toml`: every file of that
//!   folder is a thesis scenario with exactly one defect (the table's `find` → `replace` on its
//!   `source`), and `floe scenario check` prints exactly the one-line error the table gives —
//!   file, line, column, dotted field, and a message saying what was expected, with the unit.
//! - The checked-in scenarios (`scenarios/thesis/`, `scenarios/aborts/`) pass the check and are
//!   byte for byte what `floe scenario write` produces from the presets.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;

const MALFORMED: &str = "tests/scenarios/malformed";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `floe ARGS` in the workspace root (so that paths in messages are relative to it).
fn floe(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_floe"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("floe runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    case: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    file: String,
    defect: String,
    source: String,
    find: String,
    replace: String,
    line: usize,
    column: usize,
    field: String,
    message: String,
    unit: Option<String>,
}

impl Case {
    /// The line `floe scenario check` must print.
    fn expected_line(&self) -> String {
        format!(
            "error {MALFORMED}/{}:{}:{}: {}: {}",
            self.file, self.line, self.column, self.field, self.message
        )
    }
}

fn table() -> Table {
    let path = root().join(MALFORMED).join("expected.toml");
    let text = std::fs::read_to_string(&path).expect("expected.toml");
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Each malformed file is its thesis source with the one defect of the table: `find` occurs
/// exactly once in the source and replacing it gives the file. (`FLOE_BLESS=1` writes the
/// derived files instead, after a change of the thesis files.)
#[test]
fn every_malformed_file_is_a_thesis_scenario_with_one_defect() {
    let bless = std::env::var_os("FLOE_BLESS").is_some();
    for c in table().case {
        let source_path = root().join("scenarios/thesis").join(&c.source);
        let source = std::fs::read_to_string(&source_path)
            .unwrap_or_else(|e| panic!("{}: {e}", source_path.display()));
        assert_eq!(
            source.matches(&c.find).count(),
            1,
            "{}: `find` must occur exactly once in scenarios/thesis/{}",
            c.file,
            c.source
        );
        assert_ne!(c.find, c.replace, "{}: no defect", c.file);
        let derived = source.replacen(&c.find, &c.replace, 1);
        let path = root().join(MALFORMED).join(&c.file);
        if bless {
            std::fs::write(&path, &derived).unwrap();
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", c.file));
        assert!(
            text == derived,
            "{MALFORMED}/{} is not scenarios/thesis/{} with its one defect ({}); \
             re-derive with FLOE_BLESS=1 if the thesis file changed",
            c.file,
            c.source,
            c.defect
        );
    }
}

/// The table covers every file of the folder, at least 20, each once.
#[test]
fn the_table_covers_every_malformed_file() {
    let cases: Vec<String> = table().case.into_iter().map(|c| c.file).collect();
    let unique: BTreeSet<&String> = cases.iter().collect();
    assert_eq!(
        unique.len(),
        cases.len(),
        "a file appears twice in the table"
    );
    let files: BTreeSet<String> = std::fs::read_dir(root().join(MALFORMED))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml") && n != "expected.toml")
        .collect();
    assert_eq!(files, unique.into_iter().cloned().collect::<BTreeSet<_>>());
    assert!(cases.len() >= 20, "only {} malformed files", cases.len());
}

/// `floe scenario check` on every malformed file (one process, files in table order) prints
/// exactly the table's line for each, in order, and exits 1. Every message says what was
/// expected and, for a field with a unit, names it.
#[test]
fn every_malformed_file_fails_with_its_exact_error() {
    let cases = table().case;
    let paths: Vec<String> = cases
        .iter()
        .map(|c| format!("{MALFORMED}/{}", c.file))
        .collect();
    let mut args = vec!["scenario", "check"];
    args.extend(paths.iter().map(String::as_str));
    let (code, stdout, stderr) = floe(&args);
    assert_eq!(code, 1, "stderr: {stderr}");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), cases.len(), "stdout:\n{stdout}");
    for (c, got) in cases.iter().zip(&lines) {
        assert_eq!(*got, c.expected_line(), "{} ({})", c.file, c.defect);
        assert!(
            c.message.contains("expected"),
            "{}: the message must say what was expected",
            c.file
        );
        if let Some(u) = &c.unit {
            assert!(c.message.contains(u.as_str()), "{}: no unit `{u}`", c.file);
        }
    }
}

/// Every file of `dir` (relative to the root), by name.
fn toml_files(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect()
}

/// The thesis and abort scenarios pass `floe scenario check` and equal, byte for byte, what
/// `floe scenario write` writes from the presets into a temporary directory.
#[test]
fn checked_in_scenarios_pass_the_check_and_equal_the_presets() {
    let tmp = std::env::temp_dir().join(format!("floe-scenario-write-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let dir = |d: &str| tmp.join(d).display().to_string();
    let (code, _, stderr) = floe(&[
        "scenario",
        "write",
        &dir("thesis"),
        "--manoeuvres",
        &dir("manoeuvres"),
        "--aborts",
        &dir("aborts"),
    ]);
    assert_eq!(code, 0, "{stderr}");
    for folder in ["thesis", "aborts"] {
        let checked_in = root().join("scenarios").join(folder);
        let written = tmp.join(folder);
        let names = toml_files(&checked_in);
        assert_eq!(
            names,
            toml_files(&written),
            "scenarios/{folder}/ and the presets name different files"
        );
        assert!(!names.is_empty());
        let paths: Vec<String> = names
            .iter()
            .map(|n| format!("scenarios/{folder}/{n}"))
            .collect();
        let mut args = vec!["scenario", "check"];
        args.extend(paths.iter().map(String::as_str));
        let (code, stdout, _) = floe(&args);
        assert_eq!(code, 0, "{stdout}");
        for (n, line) in names.iter().zip(stdout.lines()) {
            assert_eq!(line, format!("ok    scenarios/{folder}/{n}"));
            let a = std::fs::read_to_string(checked_in.join(n)).unwrap();
            let b = std::fs::read_to_string(written.join(n)).unwrap();
            assert!(
                a == b,
                "scenarios/{folder}/{n} differs from its preset: run `floe scenario write`"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
}
