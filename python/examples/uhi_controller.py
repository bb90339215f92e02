"""The REMUS 100 controller of the thesis in Python: LOS guidance, PID autopilots and the UHI
altitude law, as a floe participant that replaces the Rust controller.

Thesis: "Navigation techniques for underwater vehicles in polar regions" (NTNU 2020),
section 2.6 (autopilots, eq. 2.40–2.44, Table C.1; LOS guidance, eq. 2.45–2.47, Table C.2) and
section 3.3 (the UHI altitude law, eq. 3.10, Tables 4.1/4.2). This is a line-by-line port of the
Rust core ``services/controller`` (its module docs give the exact discrete updates) and of its
bus shell ``services/controller/src/shell.rs``, so that, fed the same inputs, it produces the
same commands (a test checks 1e-9 on a recorded run; the floating-point operations are the same,
in the same order, through the same C math library, so in practice they are bit-identical).
The altitude MPC of section 3.4 is not ported: a scenario with
``controller.vertical.pitch_controller = "mpc"`` is refused at start.

Inputs per tick (roster order of ``services/floe/src/services.rs``): ``[0]`` estimator/estimate
(StateEstimate), ``[1]`` sensors/measurements (SensorFrame: the UHI sample), ``[2]``
supervisor/mission (MissionStatus of tick k−1, the delayed edge). Output: ``command``
(ControlOutput) — ξ = [n rev/s, δ_s rad, δ_r rad] (eq. 2.39), applied by the plant at tick k+1,
with its references, the UHI-law mode and events.

Run it in the loop (``scenarios/python/uhi-general-python.toml`` names it as the controller's
command; ``floe run`` appends ``--name --scenario --session …``)::

    cargo run --release -- run scenarios/python/uhi-general-python.toml
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import Any

from floe import types as T
from floe.participant import serve
from floe.scenario import Scenario

PI = math.pi
TWO_PI = 2.0 * math.pi


class ControllerError(ValueError):
    """A fatal controller error: a bad configuration or a non-finite input (``ControllerError``)."""


def wrap_pi(x: float) -> float:
    """Wraps an angle to (−π, π] [rad]: r = x mod 2π in [0, 2π) (``rem_euclid``), then r − 2π
    if r > π (``floe_controller::wrap_pi``)."""
    r = math.fmod(x, TWO_PI)
    if r < 0.0:
        r = r + TWO_PI
    return r - TWO_PI if r > PI else r


def _clamp(x: float, lo: float, hi: float) -> float:
    """``f64::clamp``: NaN passes through."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


def _fmt(x: float) -> str:
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _finite(what: str, v: float, tick: int) -> None:
    if not math.isfinite(v):
        raise ControllerError(f"controller tick {tick}: non-finite {what} = {_fmt(v)}")


# ------------------------------------------------------------------------------------------
# The discrete PID element (services/controller/src/pid.rs).


@dataclass
class PidOutput:
    value: float
    raw: float
    saturated: bool


class Pid:
    """u_raw = kp·e_k + ki·I_k + kd·ṙ_k; u_k = clamp(u_raw); I_{k+1} = I_k + e_k·dt unless
    integrating further into saturation (conditional integration); then, if ki > 0, I clamped to
    [u_min/ki, u_max/ki]."""

    def __init__(self, kp: float, ki: float, kd: float, u_min: float, u_max: float):
        self.kp, self.ki, self.kd, self.u_min, self.u_max = kp, ki, kd, u_min, u_max
        self.integral = 0.0

    def preload(self, output: float, error: float, rate: float) -> None:
        """Bumpless transfer: the next update for (error, rate) returns `output`."""
        if self.ki > 0.0:
            i = (output - self.kp * error - self.kd * rate) / self.ki
            self.integral = _clamp(i, self.u_min / self.ki, self.u_max / self.ki)

    def update(self, error: float, rate: float, dt_s: float) -> PidOutput:
        raw = self.kp * error + self.ki * self.integral + self.kd * rate
        value = _clamp(raw, self.u_min, self.u_max)
        winding_up = (raw > self.u_max and self.ki * error > 0.0) or (
            raw < self.u_min and self.ki * error < 0.0
        )
        if not winding_up:
            self.integral += error * dt_s
        if self.ki > 0.0:
            self.integral = _clamp(self.integral, self.u_min / self.ki, self.u_max / self.ki)
        return PidOutput(value, raw, raw > self.u_max or raw < self.u_min)


