"""The full uhi-general mission (1000 s, 25 001 ticks) over Zenoh with the Python controller in
the loop (scenarios/python/uhi-general-python.toml) completes the protocol and writes its report,
and — because the Python port reproduces the Rust controller bit for bit — the run is the same
run as the all-Rust one: same digest (XXH3-128 over every sample), same outcome, same metrics."""

from __future__ import annotations

import json

from floe.rundir import load_run
from conftest import run_floe


def test_uhi_general_with_the_python_controller(floe, py_env, tmp_path, rust_run):
    out = tmp_path / "run"
    r = run_floe(floe, ["run", "scenarios/python/uhi-general-python.toml", "--quiet", "--out", str(out)], py_env, 600)
    assert (out / "report.json").exists(), f"no report:\n{r.stdout}\n{r.stderr}"
    run = load_run(out)
    ref = load_run(rust_run)
    assert run.error is None, f"{run.error}\n{r.stderr}"
    assert run.report["transport"] == "zenoh"
    assert run.ticks == ref.ticks
    assert run.outcome == ref.outcome, (run.outcome, ref.outcome)
    assert run.digest == ref.digest, "the Python controller changed some sample of the run"
    for k in ("waypoints_reached", "collisions", "min_altitude_m", "radiance_ok_share", "energy_wh", "final_phase"):
        assert run.report[k] == ref.report[k], k
    # The exit code is floe's verdict on the mission (0 only for `completed`), as for Rust.
    assert r.returncode == (0 if run.outcome == "completed" else 1)
    assert json.loads((out / "report.json").read_text())["scenario"] == "uhi-general-python"
