"""The Python controller with a fault injected at one tick, for the failure tests:
``--fault raise@K`` raises inside the step, ``hang@K`` never returns from it, ``garbage@K``
publishes bytes that are not an envelope on the controller's key before the real command,
``large@K`` returns a command carrying an 80 kB event message, more than a mesh link carries.
Started by ``floe run`` like any participant command (the standard arguments follow)."""

from __future__ import annotations

import argparse
import struct
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))

from uhi_controller import UhiController  # noqa: E402

from floe import codec  # noqa: E402
from floe import types as T  # noqa: E402
from floe.bus import options_from_args, participant_arguments  # noqa: E402
from floe.errors import BusError  # noqa: E402
from floe.participant import Participant  # noqa: E402
from floe.scenario import load_scenario  # noqa: E402


def main() -> int:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--fault", required=True, help="raise@TICK, hang@TICK, garbage@TICK or large@TICK")
    f, rest = pre.parse_known_args()
    mode, _, at = f.fault.partition("@")
    fault_tick = int(at)
    args = participant_arguments().parse_args(rest)
    scenario = load_scenario(args.scenario)
    controller = UhiController.from_scenario(scenario)
    p = Participant(args.name, options_from_args(args), scenario.dt_ns)

    def step(tick, sim_time_ns, inputs):
        if tick == fault_tick:
            if mode == "raise":
                raise RuntimeError(f"injected failure at tick {tick}")
            if mode == "hang":
                time.sleep(3600)
            if mode == "garbage":
                p.publish_raw("command", struct.pack("<I", codec.SCHEMA_VERSION) + b"\xff" * 40)
        out = controller(tick, sim_time_ns, inputs)
        if tick == fault_tick and mode == "large":
            cmd = out["command"]
            cmd.events.append(T.EventRecord(cmd.t_s, "padding", T.Severity.Info, "x" * 80_000, None, []))
        return out

    try:
        p.run(step)
    except BusError as e:
        print(f"floe: {args.name}: {e}", file=sys.stderr, flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
