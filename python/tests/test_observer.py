"""The observer: flat records with stable columns, and the live-metrics example watching a real
run (the all-Rust uhi-general mission cut to 100 s) — what it reports for the last tick must be
what floe's report says, because both read the same samples."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time

import numpy as np

from floe import codec
from floe.observer import flatten, to_columns
from conftest import REPO, free_port, run_floe, scenario_variant


def golden(name):
    return codec.decode(name, (REPO / "schemas" / "golden" / f"{name}.bin").read_bytes())


def test_flat_columns_are_the_same_with_and_without_optional_values():
    frame = golden("SensorFrame")
    full = flatten(frame)
    assert full["uhi_radiance"] == 36.5 and full["imu_len"] == 2 and full["usbl_ned_m_2"] == 10.0
    assert math.isnan(full["dvl_value_0"]), "a missing option is NaN in every column it would have"
    frame.uhi = None
    empty = flatten(frame)
    assert list(empty) == list(full) and math.isnan(empty["uhi_altitude_m"])
    cmd = flatten(golden("ControlOutput"), "cmd")
    assert cmd["cmd_mode"] == "Retreat" and cmd["cmd_command_0"] == 1.65 and cmd["cmd_mpc_status"] == "BudgetExceeded"
    cols = to_columns([full, empty])
    assert cols["uhi_radiance"].dtype == np.float64 and cols["uhi_radiance"][0] == 36.5
    assert np.isnan(cols["uhi_radiance"][1])
    assert to_columns([cmd])["cmd_mode"].dtype.kind == "U"


def test_live_metrics_agrees_with_the_report(floe, py_env, tmp_path):
    scen = scenario_variant(REPO / "scenarios" / "thesis" / "uhi-general.toml", tmp_path / "short.toml", duration_s=100.0)
    port, session, out = free_port(), "pyobserver", tmp_path / "run"
    obs = subprocess.Popen(
        [sys.executable, str(REPO / "python" / "examples" / "live_metrics.py"), "--session", session,
         "--connect", f"tcp/127.0.0.1:{port}", "--scenario", str(scen), "--every-s", "25"],
        cwd=REPO, env=py_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        time.sleep(1.0)  # let it import and start connecting before the run begins
        r = run_floe(floe, ["run", str(scen), "--quiet", "--session", session, "--listen",
                            f"tcp/127.0.0.1:{port}", "--out", str(out)], py_env, 120)
        stdout, stderr = obs.communicate(timeout=30)
    finally:
        if obs.poll() is None:
            obs.kill()
            obs.wait()
    report = json.loads((out / "report.json").read_text())
    assert report["error"] is None, r.stderr
    assert obs.returncode == 0, stderr
    assert "end       finished: last tick reached" in stdout, stdout
    final = re.search(r"^final     tick (\d+) energy_j (\S+) drift_m (\S+) waypoints (\S*)$", stdout, re.M)
    assert final, stdout
    assert int(final.group(1)) == report["ticks"] - 1
    # The same last sample: the drift equal to the last bit (repr round-trips a float); the
    # energy within a few ulps, because the report stores it as J / 3600 (Wh).
    assert math.isclose(float(final.group(2)), report["energy_wh"] * 3600.0, rel_tol=1e-12)
    assert float(final.group(3)) == report["final_drift_m"]
    seen = re.search(r"^seen      ticks (\d+)…(\d+) \((\d+) ticks, (\d+) missed\)", stdout, re.M)
    assert seen and int(seen.group(3)) + int(seen.group(4)) == report["ticks"], stdout
    lines = [ln for ln in stdout.splitlines() if ln.startswith("t ")]
    assert len(lines) >= 2, "it printed as the run went"
