"""The run-directory loader on a real run: every column of timeseries.csv, every event, and a
bus log whose samples decode as their schema types, consistent with the report."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floe.rundir import load_run, read_bus_log
from floe.roster import mission_roster


def test_loads_report_timeseries_and_events(rust_run):
    run = load_run(rust_run)
    header = (rust_run / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert list(run.timeseries) == header
    ts = run.timeseries
    assert len(ts["tick"]) == run.ticks and ts["tick"][0] == 0 and ts["tick"][-1] == run.ticks - 1
    assert np.all(np.diff(ts["tick"]) == 1)
    assert ts["depth_m"].dtype == np.float64 and ts["phase"].dtype.kind == "U"
    assert set(ts["controller_mode"]) <= {"Approach", "Retreat", "HeldAtMinimum", "DepthHold"}
    # report.json's energy is the last tick's cumulative propulsion energy, in Wh.
    assert ts["energy_j"][-1] / 3600.0 == pytest.approx(run.report["energy_wh"], rel=1e-12)
    # Empty cells are NaN: the MPC columns of a PID-only run.
    assert np.all(np.isnan(ts["mpc_u_mps"]))
    assert run.events and all({"tick", "t_s", "source", "kind", "severity", "message"} <= set(e) for e in run.events)
    reached = [e for e in run.events if e["kind"] == "waypoint_reached"]
    assert [int(next(v["value"] for v in e["values"] if v["name"] == "waypoint")) for e in reached] == run.report["waypoints_reached"]


def test_bus_log_holds_every_sample_of_every_tick(rust_run):
    run = load_run(rust_run)
    keys = [f"{s}/{t}" for s, t in mission_roster().expected_outputs(0)]
    counts: dict[str, int] = {}
    last_truth = None
    for e in read_bus_log(rust_run / "bus.log"):
        counts[e.key] = counts.get(e.key, 0) + 1
        if e.key == "plant/truth":
            last_truth = e
    assert counts == {k: run.ticks for k in keys}
    truth = last_truth.decode()
    assert truth.energy_total_j == pytest.approx(run.report["energy_wh"] * 3600.0, rel=1e-12)
    assert math.isclose(truth.t_s, (run.ticks - 1) * 0.04, rel_tol=1e-12)


def test_a_truncated_bus_log_says_where(tmp_path, rust_run):
    data = (rust_run / "bus.log").read_bytes()[:5000]
    (tmp_path / "bus.log").write_bytes(data)
    with pytest.raises(ValueError, match="truncated record at byte"):
        list(read_bus_log(tmp_path / "bus.log"))
    (tmp_path / "bad.log").write_bytes(b"NOTABUS!")
    with pytest.raises(ValueError, match="not a floe bus log"):
        list(read_bus_log(tmp_path / "bad.log"))
