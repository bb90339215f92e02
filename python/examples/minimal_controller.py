"""A minimal floe participant: a controller that holds a constant shaft speed with the fins
centred, in place of the Rust controller."""

import math

from floe import types as T
from floe.participant import serve


def step(tick, sim_time_ns, inputs):
    # Inputs in roster order: estimator/estimate, sensors/measurements, supervisor/mission.
    estimate = inputs.require(0)  # a floe.types.StateEstimate
    north, east = estimate.eta[0], estimate.eta[1]
    command = T.ControlOutput(
        t_s=sim_time_ns * 1e-9,
        command=(1.6, 0.0, 0.0),  # shaft 1.6 rev/s, stern fin 0 rad, rudder 0 rad
        desired_heading_rad=estimate.eta[5],
        desired_pitch_rad=0.0,
        desired_altitude_m=math.nan,
        desired_depth_m=math.nan,
        desired_speed_mps=1.3,
        mode=T.AltitudeMode.DepthHold,
        active_waypoint=0,
        cross_track_m=0.0,
        lookahead_point_ne_m=(north, east),
        altitude_conflict=False,
        mpc=None,
        events=[],
    )
    return {"command": command}


if __name__ == "__main__":
    raise SystemExit(serve(step))
