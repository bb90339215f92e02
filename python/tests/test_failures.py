"""A Python participant that raises, hangs or sends garbage ends the run with the same named
errors as a Rust participant (services/bus/src/error.rs), and `floe run` plugs Python in both
ways: a `command` it starts and an `external` process it waits for.

Each run is the uhi-general mission with the Python controller, cut to 20 s (500 ticks), the
fault at tick 100, and a 2 s tick timeout (the bound under test for a hang)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from conftest import REPO, free_port, run_floe, scenario_variant

FAULT_TICK = 100
FAULTY = REPO / "python" / "tests" / "faulty_controller.py"


def faulty_run(floe, py_env, tmp_path, fault: str):
    scen = scenario_variant(
        REPO / "scenarios" / "python" / "uhi-general-python.toml",
        tmp_path / "faulty.toml",
        duration_s=20.0,
        command=["python3", str(FAULTY), "--fault", f"{fault}@{FAULT_TICK}"],
    )
    out = tmp_path / "run"
    r = run_floe(floe, ["run", str(scen), "--quiet", "--tick-timeout", "2", "--out", str(out)], py_env, 120)
    report = json.loads((out / "report.json").read_text())
    return r, report


def test_a_raising_participant_is_named_with_its_tick(floe, py_env, tmp_path):
    r, report = faulty_run(floe, py_env, tmp_path, "raise")
    assert r.returncode == 1, r.stderr
    # The participant's own line, as `floe service` prints a Rust participant's failure:
    assert (
        f"floe: controller: participant `controller` failed at tick {FAULT_TICK}: "
        f"RuntimeError: injected failure at tick {FAULT_TICK}"
    ) in r.stderr
    # The clock's verdict: the process exited (or its liveliness went) at that tick.
    err = report["error"]
    assert re.search(rf"participant `controller` (exited|lost liveliness) at tick {FAULT_TICK}\b", err), err
    assert report["outcome"].startswith("aborted: loss of contact with controller")
    assert report["ticks"] == FAULT_TICK, "everything before the failed tick is recorded"


def test_a_hanging_participant_ends_the_run_at_the_tick_timeout(floe, py_env, tmp_path):
    r, report = faulty_run(floe, py_env, tmp_path, "hang")
    assert r.returncode == 1, r.stderr
    err = report["error"]
    assert f"participant `controller` did not answer tick {FAULT_TICK} within 2.0 s (tick timeout)" in err, err
    # It is alive (it answers the clock's status query) but stuck in its own step.
    assert f"(tick timeout): stepping tick {FAULT_TICK}" in err, err
    assert report["ticks"] == FAULT_TICK


def test_garbage_from_a_participant_is_a_bad_sample_naming_it(floe, py_env, tmp_path):
    r, report = faulty_run(floe, py_env, tmp_path, "garbage")
    assert r.returncode == 1, r.stderr
    err = report["error"]
    assert re.search(r"bad sample from `controller` on topic `command` at tick \d+: (does not decode|truncated)", err), err
    assert report["ticks"] <= FAULT_TICK


def test_a_sample_too_large_for_the_mesh_is_refused_by_the_python_participant(floe, py_env, tmp_path):
    r, report = faulty_run(floe, py_env, tmp_path, "large")
    assert r.returncode == 1, r.stderr
    # Refused at the sender with the Rust wording (`mesh_too_large` in zenoh_bus.rs), never sent:
    assert re.search(
        rf"floe: controller: participant `controller` failed at tick {FAULT_TICK}: its `command` sample is "
        r"\d+ bytes, over the 60000 bytes a local run's low-latency links carry \(run with --loopback "
        r"unix-batched or tcp for samples up to 1048576 bytes\)",
        r.stderr,
    ), r.stderr
    assert report["ticks"] == FAULT_TICK, report["error"]


def test_a_python_controller_runs_without_the_recorder(floe, py_env, tmp_path):
    # `floe run --no-recorder` passes `--no-recorder` to every participant command.
    scen = scenario_variant(
        REPO / "scenarios" / "python" / "uhi-general-python.toml", tmp_path / "short.toml", duration_s=20.0
    )
    out = tmp_path / "run"
    r = run_floe(floe, ["run", str(scen), "--quiet", "--no-recorder", "--out", str(out)], py_env, 120)
    assert r.returncode == 0, r.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["outcome"] == "completed" and report["ticks"] == 501, report
    assert not (out / "recording.rrd").exists()


def test_the_mesh_limit_is_the_rust_one():
    from floe.bus import MESH_MAX_SAMPLE_BYTES

    rust = (REPO / "services" / "bus" / "src" / "zenoh_bus.rs").read_text()
    m = re.search(r"pub const MESH_MAX_SAMPLE_BYTES: usize = ([\d_]+);", rust)
    assert m, "MESH_MAX_SAMPLE_BYTES not found in zenoh_bus.rs"
    assert int(m.group(1).replace("_", "")) == MESH_MAX_SAMPLE_BYTES


def test_the_join_grace_is_the_rust_one():
    from floe.bus import PARTICIPANT_JOIN_GRACE_S

    rust = (REPO / "services" / "bus" / "src" / "zenoh_bus.rs").read_text()
    m = re.search(r"pub const PARTICIPANT_JOIN_GRACE: Duration = Duration::from_secs\((\d+)\);", rust)
    assert m, "PARTICIPANT_JOIN_GRACE not found in zenoh_bus.rs"
    assert float(m.group(1)) == PARTICIPANT_JOIN_GRACE_S


def test_the_zenoh_runtime_layout_is_the_rust_one():
    from floe.bus import ZENOH_RUNTIME_LAYOUT

    rust = (REPO / "services" / "bus" / "src" / "zenoh_bus.rs").read_text()
    m = re.search(r'pub const ZENOH_RUNTIME_LAYOUT: &str =\s*"([^"]+)";', rust)
    assert m, "ZENOH_RUNTIME_LAYOUT not found in zenoh_bus.rs"
    assert m.group(1) == ZENOH_RUNTIME_LAYOUT


_THREAD_KINDS = """
import os, sys, time
from floe.bus import BusOptions, open_session
s = open_session(BusOptions(session="t", listen=["tcp/127.0.0.1:0"], mesh=sys.argv[1] == "mesh"))
time.sleep(0.3)
kinds = {open(f"/proc/self/task/{t}/comm").read().strip().split("-")[0] for t in os.listdir("/proc/self/task")}
s.close()
print(" ".join(sorted(kinds)))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("mesh, runtime, one_thread", [(True, None, True), (False, None, False), (True, "()", False)])
def test_a_python_mesh_process_runs_zenoh_on_one_thread(py_env, mesh, runtime, one_thread):
    """A mesh session gets floe's layout; a session that is not part of a mesh keeps Zenoh's
    defaults, and so does a process whose user set ``ZENOH_RUNTIME`` (here to the defaults)."""
    env = {k: v for k, v in py_env.items() if k != "ZENOH_RUNTIME"}
    if runtime is not None:
        env["ZENOH_RUNTIME"] = runtime
    r = subprocess.run([sys.executable, "-c", _THREAD_KINDS, "mesh" if mesh else "peer"], env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    kinds = set(r.stdout.split())
    assert "app" in kinds, kinds
    if one_thread:  # Zenoh's other runtimes handed over to `app`
        assert not kinds & {"acc", "net", "rx", "tx"}, kinds
    else:
        assert kinds & {"acc", "net"}, kinds


def test_an_external_participant_that_never_comes_is_named_at_the_join_timeout(floe, py_env, tmp_path):
    scen = tmp_path / "external.toml"
    text = (REPO / "scenarios" / "python" / "uhi-general-python.toml").read_text()
    scen.write_text(text.split("\n[participants.controller]\n")[0] + "\n[participants.controller]\nexternal = true\n")
    out = tmp_path / "run"
    r = run_floe(floe, ["run", str(scen), "--quiet", "--join-timeout", "3", "--out", str(out)], py_env, 60)
    assert r.returncode == 1
    err = json.loads((out / "report.json").read_text())["error"]
    assert "join timeout after 3.0 s: missing participant(s): controller" in err, err


def test_an_external_python_controller_joins_a_run(floe, py_env, tmp_path):
    """`external = true`: floe starts the other services and waits; the Python controller is
    started by hand on the same session and endpoint, and the run completes."""
    scen = scenario_variant(REPO / "scenarios" / "python" / "uhi-general-python.toml", tmp_path / "ext.toml", duration_s=20.0)
    text = scen.read_text().split("\n[participants.controller]\n")[0]
    scen.write_text(text + "\n[participants.controller]\nexternal = true\n")
    port, session, out = free_port(), "pyexternal", tmp_path / "run"
    ctl = subprocess.Popen(
        [sys.executable, str(REPO / "python" / "examples" / "uhi_controller.py"), "--name", "controller",
         "--scenario", str(scen), "--session", session, "--connect", f"tcp/127.0.0.1:{port}"],
        cwd=REPO, env=py_env, stderr=subprocess.PIPE, text=True,
    )
    try:
        r = run_floe(floe, ["run", str(scen), "--quiet", "--session", session, "--listen",
                            f"tcp/127.0.0.1:{port}", "--out", str(out)], py_env, 120)
        code = ctl.wait(timeout=30)
    finally:
        if ctl.poll() is None:
            ctl.kill()
            ctl.wait()
    report = json.loads((out / "report.json").read_text())
    assert report["error"] is None, f"{report['error']}\n{r.stderr}\n{ctl.stderr.read()}"
    assert report["ticks"] == 501 and r.returncode == 0, report["outcome"]
    assert code == 0, "the external controller exits cleanly on the clock's Finished grant"