# ------------------------------------------------------------------------------------------
# Autopilots, eq. 2.40–2.44 with the sign conventions of services/controller/src/autopilot.rs.


class SpeedAutopilot:
    """Eq. 2.40 with the sign corrected: n = k_p(U_d−U) + k_i∫(U_d−U)dt − k_d·dU/dt, evaluated in
    rpm (Table C.1's 300/100/1 are rpm gains) and divided by 60; dU/dt is the backward
    difference (0 at the first tick), U = |[u, v, w]|. The integrator is preloaded so the first
    command at U = U_d is the initial shaft speed."""

    def __init__(self, cfg: "ControllerConfig", initial_shaft_rev_s: float):
        s, lim = cfg.speed, cfg.actuators
        self.pid = Pid(
            s["kp_rpm_per_mps"],
            s["ki_rpm_per_m"],
            s["kd_rpm_per_mps2"],
            lim["shaft_min_rev_s"] * 60.0,
            lim["shaft_max_rev_s"] * 60.0,
        )
        self.pid.preload(initial_shaft_rev_s * 60.0, 0.0, 0.0)
        self.prev_speed_mps: float | None = None
        self.desired_speed_mps = s["desired_speed_mps"]

    def step(self, speed_mps: float, dt_s: float) -> tuple[float, PidOutput]:
        du = 0.0 if self.prev_speed_mps is None else (speed_mps - self.prev_speed_mps) / dt_s
        self.prev_speed_mps = speed_mps
        out = self.pid.update(self.desired_speed_mps - speed_mps, -du, dt_s)
        return out.value / 60.0, out


class HeadingAutopilot:
    """Eq. 2.41: δ_r = k_p(ψ−ψ_d) + k_i∫(ψ−ψ_d)dt + k_d·r, the error wrapped to (−π, π]."""

    def __init__(self, cfg: "ControllerConfig"):
        g, f = cfg.heading, cfg.actuators["fin_limit_rad"]
        self.pid = Pid(g["kp"], g["ki"], g["kd"], -f, f)

    def step(self, psi: float, psi_d: float, r: float, dt_s: float) -> PidOutput:
        return self.pid.update(wrap_pi(psi - psi_d), r, dt_s)


class PitchAutopilot:
    """Eq. 2.43: δ_s = k_p(θ−θ_d) + k_i∫(θ−θ_d)dt + k_d·q."""

    def __init__(self, cfg: "ControllerConfig"):
        g, f = cfg.pitch, cfg.actuators["fin_limit_rad"]
        self.pid = Pid(g["kp"], g["ki"], g["kd"], -f, f)

    def step(self, theta: float, theta_d: float, q: float, dt_s: float) -> PidOutput:
        return self.pid.update(theta - theta_d, q, dt_s)


class VerticalAutopilot:
    """Eq. 2.42 (altitude) and 2.44 (depth): θ_d = k_p(a−a_d) + k_i∫(a−a_d)dt, saturated to
    ±pitch_ref_limit_rad."""

    def __init__(self, cfg: "ControllerConfig"):
        g, lim = cfg.altitude, cfg.vertical["pitch_ref_limit_rad"]
        self.pid = Pid(g["kp"], g["ki"], 0.0, -lim, lim)

    def step(self, value_m: float, desired_m: float, dt_s: float) -> PidOutput:
        return self.pid.update(value_m - desired_m, 0.0, dt_s)


# ------------------------------------------------------------------------------------------
# LOS guidance, eq. 2.45–2.47 (services/controller/src/los.rs).


@dataclass
class LosOutput:
    course_rad: float
    heading_rad: float
    crab_rad: float
    cross_track_m: float
    look_ahead_ne_m: tuple[float, float]
    active_index: int
    reached: list[int]
    complete: bool


