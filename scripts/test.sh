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
# services/floe/tests/compose.rs builds the FROM-scratch image (compose/build.sh) and runs the compose
# deployment when a Docker engine answers; without one its tests print "SKIPPED … no Docker engine" and pass.
cargo test --release --workspace --no-fail-fast
echo "== python (venv target/py: pip install ./python pytest; pytest python/tests)"
# The Python tests drive the release `floe` binary that cargo test built above (it builds the
# binary for the floe crate's integration tests) and start Python participants with the venv's
# python3.
python3 -m venv target/py
target/py/bin/python -m pip install --quiet --disable-pip-version-check pytest ./python
target/py/bin/python -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall ./python
rc=0
target/py/bin/python -m pytest -q -p no:cacheprovider python/tests || rc=$?
if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests under python/tests: the Python suite is missing" >&2
    exit 1
fi
exit "$rc"
