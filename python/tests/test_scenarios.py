"""scenarios/python/ files are the thesis files with one participant replaced: everything else
equal to scenarios/thesis/ (regenerate with `python python/tools/python_scenarios.py`), and
`floe scenario check` accepts them."""

from __future__ import annotations

import subprocess

import pytest

import python_scenarios as ps
from floe.scenario import load_scenario
from conftest import REPO


@pytest.mark.parametrize("entry", ps.PYTHON_SCENARIOS, ids=[e[0] for e in ps.PYTHON_SCENARIOS])
def test_python_scenario_is_current(entry, floe):
    stem, thesis, participant, command, _ = entry
    path = REPO / "scenarios" / "python" / f"{stem}.toml"
    assert path.read_text() == ps.render(*entry), f"{path} is stale: python python/tools/python_scenarios.py"
    mine = load_scenario(path).data
    base = load_scenario(REPO / "scenarios" / "thesis" / f"{thesis}.toml").data
    assert mine.pop("participants") == {participant: {"command": command}}
    for k in ("name", "description"):
        mine["scenario"].pop(k), base["scenario"].pop(k)
    assert mine == base
    r = subprocess.run([str(floe), "scenario", "check", str(path)], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