class Los:
    """χ_p = atan2(ΔE, ΔN); e = −(N−N_{k−1}) sin χ_p + (E−E_{k−1}) cos χ_p; χ_d = χ_p + atan(−e/Δ);
    β = asin(v/U) (optionally low-passed, β_f ← β_f + α(β − β_f)); ψ_d = χ_d − β. A waypoint is
    reached within R_acc of the estimated position; after the last one the last segment is
    followed on."""

    def __init__(self, look_ahead_m, acceptance_radius_m, crab_compensation, crab_min_speed_mps,
                 crab_alpha, route, start_ne_m):
        self.look_ahead_m = look_ahead_m
        self.acceptance_radius_m = acceptance_radius_m
        self.crab_compensation = crab_compensation
        self.crab_min_speed_mps = crab_min_speed_mps
        self.crab_alpha = crab_alpha
        self.crab_filtered: float | None = None
        self.route = [tuple(w) for w in route]
        self.start = tuple(start_ne_m)
        self.frm = tuple(start_ne_m)
        self.active = 0

    def _segment(self):
        n = len(self.route)
        if self.active < n:
            return self.frm, self.route[self.active]
        if n >= 2:
            return self.route[n - 2], self.route[n - 1]
        return self.frm, self.route[n - 1]

    def step(self, pos, v_body) -> LosOutput:
        reached = []
        while self.active < len(self.route):
            wp = self.route[self.active]
            d = math.hypot(pos[0] - wp[0], pos[1] - wp[1])
            if d <= self.acceptance_radius_m:
                reached.append(self.active)
                self.frm = wp
                self.active += 1
            else:
                break
        complete = self.active >= len(self.route)
        a, b = self._segment()
        dn, de = b[0] - a[0], b[1] - a[1]
        if math.hypot(dn, de) > 1e-6:
            chi_p = math.atan2(de, dn)
            s, c = math.sin(chi_p), math.cos(chi_p)
            rn = pos[0] - a[0]
            re_ = pos[1] - a[1]
            e = -rn * s + re_ * c
            along = rn * c + re_ * s
            proj = (a[0] + along * c, a[1] + along * s)
        else:  # degenerate segment: steer straight at its end point
            chi_p = math.atan2(b[1] - pos[1], b[0] - pos[0])
            e = 0.0
            proj = (pos[0], pos[1])
        course = wrap_pi(chi_p + math.atan(-e / self.look_ahead_m))
        u_total = math.sqrt(v_body[0] * v_body[0] + v_body[1] * v_body[1] + v_body[2] * v_body[2])
        if self.crab_compensation and u_total >= self.crab_min_speed_mps:
            crab_raw = math.asin(_clamp(v_body[1] / u_total, -1.0, 1.0))
        else:
            crab_raw = 0.0
        if self.crab_filtered is None:
            self.crab_filtered = crab_raw
        else:
            self.crab_filtered += self.crab_alpha * (crab_raw - self.crab_filtered)
        crab = self.crab_filtered
        s, c = math.sin(chi_p), math.cos(chi_p)
        return LosOutput(
            course_rad=course,
            heading_rad=wrap_pi(course - crab),
            crab_rad=crab,
            cross_track_m=e,
            look_ahead_ne_m=(proj[0] + self.look_ahead_m * c, proj[1] + self.look_ahead_m * s),
            active_index=self.active,
            reached=reached,
            complete=complete,
        )


# ------------------------------------------------------------------------------------------
# The UHI altitude law, eq. 3.10 (services/controller/src/uhi_law.rs).

APPROACH, RETREAT, HELD = "Approach", "Retreat", "HeldAtMinimum"


@dataclass
class UhiLawOutput:
    desired_altitude_m: float
    unsaturated_altitude_m: float
    min_altitude_m: float
    mode: str
    conflict: bool


def min_altitude(law: dict, pitch_rad: float) -> float:
    """a_min,eff = a_des^min + k_θ·max(0, θ) [m] (k_θ = 0 is the thesis)."""
    return law["min_desired_altitude_m"] + law["pitch_margin_m_per_rad"] * max(pitch_rad, 0.0)


