//! The docs stay honest: every repository path ARCHITECTURE.md and README.md name exists.

use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Backticked tokens that look like repository paths (contain a `/` or end in a known
/// extension, no spaces, not a URL or a key expression).
fn paths_in(text: &str) -> Vec<String> {
    // Drop fenced code blocks: they hold commands, not paths.
    let mut prose = String::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if !fenced {
            prose.push_str(line);
            prose.push('\n');
        }
    }
    let mut out = Vec::new();
    for (i, chunk) in prose.split('`').enumerate() {
        if i % 2 == 0 {
            continue;
        }
        let c = chunk.trim();
        let looks = (c.contains('/') || c.ends_with(".md") || c.ends_with(".toml") || c.ends_with(".rs"))
                && !c.contains(' ')
                && !c.contains("://")
                && !c.starts_with("floe/")
                && !c.contains('<')
                && !c.contains('*')
                && !c.starts_with("--")
                && !c.starts_with("tcp/")
            // Build outputs and code snippets are not repository paths.
            && !c.starts_with("target/")
            && !c.starts_with("runs/")
            && !c.contains('(')
            && !c.contains('"')
            && !c.contains('=');
        if looks {
            out.push(c.trim_end_matches(':').to_string());
        }
    }
    out
}

fn check(doc: &str) {
    let text = std::fs::read_to_string(root().join(doc)).unwrap();
    let paths = paths_in(&text);
    assert!(
        paths.len() > 5,
        "{doc} names suspiciously few paths: {paths:?}"
    );
    let missing: Vec<&String> = paths.iter().filter(|p| !root().join(p).exists()).collect();
    assert!(
        missing.is_empty(),
        "{doc} names paths that do not exist: {missing:?}"
    );
    let markers: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| is_merge_marker(l))
        .map(|(i, l)| (i + 1, l))
        .collect();
    assert!(
        markers.is_empty(),
        "{doc} holds unresolved merge-conflict markers at (line, text) {markers:?}"
    );
}

/// A line git writes around a conflict: `<<<<<<< ours`, `=======`, `>>>>>>> theirs`.
fn is_merge_marker(line: &str) -> bool {
    line.starts_with("<<<<<<< ") || line.starts_with(">>>>>>> ") || line == "======="
}

#[test]
fn merge_markers_are_recognised() {
    assert!(is_merge_marker("<<<<<<< HEAD"));
    assert!(is_merge_marker("======="));
    assert!(is_merge_marker(">>>>>>> perf"));
    assert!(!is_merge_marker("## Heading"));
    assert!(!is_merge_marker("==="));
}

#[test]
fn architecture_md_names_only_existing_paths() {
    check("ARCHITECTURE.md");
}

#[test]
fn readme_names_only_existing_paths() {
    check("README.md");
}
