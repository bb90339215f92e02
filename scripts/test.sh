#!/usr/bin/env bash
# Every test of floe, from a clean clone: formatting, lints, then all tests from one release
# build. Called by .ci/run; the README names it as the test command.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never
# Each phase is announced with the time since the start, so a CI log shows where its minutes go.
phase() { echo "== [$((SECONDS / 60))m$((SECONDS % 60))s] $*"; }
phase "cargo fmt --check"
cargo fmt --all -- --check
phase "cargo clippy (release, all targets, -D warnings)"
cargo clippy --release --workspace --all-targets -- -D warnings
phase "cargo test (release)"
# services/floe/tests/compose.rs builds the FROM-scratch image (compose/build.sh) and runs the compose
# deployment when a Docker engine answers; without one its tests print "SKIPPED … no Docker engine" and pass.
cargo test --release --workspace --no-fail-fast
phase "python (venv target/py: pip install ./python pytest rerun-sdk[datafusion]==0.36.3; pytest python/tests)"
# The Python tests drive the release `floe` binary that cargo test built above (it builds the
# binary for the floe crate's integration tests) and start Python participants with the venv's
# python3.
python3 -m venv target/py
target/py/bin/python -m pip install --quiet --disable-pip-version-check pytest 'rerun-sdk[datafusion]==0.36.3' ./python
# The headless screenshot test (python/tests/test_recording.py) renders with Vulkan on the CPU:
# Debian's mesa Vulkan drivers (lavapipe). Installed when missing and apt-get is usable (root).
if [ ! -e /usr/share/vulkan/icd.d/lvp_icd.x86_64.json ] && command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
    phase "apt-get install mesa-vulkan-drivers (headless Rerun screenshots)"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers libvulkan1; } >/dev/null \
        || echo "mesa-vulkan-drivers could not be installed: the screenshot test will skip" >&2
fi
target/py/bin/python -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall ./python
rc=0
phase "pytest python/tests"
target/py/bin/python -m pytest -q -p no:cacheprovider python/tests || rc=$?
if [ "$rc" -eq 5 ]; then
    echo "pytest collected no tests under python/tests: the Python suite is missing" >&2
    exit 1
fi
phase "done (pytest exit status $rc)"
exit "$rc"
