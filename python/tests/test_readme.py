"""The README's "Write a component in Python" example is python/examples/minimal_controller.py,
verbatim, and it runs: a 10 s mission with it as the controller completes over Zenoh, and every
command the plant received is the constant one it publishes."""

from __future__ import annotations

import json
import re

from floe.rundir import load_run
from conftest import REPO, run_floe, scenario_variant


def readme_example() -> str:
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Write a component in Python") :]
    m = re.search(r"```python\n(.*?)```", section, re.S)
    assert m, "no python block in the README section"
    return m.group(1)


def test_readme_example_is_the_shipped_file():
    assert readme_example() == (REPO / "python" / "examples" / "minimal_controller.py").read_text()


def test_minimal_controller_runs_a_mission(floe, py_env, tmp_path):
    scen = scenario_variant(
        REPO / "scenarios" / "python" / "uhi-general-python.toml", tmp_path / "minimal.toml",
        duration_s=10.0, command=["python3", "python/examples/minimal_controller.py"],
    )
    out = tmp_path / "run"
    r = run_floe(floe, ["run", str(scen), "--quiet", "--out", str(out)], py_env, 120)
    report = json.loads((out / "report.json").read_text())
    assert report["error"] is None, r.stderr
    assert report["ticks"] == 251
    run = load_run(out)
    assert all(c.command == (1.6, 0.0, 0.0) for _, c in run.samples("controller/command"))
    assert run.timeseries["cmd_shaft_rev_s"].tolist() == [1.6] * 251
