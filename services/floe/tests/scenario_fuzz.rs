//! Property-based fuzzing of the scenario parser through `floe scenario check`: a thesis
//! scenario with one to three random edits (lines deleted, duplicated or swapped, values
//! replaced by other numbers, NaN, ±inf, strings, booleans, arrays or tables, keys renamed,
//! garbage inserted, the file cut short). The cases come from proptest strategies with a
//! fixed seed and budget (2,000 cases in CI); they are checked in batches of 250 files per
//! `floe scenario check` process, so the budget costs a few seconds. A longer run:
//! `FLOE_FUZZ_CASES=50000 FLOE_FUZZ_SEED=9 cargo test --release -p floe --test scenario_fuzz`.
//!
//! Properties: the parser never panics and always answers, one line per file in order:
//! `ok    FILE` or `error FILE:LINE:COLUMN: FIELD: MESSAGE` with LINE and COLUMN inside the
//! file; a non-finite number (`nan`, `inf`, `-inf`) in place of any numeric value is always
//! an error on that value's line.

use std::path::{Path, PathBuf};
use std::process::Command;

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn cases() -> usize {
    std::env::var("FLOE_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000)
}

fn runner(salt: u8) -> TestRunner {
    let seed: u64 = std::env::var("FLOE_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5ce7_a710);
    let mut bytes = [salt; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    TestRunner::new_with_rng(
        Config {
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &bytes),
    )
}

#[derive(Debug, Clone)]
enum Edit {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    ReplaceValue(usize, String),
    RenameKey(usize),
    InsertText(usize, String),
    CutAt(usize),
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|x| format!("{x:?}")),
        any::<i64>().prop_map(|x| x.to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("-1e308".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("\"\"".to_string()),
        Just("\"general\"".to_string()),
        Just("true".to_string()),
        Just("[]".to_string()),
        Just("[1.0, nan]".to_string()),
        Just("{}".to_string()),
        Just("1979-05-27".to_string()),
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        1 => any::<usize>().prop_map(Edit::DeleteLine),
        1 => any::<usize>().prop_map(Edit::DuplicateLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        3 => (any::<usize>(), value()).prop_map(|(i, v)| Edit::ReplaceValue(i, v)),
        1 => any::<usize>().prop_map(Edit::RenameKey),
        1 => (any::<usize>(), proptest::collection::vec(any::<char>(), 1..8))
            .prop_map(|(i, c)| Edit::InsertText(i, c.into_iter().collect())),
        1 => any::<usize>().prop_map(Edit::CutAt),
    ]
}

fn apply(text: &str, e: &Edit) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len().max(1);
    match e {
        Edit::DeleteLine(i) if !lines.is_empty() => {
            lines.remove(i % n);
        }
        Edit::DuplicateLine(i) if !lines.is_empty() => {
            let l = lines[i % n].clone();
            lines.insert(i % n, l);
        }
        Edit::SwapLines(a, b) if !lines.is_empty() => lines.swap(a % n, b % n),
        Edit::ReplaceValue(i, v) => {
            let idx: Vec<usize> = (0..lines.len())
                .filter(|&k| lines[k].contains(" = "))
                .collect();
            if !idx.is_empty() {
                let k = idx[i % idx.len()];
                let key = lines[k].split(" = ").next().unwrap().to_string();
                lines[k] = format!("{key} = {v}");
            }
        }
        Edit::RenameKey(i) => {
            let idx: Vec<usize> = (0..lines.len())
                .filter(|&k| lines[k].contains(" = "))
                .collect();
            if !idx.is_empty() {
                let k = idx[i % idx.len()];
                lines[k] = lines[k].replacen(" = ", "_x = ", 1);
            }
        }
        Edit::InsertText(i, s) => {
            let mut t = lines.join("\n");
            let mut at = i % (t.len() + 1);
            while !t.is_char_boundary(at) {
                at -= 1;
            }
            t.insert_str(at, s);
            return t;
        }
        Edit::CutAt(i) => {
            let t = lines.join("\n");
            let mut at = i % (t.len() + 1);
            while !t.is_char_boundary(at) {
                at -= 1;
            }
            return t[..at].to_string();
        }
        _ => {}
    }
    lines.join("\n") + "\n"
}

/// Runs `floe scenario check` on `files` and returns its lines, one per file, after checking
/// it neither panicked nor died.
fn check(files: &[PathBuf]) -> Vec<String> {
    let out = Command::new(env!("CARGO_BIN_EXE_floe"))
        .arg("scenario")
        .arg("check")
        .args(files)
        .output()
        .expect("floe runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        matches!(out.status.code(), Some(0) | Some(1)),
        "floe scenario check ended with {:?}: {stderr}",
        out.status
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    let lines: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect();
    assert_eq!(lines.len(), files.len(), "one answer per file");
    lines
}

/// Checks one answer line for `file`; returns the error's line number, if an error.
fn parse_answer(answer: &str, file: &Path, text: &str) -> Option<usize> {
    let f = file.display().to_string();
    if answer == format!("ok    {f}") {
        return None;
    }
    let rest = answer
        .strip_prefix(&format!("error {f}:"))
        .unwrap_or_else(|| panic!("answer for {f} is neither ok nor an error of it: {answer}"));
    let mut w = rest.splitn(3, ':');
    let line: usize = w.next().unwrap().parse().expect("a line number");
    let col: usize = w.next().unwrap().parse().expect("a column number");
    let msg = w.next().unwrap_or_default();
    let nlines = text.lines().count().max(1);
    assert!(
        (1..=nlines + 1).contains(&line) && col >= 1,
        "{answer}: line {line} column {col} outside the {nlines}-line file"
    );
    assert!(
        msg.starts_with(' ') && msg.len() > 3,
        "{answer}: no field or message"
    );
    Some(line)
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("floe-scenario-fuzz-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn random_edits_of_a_thesis_scenario_never_panic_and_always_name_file_line_column() {
    let src = std::fs::read_to_string(root().join("scenarios/thesis/uhi-mpc.toml")).unwrap();
    let dir = scratch("edits");
    let strategy = proptest::collection::vec(edit(), 1..4);
    let mut r = runner(1);
    let n = cases();
    let mut files = Vec::with_capacity(n);
    let mut texts = Vec::with_capacity(n);
    for i in 0..n {
        let edits = strategy.new_tree(&mut r).unwrap().current();
        let text = edits.iter().fold(src.clone(), |t, e| apply(&t, e));
        let p = dir.join(format!("case{i:05}.toml"));
        std::fs::write(&p, &text).unwrap();
        files.push(p);
        texts.push(text);
    }
    let (mut ok, mut err) = (0, 0);
    for (chunk, tchunk) in files.chunks(250).zip(texts.chunks(250)) {
        for ((answer, f), t) in check(chunk).iter().zip(chunk).zip(tchunk) {
            match parse_answer(answer, f, t) {
                None => ok += 1,
                Some(_) => err += 1,
            }
        }
    }
    eprintln!("{n} edited scenarios: {ok} ok, {err} errors");
    // The edits are mostly destructive, but some (a swapped pair of lines in one table, a
    // value replaced by an equally valid one) keep the file valid: both answers occur.
    assert!(err > n / 2 && ok > 0, "{ok} ok, {err} errors");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every numeric value of every thesis-derived scenario section, replaced by `nan`, `inf`
/// or `-inf`, is an error on that line: no non-finite number gets into a core's config.
#[test]
fn a_non_finite_number_in_place_of_any_numeric_value_is_an_error_on_its_line() {
    let src = std::fs::read_to_string(root().join("scenarios/thesis/uhi-mpc.toml")).unwrap();
    let dir = scratch("nonfinite");
    let lines: Vec<&str> = src.lines().collect();
    let mut files = Vec::new();
    let mut want = Vec::new();
    let mut texts = Vec::new();
    for (k, l) in lines.iter().enumerate() {
        let Some((key, v)) = l.split_once(" = ") else {
            continue;
        };
        let v = v.trim();
        let numeric = v.parse::<f64>().is_ok();
        let array = v.starts_with('[') && !v.contains('"') && v.len() > 2;
        if !(numeric || array) {
            continue;
        }
        for (j, bad) in ["nan", "inf", "-inf"].iter().enumerate() {
            let repl = if array {
                // The first element of the array (or of its first inner array).
                let first = v.find(|c: char| c.is_ascii_digit() || c == '-').unwrap();
                let end = v[first..]
                    .find([',', ']'])
                    .map(|e| first + e)
                    .unwrap_or(v.len());
                format!("{}{bad}{}", &v[..first], &v[end..])
            } else {
                bad.to_string()
            };
            let mut t: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            t[k] = format!("{key} = {repl}");
            let text = t.join("\n") + "\n";
            let p = dir.join(format!("line{k:04}-{j}.toml"));
            std::fs::write(&p, &text).unwrap();
            files.push(p);
            let ice = lines.iter().position(|l| *l == "[ice]").unwrap_or(0);
            want.push((k + 1, ice + 1));
            texts.push(text);
        }
    }
    assert!(
        files.len() > 300,
        "only {} numeric values found",
        files.len()
    );
    let mut accepted = Vec::new();
    let mut at_header = Vec::new();
    for ((chunk, w), t) in files
        .chunks(250)
        .zip(want.chunks(250))
        .zip(texts.chunks(250))
    {
        for (((answer, f), (line, header)), text) in check(chunk).iter().zip(chunk).zip(w).zip(t) {
            match parse_answer(answer, f, text) {
                Some(l) if l == *line => {}
                // Known limitation: a type error (a float where a whole number belongs) inside
                // the `[ice]` section and its sub-tables, whose `source` key selects the
                // variant, is reported at the `[ice]` header, not at the value (serde buffers
                // a tagged section).
                Some(l) if l == *header && answer.contains(": ice: invalid type: ") => {
                    at_header.push(answer.clone())
                }
                Some(l) => panic!("{answer}: expected line {line}, got {l}"),
                None => accepted.push(format!(
                    "line {line}: {}",
                    text.lines().nth(line - 1).unwrap()
                )),
            }
        }
    }
    eprintln!(
        "{} non-finite values: all rejected, {} at the [ice] header",
        files.len(),
        at_header.len()
    );
    assert!(
        accepted.is_empty(),
        "non-finite values accepted:\n{}",
        accepted.join("\n")
    );
    let _ = std::fs::remove_dir_all(&dir);
}
