"""The Python controller (python/examples/uhi_controller.py) against the Rust controller.

The main check replays an in-process run of scenarios/thesis/uhi-general.toml: for every tick
of its bus log, the Python controller gets the estimate and measurements of tick k and the
mission status of tick k−1 — exactly what the Rust controller got — and its command must match
the recorded `controller/command` sample within 1e-9 (the issue's bound; the port performs the
same floating-point operations in the same order through the same C math library, so the samples
are expected to be byte-identical, which is asserted too). The unit checks are the tables of the
Rust core's own tests (pid.rs, uhi_law.rs, lib.rs, los.rs)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import uhi_controller as U
from floe import codec
from floe.rundir import read_bus_log
from floe.scenario import load_scenario
from conftest import REPO

#: The issue's reproduction bound on each command component [rev/s, rad].
TOL = 1e-9


def ticks_of(bus_log: Path):
    """The bus log grouped by tick: (tick, {sender/topic: payload})."""
    cur, samples = None, {}
    for e in read_bus_log(bus_log):
        if cur is not None and e.tick != cur:
            yield cur, samples
            samples = {}
        cur = e.tick
        samples[e.key] = e.payload
    if cur is not None:
        yield cur, samples


def test_python_controller_reproduces_the_rust_commands(rust_run: Path):
    ctl = U.UhiController.from_scenario(load_scenario(REPO / "scenarios" / "thesis" / "uhi-general.toml"))
    previous_mission = None
    n = identical = 0
    worst = 0.0
    for tick, s in ticks_of(rust_run / "bus.log"):
        est = codec.decode("StateEstimate", s["estimator/estimate"])
        frame = codec.decode("SensorFrame", s["sensors/measurements"])
        out = ctl.step_samples(tick, est, frame, previous_mission)
        previous_mission = codec.decode("MissionStatus", s["supervisor/mission"])
        ref = codec.decode("ControlOutput", s["controller/command"])
        for a, b in zip(out.command, ref.command):
            worst = max(worst, abs(a - b))
        assert max(abs(a - b) for a, b in zip(out.command, ref.command)) <= TOL, (
            f"tick {tick}: Python {out.command} vs Rust {ref.command}"
        )
        assert out.mode == ref.mode and out.active_waypoint == ref.active_waypoint, f"tick {tick}"
        identical += codec.encode(out) == s["controller/command"]
        n += 1
    assert n == 25001, f"the reference run has {n} ticks, expected the full 1000 s mission"
    assert identical == n, f"{n - identical} of {n} samples differ in bytes (worst command difference {worst:g})"


def test_pid_update_follows_the_documented_formula():
    pid = U.Pid(2.0, 0.5, 0.1, -10.0, 10.0)
    i = 0.0
    for e, r in zip([1.0, 0.5, -0.25, 2.0], [0.0, 1.0, -2.0, 0.3]):
        out = pid.update(e, r, 0.04)
        assert abs(out.value - (2.0 * e + 0.5 * i + 0.1 * r)) < 1e-15
        i += e * 0.04
    sat = U.Pid(1.0, 1.0, 0.0, -0.5, 0.5)
    for _ in range(100):
        assert sat.update(2.0, 0.0, 0.1).value == 0.5
    assert sat.integral == 0.0, "no windup while saturated"
    pre = U.Pid(0.05, 0.001, 0.0, -0.26, 0.26)
    pre.preload(0.1, 1.0, 0.0)
    assert abs(pre.update(1.0, 0.0, 0.04).value - 0.1) < 1e-12, "bumpless"


def test_wrap_pi_table():
    pi = math.pi
    for x, y in [(0.0, 0.0), (pi, pi), (-pi, pi), (3 * pi, pi), (1.5 * pi, -0.5 * pi), (-0.1, -0.1), (7.0, 7.0 - 2 * pi)]:
        assert abs(U.wrap_pi(x) - y) < 1e-12, x


def test_uhi_law_table_eq_3_10():
    """The table of uhi_law.rs: general (35, 1/35, 4), conservative (25, 1/70, 5), risk-willing
    (50, 1/17.5, 3); a_d never below a_des^min."""
    g = dict(radiance_threshold=35.0, reaction_coefficient=1 / 35, min_desired_altitude_m=4.0, pitch_margin_m_per_rad=0.0)
    c = dict(radiance_threshold=25.0, reaction_coefficient=1 / 70, min_desired_altitude_m=5.0, pitch_margin_m_per_rad=0.0)
    r = dict(radiance_threshold=50.0, reaction_coefficient=1 / 17.5, min_desired_altitude_m=3.0, pitch_margin_m_per_rad=0.0)
    A, R, H = U.APPROACH, U.RETREAT, U.HELD
    cases = [
        (g, 70.0, 6.0, 7.0, R, False), (g, 35.0, 6.0, 6.0, A, False), (g, 0.0, 6.0, 5.0, A, False),
        (g, 0.0, 4.5, 4.0, H, True), (g, 40.0, 2.0, 4.0, H, False), (c, 95.0, 8.0, 9.0, R, False),
        (c, 11.0, 5.1, 5.0, H, True), (c, 11.0, 6.0, 5.8, A, False), (r, 15.0, 6.0, 4.0, A, False),
        (r, 15.0, 4.0, 3.0, H, True), (r, 67.5, 3.5, 4.5, R, False),
    ]
    for law, L, a, want, mode, conflict in cases:
        out = U.desired_altitude(law, L, a, 0.0)
        assert abs(out.desired_altitude_m - want) < 1e-12, (L, a, out)
        assert (out.mode, out.conflict) == (mode, conflict), (L, a)


def test_los_cross_track_sign_and_waypoint_switching():
    los = U.Los(20.0, 10.0, True, 0.1, 1.0, [(100.0, 0.0), (100.0, 100.0)], (0.0, 0.0))
    out = los.step((50.0, 5.0), (1.3, 0.0, 0.0))
    assert abs(out.cross_track_m - 5.0) < 1e-12 and abs(out.course_rad - math.atan(-5.0 / 20.0)) < 1e-12
    out = los.step((90.0, 0.0), (1.3, 0.0, 0.0))
    assert out.reached == [0] and out.active_index == 1 and abs(out.cross_track_m - 10.0) < 1e-12


def test_the_mpc_is_refused_with_a_named_field():
    s = load_scenario(REPO / "scenarios" / "thesis" / "uhi-mpc.toml")
    with pytest.raises(U.ControllerError, match="controller.vertical.pitch_controller"):
        U.UhiController.from_scenario(s)


def test_non_finite_inputs_are_named():
    ctl = U.UhiController.from_scenario(load_scenario(REPO / "scenarios" / "thesis" / "uhi-general.toml"))
    est = codec.TYPES["StateEstimate"](0.0, (0.0, 0.0, math.nan, 0.0, 0.0, 0.0), (1.3, 0, 0, 0, 0, 0), [], None, None, False)
    frame = codec.TYPES["SensorFrame"](0.0, [], None, None, None, None, None, None, None)
    with pytest.raises(U.ControllerError, match=r"controller tick 0: non-finite estimate.eta\[2\] \(D\) = NaN"):
        ctl.step_samples(0, est, frame, None)


def test_the_fast_input_check_agrees_with_the_named_checks():
    """The check's fast path (a finite sum passes) never hides a bad value: opposite
    infinities that sum to NaN are still named, and finite values whose sum overflows pass."""
    ctl = U.UhiController.from_scenario(load_scenario(REPO / "scenarios" / "thesis" / "uhi-general.toml"))
    est = lambda eta: codec.TYPES["StateEstimate"](0.0, eta, (1.3, 0, 0, 0, 0, 0), [], None, None, False)
    cmd = U.MissionCommand()
    with pytest.raises(U.ControllerError, match=r"non-finite estimate.eta\[0\] \(N\) = inf"):
        ctl.core._check(0, est((math.inf, -math.inf, 0, 0, 0, 0)), None, None, None, cmd)
    ctl.core._check(0, est((1e308, 1e308, 0, 0, 0, 0)), None, None, None, cmd)
    with pytest.raises(U.ControllerError, match=r"look_ahead.distance_m: 0.0 m: expected > 0 m"):
        ctl.core._check(0, est((0, 0, 0, 0, 0, 0)), None, None, (0.0, 1.0), cmd)