def desired_altitude(law: dict, radiance: float, altitude_m: float, pitch_rad: float) -> UhiLawOutput:
    """Eq. 3.10: a_d = â + |L − L_min|·r if L > L_min (retreat), â − |L − L_min|·r otherwise
    (approach); saturated below at a_min,eff (held at minimum). A conflict is L ≤ L_min while
    held at the minimum."""
    delta = abs(radiance - law["radiance_threshold"]) * law["reaction_coefficient"]
    retreat = radiance > law["radiance_threshold"]
    raw = altitude_m + delta if retreat else altitude_m - delta
    lo = min_altitude(law, pitch_rad)
    held = raw < lo
    mode = HELD if held else (RETREAT if retreat else APPROACH)
    return UhiLawOutput(lo if held else raw, raw, lo, mode, held and not retreat)


@dataclass
class LowRadianceInterval:
    start_tick: int
    end_tick: int
    start_t_s: float
    end_t_s: float
    start_ne_m: tuple[float, float]
    end_ne_m: tuple[float, float]
    min_radiance: float
    samples: int


class LowRadianceTracker:
    """Maximal runs of UHI samples with L < L_min, reported when they close (section 3.3: "a log
    is kept for the user")."""

    def __init__(self) -> None:
        self.open: LowRadianceInterval | None = None

    def update(self, tick, dt_s, radiance, threshold, pos) -> LowRadianceInterval | None:
        if radiance < threshold:
            if self.open is not None:
                self.open.min_radiance = min(self.open.min_radiance, radiance)
                self.open.samples += 1
            else:
                t = tick * dt_s
                self.open = LowRadianceInterval(tick, tick, t, t, pos, pos, radiance, 1)
            return None
        iv, self.open = self.open, None
        if iv is not None:
            iv.end_tick = tick
            iv.end_t_s = tick * dt_s
            iv.end_ne_m = pos
        return iv


# ------------------------------------------------------------------------------------------
# The controller (services/controller/src/controller.rs), PID pitch reference.

DESCENT, SURVEY, RETURN, ABORT = "Descent", "Survey", "Return", "Abort"
ALTITUDE, DEPTH = "altitude", "depth"


@dataclass
class ControllerConfig:
    """``[controller]`` of a scenario, as the Rust ``ControllerConfig`` (sections kept as dicts
    with the Rust field names)."""

    dt_s: float
    speed: dict
    heading: dict
    pitch: dict
    altitude: dict
    actuators: dict
    los: dict
    vertical: dict
    uhi_law: dict

    @classmethod
    def from_scenario(cls, controller: dict) -> "ControllerConfig":
        v = controller["vertical"]
        if v["pitch_controller"] != "pid":
            raise ControllerError(
                f"controller.vertical.pitch_controller = {v['pitch_controller']!r}: the Python "
                "controller ports the PID pitch reference (eq. 2.42) only, not the MPC of section 3.4"
            )
        if v["altitude_source"] not in ("uhi", "depth", "fixed_altitude"):
            raise ControllerError(
                f"controller.vertical.altitude_source = {v['altitude_source']!r}: expected uhi, depth "
                "or fixed_altitude"
            )
        if not controller["los"]["waypoints_ne_m"]:
            raise ControllerError("controller.los.waypoints_ne_m = []: expected at least one waypoint")
        return cls(**{k: controller[k] for k in cls.__dataclass_fields__})


@dataclass
class MissionCommand:
    phase: str = SURVEY
    target_depth_m: float | None = None
    return_waypoints_ne_m: list = field(default_factory=list)


@dataclass
class Initial:
    """Initial conditions (``ControllerInitial``)."""

    start_ne_m: tuple[float, float]
    depth_m: float
    shaft_rev_s: float
    pitch_rad: float


def _crab_alpha(cfg: ControllerConfig) -> float:
    """α = 1 − exp(−Δt/τ) of the crab-angle low-pass, 1 when τ = 0 (unfiltered)."""
    tau = cfg.los["crab_filter_s"]
    return 1.0 - math.exp(-cfg.dt_s / tau) if tau > 0.0 else 1.0


