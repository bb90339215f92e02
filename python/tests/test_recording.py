"""The Rerun recording of a run (issue 7), read back with `rerun-sdk[datafusion]==0.36.3`:

- the `recording.rrd` of the thesis run (uhi-general, 1000 s, in-process) passes
  `rerun rrd verify`, and its depth and radiance series equal `timeseries.csv` at every tick
  (the recorder logs the f64 sample values; the CSV writes them with Rust's shortest
  round-trip format, so equality is exact);
- the distributed run's recorder process (`floe service recorder`, a roster observer) writes
  the same values as the in-process recorder sink, without changing the digest;
- `floe replay RUN --to-rrd` rebuilds the same entities and values from `bus.log`;
- killing a service mid-run leaves `bus.log` and `recording.rrd` readable up to the crash tick;
- a headless screenshot of a recording (`rerun --headless --renderer vulkan --screenshot-to`)
  shows the 3D view and the plots, not an empty layout; the PNG is kept in the run directory.

Every run but the thesis one is a 60 s (or shorter) copy of uhi-general, to keep the suite fast.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, run_floe, scenario_variant

rr_ex = pytest.importorskip("rerun.experimental", reason="rerun-sdk[datafusion]==0.36.3 is not installed")

THESIS = REPO / "scenarios" / "thesis" / "uhi-general.toml"
#: The series compared with timeseries.csv: (entity, CSV column).
SERIES = [
    ("/plots/depth/true", "depth_m"),
    ("/plots/depth/estimate", "est_depth_m"),
    ("/plots/altitude/true", "altitude_m"),
    ("/plots/radiance/total", "radiance"),
    ("/plots/radiance/sun", "radiance_sun"),
    ("/plots/radiance/lamp", "radiance_lamp"),
]


def rerun_cli() -> Path:
    """The `rerun` CLI of this venv's rerun-sdk (same version as the Rust crate)."""
    exe = Path(sys.executable).parent / "rerun"
    if not exe.exists():
        pytest.fail(f"{exe} missing: pip install rerun-sdk==0.36.3 into this venv")
    return exe


