"""Live mission metrics of a running floe session, printed as the run goes (a read-only
observer: the run neither waits for it nor notices it).

Start a run on a known session and endpoint, then the observer beside it::

    cargo run --release -- run scenarios/thesis/uhi-general.toml \\
        --session demo --listen tcp/127.0.0.1:7447 &
    python python/examples/live_metrics.py --session demo --connect tcp/127.0.0.1:7447 \\
        --scenario scenarios/thesis/uhi-general.toml

Every ``--every-s`` seconds of sim time it prints one line: sim time, ticks per second of wall
time, mission phase, waypoints reached, true altitude below the ice (now, minimum, mean),
radiance and the share of survey samples with L ≥ L_min (thesis section 3.3), collisions,
propulsion energy and the horizontal drift of the estimate from the truth. At the end it prints
the same summary as ``floe run`` (computed the same way as ``services/floe/src/run.rs``, over
the ticks this observer saw).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field

from floe.bus import BusOptions
from floe.observer import Observer
from floe.scenario import load_scenario


@dataclass
class MissionMetrics:
    """The mission metrics of ``floe run``'s report, accumulated tick by tick."""

    l_min: float
    ticks_seen: int = 0
    last_tick: int = -1
    t_s: float = 0.0
    phase: str = ""
    abort_reason: str = ""
    waypoints_reached: list[int] = field(default_factory=list)
    collisions: int = 0
    altitude_m: float = math.nan
    min_altitude_m: float = math.inf
    _alt_sum: float = 0.0
    _alt_n: int = 0
    radiance: float = math.nan
    _rad_ok: int = 0
    _rad_n: int = 0
    energy_j: float = 0.0
    drift_m: float = 0.0
    max_drift_m: float = 0.0

    @property
    def mean_altitude_m(self) -> float:
        return self._alt_sum / self._alt_n if self._alt_n else math.nan

    @property
    def radiance_ok_share(self) -> float:
        return self._rad_ok / self._rad_n if self._rad_n else math.nan

    def absorb(self, tick) -> None:
        truth = tick["plant/truth"]
        frame = tick["sensors/measurements"]
        est = tick["estimator/estimate"]
        cmd = tick["controller/command"]
        mission = tick["supervisor/mission"]
        self.ticks_seen += 1
        self.last_tick = tick.tick
        self.t_s = truth.t_s
        self.phase = mission.phase.wire_name
        self.abort_reason = mission.abort_reason.wire_name
        for ev in cmd.events:
            if ev.kind == "waypoint_reached":
                for v in ev.values:
                    if v.name == "waypoint":
                        self.waypoints_reached.append(int(v.value))
        self.collisions += len(truth.collisions)
        self.altitude_m = truth.altitude_m
        if math.isfinite(truth.altitude_m) and truth.ice_draft_m > 0.0:
            self.min_altitude_m = min(self.min_altitude_m, truth.altitude_m)
            self._alt_sum += truth.altitude_m
            self._alt_n += 1
        if frame.uhi is not None:
            self.radiance = frame.uhi.radiance
            if self.phase == "Survey":
                self._rad_n += 1
                self._rad_ok += frame.uhi.radiance >= self.l_min
        self.energy_j = truth.energy_total_j
        self.drift_m = math.sqrt((est.eta[0] - truth.eta[0]) ** 2 + (est.eta[1] - truth.eta[1]) ** 2)
        self.max_drift_m = max(self.max_drift_m, self.drift_m)


def line(m: MissionMetrics, waypoints_total: int, ticks_per_s: float) -> str:
    return (
        f"t {m.t_s:7.1f} s  {ticks_per_s:6.0f} ticks/s  {m.phase:9s} "
        f"wp {len(m.waypoints_reached):2d}/{waypoints_total}  "
        f"alt {m.altitude_m:6.2f} m (min {m.min_altitude_m:5.2f}, mean {m.mean_altitude_m:5.2f})  "
        f"L {m.radiance:6.1f} (≥ L_min {100 * m.radiance_ok_share:3.0f} %)  "
        f"collisions {m.collisions}  energy {m.energy_j / 3600:.3f} Wh  drift {m.drift_m:5.2f} m"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--session", required=True)
    p.add_argument("--connect", action="append", default=[], help="Zenoh endpoint (the run's --listen)")
    p.add_argument("--zenoh-config", default=None)
    p.add_argument("--scenario", required=True, help="the scenario being run (for L_min and the route)")
    p.add_argument("--every-s", type=float, default=50.0, help="print a line every this many sim seconds")
    p.add_argument("--wait-s", type=float, default=30.0, help="how long to wait for the run to start")
    a = p.parse_args(argv)
    s = load_scenario(a.scenario)
    l_min = s.section("supervisor")["radiance"]["l_min_w_m2_sr_nm"]
    waypoints_total = len(s.section("controller")["los"]["waypoints_ne_m"])
    opts = BusOptions(session=a.session, connect=a.connect, zenoh_config=a.zenoh_config, join_timeout_s=a.wait_s,
                      connect_retry_ms=50)
    m = MissionMetrics(l_min=l_min)
    with Observer(opts) as obs:
        if not obs.wait_for_clock():
            print(f"live_metrics: no clock on session `{a.session}` within {a.wait_s:.0f} s", file=sys.stderr)
            return 1
        t0 = time.monotonic()
        first = None
        next_print = 0.0
        for tick in obs.ticks():
            m.absorb(tick)
            if first is None:
                first = tick.tick
            if m.t_s >= next_print:
                rate = (tick.tick - first + 1) / max(time.monotonic() - t0, 1e-9)
                print(line(m, waypoints_total, rate), flush=True)
                next_print = (math.floor(m.t_s / a.every_s) + 1) * a.every_s
        wall = time.monotonic() - t0
        print(f"end       {obs.end}")
        print(f"seen      ticks {first}…{m.last_tick} ({m.ticks_seen} ticks, {obs.missed_ticks} missed), "
              f"{m.ticks_seen / max(wall, 1e-9):.0f} ticks/s")
        print(f"mission   {m.t_s:.0f} s sim, phase {m.phase} ({m.abort_reason}), "
              f"{len(m.waypoints_reached)} / {waypoints_total} waypoints, {m.collisions} collisions")
        print(f"altitude  min {m.min_altitude_m:.2f} m, mean {m.mean_altitude_m:.2f} m; "
              f"radiance ≥ L_min {100 * m.radiance_ok_share:.0f} % of survey; "
              f"energy {m.energy_j / 3600:.4f} Wh; drift {m.drift_m:.2f} m (max {m.max_drift_m:.2f} m)")
        print(f"final     tick {m.last_tick} energy_j {m.energy_j!r} drift_m {m.drift_m!r} "
              f"waypoints {','.join(map(str, m.waypoints_reached))}", flush=True)
        return 0 if obs.end and obs.end.startswith("finished") else 1


if __name__ == "__main__":
    sys.exit(main())