class Controller:
    """One step: phase bookkeeping, LOS guidance → ψ_d, speed and heading autopilots, altitude
    information (draft t, estimate â), the UHI law on each UHI sample, the vertical target of the
    phase, the altitude/depth PI → θ_d, the pitch autopilot → δ_s."""

    def __init__(self, cfg: ControllerConfig, initial: Initial):
        for what, v in [
            ("initial.start_ne_m[0]", initial.start_ne_m[0]),
            ("initial.start_ne_m[1]", initial.start_ne_m[1]),
            ("initial.depth_m", initial.depth_m),
            ("initial.shaft_rev_s", initial.shaft_rev_s),
            ("initial.pitch_rad", initial.pitch_rad),
        ]:
            _finite(what, v, 0)
        self.cfg = cfg
        los = cfg.los
        self.survey_los = Los(los["look_ahead_m"], los["acceptance_radius_m"], los["crab_compensation"],
                              los["crab_min_speed_mps"], _crab_alpha(cfg), los["waypoints_ne_m"],
                              initial.start_ne_m)
        self.return_los: Los | None = None
        self.hold_heading_rad: float | None = None
        self.speed = SpeedAutopilot(cfg, initial.shaft_rev_s)
        self.heading = HeadingAutopilot(cfg)
        self.vertical = VerticalAutopilot(cfg)
        self.pitch = PitchAutopilot(cfg)
        self.phase: str | None = None
        self.initial_depth_m = initial.depth_m
        self.abort_depth_m: float | None = None
        self.draft_m: float | None = None
        self.desired_altitude_m: float | None = None
        self.uhi_mode: str | None = None
        self.uhi_conflict = False
        self.low_radiance = LowRadianceTracker()
        self.theta_d_rad = initial.pitch_rad
        self.last_tick: int | None = None

    def _check(self, tick: int, est: Any, uhi: Any, draft: float | None, look_ahead: Any,
               cmd: MissionCommand) -> None:
        """The controller core's input checks (``ControllerError``, naming the first bad value).
        The sum of finite values is finite unless it overflows, so a finite sum of every checked
        value passes at once; otherwise the named checks run, in order, and find the culprit
        (or pass, after an overflow of finite values)."""
        total = est.t_s + sum(est.eta[:6]) + sum(est.nu[:6])
        if uhi is not None:
            total += uhi[0] + uhi[1]
        if draft is not None:
            total += draft
        if look_ahead is not None:
            total += look_ahead[0] + look_ahead[1]
        if cmd.target_depth_m is not None:
            total += cmd.target_depth_m
        for wp in cmd.return_waypoints_ne_m:
            total += wp[0] + wp[1]
        if math.isfinite(total) and (look_ahead is None or look_ahead[0] > 0.0):
            return
        self._check_named(tick, est, uhi, draft, look_ahead, cmd)

    def _check_named(self, tick: int, est: Any, uhi: Any, draft: float | None, look_ahead: Any,
                     cmd: MissionCommand) -> None:
        _finite("estimate.t_s", est.t_s, tick)
        eta_names = ["eta[0] (N)", "eta[1] (E)", "eta[2] (D)", "eta[3] (phi)", "eta[4] (theta)", "eta[5] (psi)"]
        nu_names = ["nu[0] (u)", "nu[1] (v)", "nu[2] (w)", "nu[3] (p)", "nu[4] (q)", "nu[5] (r)"]
        for k in range(6):
            _finite(f"estimate.{eta_names[k]}", est.eta[k], tick)
            _finite(f"estimate.{nu_names[k]}", est.nu[k], tick)
        if uhi is not None:
            _finite("uhi.radiance", uhi[0], tick)
            _finite("uhi.altitude_m", uhi[1], tick)
        if draft is not None:
            _finite("ice_draft_m", draft, tick)
        if look_ahead is not None:
            _finite("look_ahead.distance_m", look_ahead[0], tick)
            _finite("look_ahead.draft_m", look_ahead[1], tick)
            if look_ahead[0] <= 0.0:
                raise ControllerError(
                    f"controller tick {tick}: invalid input look_ahead.distance_m: "
                    f"{_fmt(look_ahead[0])} m: expected > 0 m"
                )
        if cmd.target_depth_m is not None:
            _finite("command.target_depth_m", cmd.target_depth_m, tick)
        for k, wp in enumerate(cmd.return_waypoints_ne_m):
            _finite(f"command.return_waypoints_ne_m[{k}][0]", wp[0], tick)
            _finite(f"command.return_waypoints_ne_m[{k}][1]", wp[1], tick)

    def step(self, tick: int, est: Any, uhi: tuple[float, float] | None, ice_draft_m: float | None,
             look_ahead: tuple[float, float] | None, cmd: MissionCommand) -> dict:
        """One tick; `uhi` is (radiance, altitude_m) when a UHI sample arrived. Returns the
        outputs as a dict (the fields ``control_sample`` maps onto the bus)."""
        self._check(tick, est, uhi, ice_draft_m, look_ahead, cmd)
        if self.last_tick is not None and tick <= self.last_tick:
            raise ControllerError(
                f"controller tick {tick}: invalid input tick: {tick} after {self.last_tick}: ticks must increase"
            )
        self.last_tick = tick
        cfg = self.cfg
        dt = cfg.dt_s
        n_m, e_m, depth_m, _phi, theta, psi = est.eta
        u, v, w, _p, q, r = est.nu
        pos = (n_m, e_m)
        events: list[tuple] = []

        # Phase bookkeeping (the first tick sets the phase without an event).
        if self.phase != cmd.phase:
            if self.phase is not None:
                events.append(("phase", self.phase, cmd.phase))
            if cmd.phase == ABORT:
                self.abort_depth_m = depth_m
            self.phase = cmd.phase

        # 2. Guidance.
        route, los_out = self._guidance(cmd, pos, (u, v, w), psi)
        if los_out is not None:
            for index in los_out.reached:
                events.append(("waypoint", route, index, pos))
            course_d, heading_d = los_out.course_rad, los_out.heading_rad
            active, cross, la_pt = los_out.active_index, los_out.cross_track_m, los_out.look_ahead_ne_m
        else:
            h = self.hold_heading_rad if self.hold_heading_rad is not None else psi
            la = cfg.los["look_ahead_m"]
            course_d = heading_d = h
            active, cross, la_pt = 0, 0.0, (n_m + la * math.cos(h), e_m + la * math.sin(h))

        # 3. Speed and heading.
        speed = math.sqrt(u * u + v * v + w * w)
        shaft, _ = self.speed.step(speed, dt)
        rudder = self.heading.step(psi, heading_d, r, dt)

        # 4. Altitude information.
        if ice_draft_m is not None:
            self.draft_m = ice_draft_m
        elif uhi is not None:
            self.draft_m = depth_m - uhi[1]
        if uhi is not None:
            altitude_est = uhi[1]
        elif self.draft_m is not None:
            altitude_est = depth_m - self.draft_m
        else:
            altitude_est = None

        # 5. UHI law, eq. 3.10.
        if uhi is not None:
            law = desired_altitude(cfg.uhi_law, uhi[0], uhi[1], theta)
            if self.uhi_mode != law.mode:
                events.append(("mode", self.uhi_mode, law.mode))
            self.uhi_mode = law.mode
            self.uhi_conflict = law.conflict
            self.desired_altitude_m = law.desired_altitude_m
            iv = self.low_radiance.update(tick, dt, uhi[0], cfg.uhi_law["radiance_threshold"], pos)
            if iv is not None:
                events.append(("low_radiance", iv))

        # 6. Vertical target.
        target, target_value = self._vertical_target(cmd, altitude_est is not None)

        # 7. Desired pitch: the altitude/depth PI of eq. 2.42 / 2.44.
        if target == ALTITUDE:
            measured = altitude_est if altitude_est is not None else depth_m
        else:
            measured = depth_m
        self.theta_d_rad = self.vertical.step(measured, target_value, dt).value

        # 8. Pitch autopilot.
        stern = self.pitch.step(theta, self.theta_d_rad, q, dt)

        if target == ALTITUDE:
            alt_ref = target_value
            depth_ref = self.draft_m + target_value if self.draft_m is not None else None
        else:
            alt_ref, depth_ref = None, target_value
        out = {
            "tick": tick,
            "t_s": tick * dt,
            "command": (shaft, stern.value, rudder.value),
            "heading_rad": heading_d,
            "course_rad": course_d,
            "pitch_rad": self.theta_d_rad,
            "speed_mps": self.speed.desired_speed_mps,
            "altitude_m": alt_ref,
            "depth_m": depth_ref,
            "uhi_mode": self.uhi_mode,
            "uhi_conflict": self.uhi_conflict,
            "active_index": active,
            "cross_track_m": cross,
            "look_ahead_ne_m": la_pt,
            "events": events,
        }
        for what, val in [
            ("output actuator.shaft_rev_s", shaft),
            ("output actuator.delta_s_rad", stern.value),
            ("output actuator.delta_r_rad", rudder.value),
            ("output references.pitch_rad", self.theta_d_rad),
        ]:
            _finite(what, val, tick)
        return out

    def _guidance(self, cmd: MissionCommand, pos, v_body, psi):
        if cmd.phase in (DESCENT, SURVEY):
            self.hold_heading_rad = None
            return "Survey", self.survey_los.step(pos, v_body)
        if not cmd.return_waypoints_ne_m:
            self.return_los = None
            if self.hold_heading_rad is None:
                self.hold_heading_rad = wrap_pi(psi)
            return "HeadingHold", None
        self.hold_heading_rad = None
        route = [tuple(w) for w in cmd.return_waypoints_ne_m]
        if self.return_los is None or self.return_los.route != route:
            los = self.cfg.los
            self.return_los = Los(los["look_ahead_m"], los["acceptance_radius_m"], los["crab_compensation"],
                                  los["crab_min_speed_mps"], _crab_alpha(self.cfg), route, pos)
        return "Return", self.return_los.step(pos, v_body)

    def _vertical_target(self, cmd: MissionCommand, have_altitude: bool) -> tuple[str, float]:
        def survey() -> tuple[str, float]:
            src = self.cfg.vertical["altitude_source"]
            if src == "depth":
                return DEPTH, self.cfg.vertical["desired_depth_m"]
            if src == "uhi":
                if have_altitude and self.desired_altitude_m is not None:
                    return ALTITUDE, self.desired_altitude_m
                return DEPTH, self.initial_depth_m
            if have_altitude:
                return ALTITUDE, self.cfg.vertical["fixed_altitude_m"]
            return DEPTH, self.initial_depth_m

        if cmd.phase == SURVEY:
            return survey()
        if cmd.phase in (DESCENT, RETURN):
            return (DEPTH, cmd.target_depth_m) if cmd.target_depth_m is not None else survey()
        for z in (cmd.target_depth_m, self.abort_depth_m):
            if z is not None:
                return DEPTH, z
        return DEPTH, self.initial_depth_m