def rerun_env(tmp: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["RERUN_ANALYTICS"] = "false"  # no telemetry from tests
    xdg = tmp / "xdg"
    xdg.mkdir(mode=0o700, exist_ok=True)
    env.setdefault("XDG_RUNTIME_DIR", str(xdg))
    return env


def run_group(cmd: list[str], env: dict[str, str], timeout_s: float) -> subprocess.CompletedProcess:
    """Runs `cmd` in its own process group and kills the whole group on timeout: the `rerun`
    entry point is a Python script that starts the viewer binary as a child, which a plain
    `subprocess.run(timeout=…)` would leave running."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        raise
    return subprocess.CompletedProcess(cmd, p.returncode, out, err)


def store(path: Path):
    """The recording store of an .rrd (a file cut short by a crash has no footer: stream it)."""
    return rr_ex.RrdReader(str(path)).stream().collect()


def series(st, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(ticks, values) of one scalar series, in tick order."""
    df = st.reader("tick", contents=entity).to_pandas()
    col = f"{entity}:Scalars:scalars"
    assert col in df.columns, f"{entity}: no scalars in the recording (columns {list(df.columns)[:8]}…)"
    df = df[df[col].notna()].sort_values("tick")
    values = np.array([float(v[0]) for v in df[col]])
    return df["tick"].to_numpy(dtype=np.int64), values


def csv_columns(path: Path, names: list[str]) -> dict[str, np.ndarray]:
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    out = {"tick": np.array([int(r["tick"]) for r in rows], dtype=np.int64)}
    for n in names:
        out[n] = np.array([float(r[n]) if r[n] != "" else math.nan for r in rows])
    return out


def assert_matches_csv(st, run_dir: Path, cut: bool = False) -> None:
    """Every plotted series equals its timeseries.csv column at every tick. With `cut` (a
    recorder that died), each series is compared up to its own last tick: Rerun batches each
    entity on its own, so at a crash one may have reached the file further than another."""
    all_cols = csv_columns(run_dir / "timeseries.csv", [c for _, c in SERIES])
    for entity, name in SERIES:
        ticks, values = series(st, entity)
        cols = all_cols
        if cut:
            keep = all_cols["tick"] <= ticks[-1]
            cols = {k: v[keep] for k, v in all_cols.items()}
        have = ~np.isnan(cols[name])
        assert have.sum() > 0, f"{name}: no values in timeseries.csv"
        np.testing.assert_array_equal(ticks, cols["tick"][have], err_msg=f"{entity}: ticks differ from {name}")
        np.testing.assert_array_equal(values, cols[name][have], err_msg=f"{entity} differs from timeseries.csv {name}")


def entity_values(st) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every scalar series of a recording."""
    df = st.reader("tick", contents="/plots/**").to_pandas()
    out = {}
    for col in df.columns:
        if col.endswith(":Scalars:scalars"):
            sub = df[df[col].notna()].sort_values("tick")
            out[col.split(":")[0]] = (sub["tick"].to_numpy(dtype=np.int64), np.array([float(v[0]) for v in sub[col]]))
    return out


def entities(st) -> set[str]:
    return {line.split()[0] for line in st.summary().splitlines() if line.strip()}


def texts(st, entity: str = "/events") -> list[tuple[int, str]]:
    df = st.reader("tick", contents=entity).to_pandas()
    col = f"{entity}:TextLog:text"
    df = df[df[col].notna()].sort_values("tick", kind="stable")
    return [(int(t), str(v[0])) for t, v in zip(df["tick"], df[col])]


def verify(rrd: Path, tmp: Path) -> None:
    r = run_group([str(rerun_cli()), "rrd", "verify", str(rrd)], rerun_env(tmp), 300)
    assert r.returncode == 0, f"rerun rrd verify {rrd}:\n{r.stdout}\n{r.stderr}"


@pytest.fixture(scope="module")
def short(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("short")
    return scenario_variant(THESIS, d / "uhi-general-60s.toml", duration_s=60.0)


@pytest.fixture(scope="module")
def live_runs(floe, py_env, short, tmp_path_factory) -> dict[str, Path]:
    """The 60 s run in-process and over Zenoh (recorder process), and replays of both."""
    d = tmp_path_factory.mktemp("live")
    out = {}
    for name, extra in [("inproc", ["--in-process"]), ("zenoh", [])]:
        run = d / name
        r = run_floe(floe, ["run", str(short), "--quiet", "--out", str(run), *extra], py_env, 180)
        assert r.returncode == 0, f"{name}:\n{r.stdout}\n{r.stderr}"
        assert (run / "recording.rrd").exists(), f"{name}: no recording.rrd\n{r.stderr}"
        out[name] = run
    return out


def test_thesis_recording_verifies_and_matches_timeseries(rust_run, tmp_path):
    rrd = rust_run / "recording.rrd"
    assert rrd.exists(), "the in-process thesis run wrote no recording.rrd"
    verify(rrd, tmp_path)
    st = store(rrd)
    assert_matches_csv(st, rust_run)
    # The static scene and the per-tick poses are there too.
    names = entities(st)
    for e in ("/world", "/world/ice", "/world/mission/waypoints", "/world/mission/acceptance", "/world/vehicle",
              "/world/vehicle/hull", "/world/estimate", "/world/los", "/events"):
        assert e in names, f"{e} missing from the recording (entities: {sorted(names)[:20]}…)"
    assert any(n.startswith("/world/trajectory/true/") for n in names)
    assert "/world/collisions" in names  # the thesis run has one collision (report.json)


def test_recorder_process_records_the_same_as_in_process(live_runs, tmp_path):
    import json

    ip, zn = live_runs["inproc"], live_runs["zenoh"]
    reports = [json.loads((r / "report.json").read_text()) for r in (ip, zn)]
    assert reports[0]["digest"] == reports[1]["digest"], "the recorder process changed the run"
    verify(zn / "recording.rrd", tmp_path)
    a, b = store(ip / "recording.rrd"), store(zn / "recording.rrd")
    assert_matches_csv(b, zn)
    va, vb = entity_values(a), entity_values(b)
    assert va.keys() == vb.keys()
    for k in va:
        np.testing.assert_array_equal(va[k][0], vb[k][0], err_msg=k)
        np.testing.assert_array_equal(va[k][1], vb[k][1], err_msg=k)
    assert texts(a) == texts(b)


def test_no_recorder_same_digest(floe, py_env, short, live_runs, tmp_path):
    import json

    run = tmp_path / "norec"
    r = run_floe(floe, ["run", str(short), "--quiet", "--no-recorder", "--out", str(run)], py_env, 180)
    assert r.returncode == 0, r.stderr
    assert not (run / "recording.rrd").exists()
    ref = json.loads((live_runs["zenoh"] / "report.json").read_text())
    assert json.loads((run / "report.json").read_text())["digest"] == ref["digest"]


@pytest.mark.parametrize("which", ["inproc", "zenoh"])
def test_replay_rebuilds_the_same_recording(floe, py_env, live_runs, tmp_path, which):
    run = live_runs[which]
    out = tmp_path / "replay.rrd"
    r = run_floe(floe, ["replay", str(run), "--to-rrd", str(out)], py_env, 120)
    assert r.returncode == 0, f"{r.stdout}\n{r.stderr}"
    verify(out, tmp_path)
    live, rep = store(run / "recording.rrd"), store(out)
    assert entities(live) == entities(rep)
    vl, vr = entity_values(live), entity_values(rep)
    assert vl.keys() == vr.keys() and len(vl) > 40, sorted(vl)
    for k in vl:
        np.testing.assert_array_equal(vl[k][0], vr[k][0], err_msg=f"{k}: ticks")
        np.testing.assert_array_equal(vl[k][1], vr[k][1], err_msg=f"{k}: values")
    assert texts(live) == texts(rep)
    # Poses: the vehicle's translation at every tick.
    for e in ("/world/vehicle", "/world/estimate"):
        col = f"{e}:Transform3D:translation"
        dl = live.reader("tick", contents=e).to_pandas().sort_values("tick")
        dr = rep.reader("tick", contents=e).to_pandas().sort_values("tick")
        assert len(dl) == len(dr) == 1501
        pl = np.stack([np.asarray(v[0], dtype=np.float64) for v in dl[col]])
        pr = np.stack([np.asarray(v[0], dtype=np.float64) for v in dr[col]])
        assert pl.shape == (1501, 3)
        np.testing.assert_array_equal(pl, pr, err_msg=e)


def test_replay_errors_name_the_problem(floe, py_env, tmp_path):
    r = run_floe(floe, ["replay", str(tmp_path), "--to-rrd", str(tmp_path / "x.rrd")], py_env, 30)
    assert r.returncode == 2 and "bus.log" in r.stderr, r.stderr
    (tmp_path / "bus.log").write_bytes(b"NOTABUS!")
    r = run_floe(floe, ["replay", str(tmp_path), "--to-rrd", str(tmp_path / "x.rrd")], py_env, 30)
    assert "not a floe bus log" in r.stderr, r.stderr
    r = run_floe(floe, ["replay", str(tmp_path)], py_env, 30)
    assert "--to-rrd" in r.stderr, r.stderr


@pytest.mark.parametrize("victim", ["controller", "recorder"])
def test_killed_run_keeps_bus_log_and_recording(floe, py_env, short, tmp_path, victim):
    """SIGKILL a process at tick 700 (28 s): the run aborts; bus.log and recording.rrd hold every
    tick up to the crash. When the plant, say, dies, the recorder completes the ticks before it
    and closes the file (rrd verify passes). When the recorder itself dies, the file has no footer
    but stays readable up to the last batch it wrote: the clock journals complete ticks to it every
    50 ms and it sends its columns every 0.2 s of wall time, so it may be ≈ 0.25 s of ticks behind
    the clock (86–208 ticks in five runs here): the test asks for at least half the ticks before
    the kill."""
    run = tmp_path / "run"
    r = run_floe(floe, ["run", str(short), "--quiet", "--out", str(run), "--kill", f"{victim}@700"], py_env, 180)
    assert r.returncode == 1 and "loss of contact" in r.stdout + r.stderr, r.stderr
    from floe.rundir import load_run

    rd = load_run(run)
    crash = rd.ticks - 1  # last complete tick
    # The kill lands when the clock's next tick is 700 or later: tick 699 is complete, 700 is
    # too if the victim had published it.
    assert 699 <= crash < 1500, crash
    logged = [t for t, _ in rd.samples("plant/truth")]
    assert logged and logged[-1] == crash, (logged[-3:], crash)
    st = store(run / "recording.rrd")
    ticks, _ = series(st, "/plots/depth/true")
    if victim == "recorder":
        # Readable, without footer, up to the last batch the recorder wrote before it died.
        assert ticks[-1] >= 350, ticks[-1]
        assert_matches_csv(st, run, cut=True)
    else:
        verify(run / "recording.rrd", tmp_path)
        assert ticks[-1] == crash
        assert_matches_csv(st, run)
        assert any("the run failed" in t for _, t in texts(st)), texts(st)[-3:]


def _image_stats(png: Path) -> tuple[float, int, float]:
    """(share of pixels not background, distinct colours in the 3D view, share of plot pixels that
    are coloured) of a screenshot."""
    from PIL import Image

    img = np.asarray(Image.open(png).convert("RGB")).astype(np.int32)
    h, w, _ = img.shape
    bg = np.median(img.reshape(-1, 3), axis=0)
    diff = np.abs(img - bg).sum(axis=2) > 30
    view3d = img[int(h * 0.1) : int(h * 0.65), int(w * 0.02) : int(w * 0.48)].reshape(-1, 3)
    colours = len(np.unique(view3d // 8, axis=0))
    plots = img[int(h * 0.05) : int(h * 0.6), int(w * 0.52) : int(w * 0.98)]
    sat = (plots.max(axis=2) - plots.min(axis=2)) > 60
    return float(diff.mean()), colours, float(sat.mean())


def test_headless_screenshot_shows_scene_and_plots(floe, py_env, short, tmp_path):
    """`rerun --headless --renderer vulkan --screenshot-to` (Debian's mesa Vulkan drivers: lavapipe
    on a machine without a GPU) takes the screenshot a few frames after start: the recording must
    be loaded by then, so this uses an 8 s copy of the mission (a ~1 MB file). The image must show
    the default blueprint's 3D view (the ice mesh in many colours) and coloured plot lines — not the
    loading screen or an empty layout, which are one dark colour with grey text."""
    if not any(Path(p).exists() for p in ("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json", "/usr/share/vulkan/icd.d/lvp_icd.json")):
        pytest.skip("no Vulkan driver: install Debian's mesa-vulkan-drivers (lavapipe) — scripts/test.sh does")
    scen = scenario_variant(short, tmp_path / "uhi-general-8s.toml", duration_s=8.0)
    run = tmp_path / "run"
    r = run_floe(floe, ["run", str(scen), "--in-process", "--quiet", "--out", str(run)], py_env, 120)
    assert r.returncode == 0, r.stderr
    png = run / "screenshot.png"
    cmd = [str(rerun_cli()), "--headless", "--renderer", "vulkan", "--window-size", "1600x900", "--port", "0",
           "--screenshot-to", str(png), str(run / "recording.rrd")]
    # The viewer shoots a few frames after start; on a loaded machine the file may not be loaded
    # by then (the image is the loading screen and fails the checks): one more try.
    problems = []
    for attempt in range(2):
        png.unlink(missing_ok=True)
        try:
            p = run_group(cmd, rerun_env(tmp_path), 120)
        except subprocess.TimeoutExpired as e:
            problems.append(f"attempt {attempt + 1}: timed out after {e.timeout} s")
            continue
        if p.returncode != 0 or not png.exists():
            problems.append(f"attempt {attempt + 1}: exit {p.returncode}, no {png}\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
            continue
        changed, colours, plot_colour = _image_stats(png)
        if changed > 0.25 and colours > 150 and plot_colour > 0.008:
            return
        problems.append(
            f"attempt {attempt + 1}: {png}: {changed:.0%} of the image differs from the background (need > 25 %), "
            f"{colours} colours in the 3D view (need > 150), {plot_colour:.3%} coloured plot pixels (need > 0.8 %)"
        )
    pytest.fail(f"{' '.join(cmd)}:\n" + "\n".join(problems))


def test_replay_on_the_bus_reaches_an_observer(floe, py_env, live_runs):
    """`floe replay RUN --bus` re-publishes every sample with the clock's token and grants: the
    Python observer sees every tick, in order, with the logged values, and the Finished grant."""
    from floe.bus import BusOptions
    from floe.observer import Observer
    from floe.rundir import load_run
    from conftest import free_port

    run = live_runs["zenoh"]
    port = free_port()
    p = subprocess.Popen([str(floe), "replay", str(run), "--bus", "--session", "rp-test", "--listen", f"tcp/127.0.0.1:{port}"],
                         cwd=REPO, env=py_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        depths = []
        with Observer(BusOptions(session="rp-test", connect=[f"tcp/127.0.0.1:{port}"])) as obs:
            for t in obs.ticks(idle_timeout_s=20):
                depths.append((t.tick, t["plant/truth"].eta[2]))
            end = obs.end
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 0, err
    assert end.startswith("finished"), end
    ref = [(k, s.eta[2]) for k, s in load_run(run).samples("plant/truth")]
    assert depths == ref


def test_viewer_absent_is_a_note_not_a_failure(floe, py_env, live_runs, tmp_path):
    from conftest import free_port

    port = free_port()  # nothing listens there
    r = run_floe(floe, ["replay", str(live_runs["inproc"]), "--viewer", str(port), "--speed", "0",
                        "--to-rrd", str(tmp_path / "x.rrd")], py_env, 60)
    assert r.returncode == 0, r.stderr
    notes = [l for l in r.stderr.splitlines() if "--viewer" in l]
    assert len(notes) == 1 and f"127.0.0.1:{port}" in notes[0] and "file only" in notes[0], r.stderr
    assert (tmp_path / "x.rrd").stat().st_size > 100_000
