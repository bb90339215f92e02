#!/usr/bin/env bash
# Every test of floe, from a clean clone: formatting, lints, then all tests from one release
# build. Called by .ci/run; the README names it as the test command.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy (release, all targets, -D warnings)"
cargo clippy --release --workspace --all-targets -- -D warnings
echo "== cargo test (release)"
cargo test --release --workspace --no-fail-fast