# ------------------------------------------------------------------------------------------
# The bus shell (services/controller/src/shell.rs).

_PHASES = {"Descent": DESCENT, "Survey": SURVEY, "Completed": SURVEY, "Return": RETURN, "Abort": ABORT}


def mission_command(m: Any) -> MissionCommand:
    """The supervisor's mission status as the controller's command (Completed → Survey; a NaN
    target depth → none)."""
    z = m.target_depth_m
    return MissionCommand(
        phase=_PHASES[m.phase.wire_name],
        target_depth_m=z if math.isfinite(z) else None,
        return_waypoints_ne_m=list(m.return_waypoints_ne_m),
    )


def _event(t_s, kind, severity, message, values):
    return T.EventRecord(t_s, kind, severity, message, None, [T.NamedValue(n, v) for n, v in values])


def _opt_mode(mode: str | None) -> str:
    return "None" if mode is None else f"Some({mode})"


def control_sample(o: dict) -> Any:
    """The core's outputs as the bus sample (``control_sample`` in the shell)."""
    t_s = o["t_s"]
    info, warn = T.Severity.Info, T.Severity.Warning
    events = []
    for e in o["events"]:
        if e[0] == "waypoint":
            _, route, index, pos = e
            events.append(_event(t_s, "waypoint_reached", info,
                                 f"{route} waypoint {index + 1} reached (estimated position)",
                                 [("waypoint", float(index)), ("north_m", pos[0]), ("east_m", pos[1])]))
        elif e[0] == "mode":
            events.append(_event(t_s, "mode_change", info, f"UHI law mode {_opt_mode(e[1])} → {e[2]}", []))
        elif e[0] == "low_radiance":
            i = e[1]
            events.append(_event(
                t_s, "low_radiance", warn,
                f"radiance below L_min from {i.start_t_s:.2f} s to {i.end_t_s:.2f} s (min {i.min_radiance:.1f})",
                [("start_s", i.start_t_s), ("end_s", i.end_t_s), ("min_radiance", i.min_radiance),
                 ("start_north_m", i.start_ne_m[0]), ("start_east_m", i.start_ne_m[1]),
                 ("end_north_m", i.end_ne_m[0]), ("end_east_m", i.end_ne_m[1])]))
        elif e[0] == "phase":
            events.append(_event(t_s, "controller_phase", info, f"controller phase {e[1]} → {e[2]}", []))
    mode = o["uhi_mode"]
    return T.ControlOutput(
        t_s=t_s,
        command=o["command"],
        desired_heading_rad=o["heading_rad"],
        desired_pitch_rad=o["pitch_rad"],
        desired_altitude_m=o["altitude_m"] if o["altitude_m"] is not None else math.nan,
        desired_depth_m=o["depth_m"] if o["depth_m"] is not None else math.nan,
        desired_speed_mps=o["speed_mps"],
        mode=T.AltitudeMode.DepthHold if mode is None else T.AltitudeMode.from_wire(mode),
        active_waypoint=o["active_index"],
        cross_track_m=o["cross_track_m"],
        lookahead_point_ne_m=o["look_ahead_ne_m"],
        altitude_conflict=o["uhi_conflict"],
        mpc=None,
        events=events,
    )


def steady_shaft_speed_rev_s(vehicle: dict, u_mps: float) -> float:
    """Shaft speed [rev/s] holding surge speed u in straight, level running: the surge balance
    K_T ρ D⁴ n|n| = D₁₁|u|u of eq. 2.33 ⇒ n = u √(D₁₁ / (K_T ρ D⁴))
    (``floe_plant::manoeuvre::steady_shaft_speed_rev_s``; D⁴ as (D·D)·(D·D), as Rust's powi)."""
    p = vehicle["propeller"]
    d2 = p["d_prop_m"] * p["d_prop_m"]
    thrust_coeff = p["k_t"] * vehicle["rho_kg_m3"] * (d2 * d2)
    return u_mps * math.sqrt(vehicle["damping"]["d11"] / thrust_coeff)


class UhiController:
    """The controller as a lockstep step function: decodes the estimate, the UHI and look-ahead
    samples of tick k and the mission command of tick k−1, steps the core, returns the command."""

    def __init__(self, cfg: ControllerConfig, initial: Initial, lookahead_distance_m: float):
        self.core = Controller(cfg, initial)
        self.lookahead_distance_m = lookahead_distance_m
        self.mission = MissionCommand()

    @classmethod
    def from_scenario(cls, s: Scenario) -> "UhiController":
        """Built as ``services/floe/src/services.rs`` builds the Rust controller: the initial
        state from ``[mission]`` (pitch 0, the steady shaft speed of the start speed)."""
        m = s.section("mission")
        initial = Initial(
            start_ne_m=(m["start_ned_m"][0], m["start_ned_m"][1]),
            depth_m=m["start_ned_m"][2],
            shaft_rev_s=steady_shaft_speed_rev_s(s.section("plant")["vehicle"], m["start_speed_mps"]),
            pitch_rad=0.0,
        )
        cfg = ControllerConfig.from_scenario(s.section("controller"))
        return cls(cfg, initial, s.section("sensors")["lookahead"]["distance_m"])

    def step_samples(self, tick: int, estimate: Any, frame: Any, mission: Any | None) -> Any:
        if mission is not None:
            self.mission = mission_command(mission)
        uhi = (frame.uhi.radiance, frame.uhi.altitude_m) if frame.uhi is not None else None
        draft = estimate.eta[2] - frame.uhi.altitude_m if frame.uhi is not None else None
        la = frame.lookahead_draft
        look_ahead = (self.lookahead_distance_m, la.value) if la is not None else None
        out = self.core.step(tick, estimate, uhi, draft, look_ahead, self.mission)
        return control_sample(out)

    def __call__(self, tick: int, sim_time_ns: int, inputs: Any) -> dict:
        estimate = inputs.require(0)
        frame = inputs.require(1)
        mission = inputs.get(2)
        return {"command": self.step_samples(tick, estimate, frame, mission)}


def main(argv: list[str] | None = None) -> int:
    return serve(lambda scenario, args: UhiController.from_scenario(scenario), argv, factory=True,
                 description=__doc__.splitlines()[0])


if __name__ == "__main__":
    sys.exit(main())
