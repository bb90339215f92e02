"""Shared fixtures: the repository, the `floe` binary, an environment whose `python3` is this
interpreter (so `floe run` starts Python participants with the floe package installed), and one
in-process thesis run whose bus log the controller and run-directory tests read."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python" / "examples"))
sys.path.insert(0, str(REPO / "python" / "tools"))


def floe_binary() -> Path:
    """`$FLOE_BIN`, else the release binary of `$CARGO_TARGET_DIR` or `target/` (scripts/test.sh
    builds it before running pytest)."""
    if os.environ.get("FLOE_BIN"):
        return Path(os.environ["FLOE_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    if not target.is_absolute():
        target = REPO / target
    return target / "release" / "floe"


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def floe() -> Path:
    b = floe_binary()
    if not b.exists():
        pytest.fail(f"{b} does not exist: build it with `cargo build --release` (or set FLOE_BIN)")
    return b


@pytest.fixture(scope="session")
def py_env() -> dict[str, str]:
    """The environment for `floe run`: this interpreter's directory first on PATH (it is a venv
    with the floe package installed, so `python3` there imports floe)."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    return env


def run_floe(floe: Path, args: list[str], env: dict[str, str], timeout_s: float) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(floe), *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout_s
    )


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def scenario_variant(src: Path, dst: Path, duration_s: float | None = None, command: list[str] | None = None) -> Path:
    """A copy of a scenario file with another duration and/or another controller command."""
    text = src.read_text()
    if duration_s is not None:
        lines = text.splitlines()
        for i, line in enumerate(lines):
            if line.startswith("duration_s = "):
                lines[i] = f"duration_s = {duration_s!r}"
                break
        else:
            raise ValueError(f"{src}: no duration_s line")
        text = "\n".join(lines) + "\n"
    if command is not None:
        head, sep, _ = text.partition("\n[participants.controller]\n")
        if not sep:
            raise ValueError(f"{src}: no [participants.controller] section")
        text = head + sep + "command = " + json.dumps(command) + "\n"
    dst.write_text(text)
    return dst


@pytest.fixture(scope="session")
def rust_run(floe: Path, tmp_path_factory: pytest.TempPathFactory, py_env: dict[str, str]) -> Path:
    """`floe run scenarios/thesis/uhi-general.toml --in-process` (the all-Rust reference: the
    full 1000 s mission in a few seconds)."""
    out = tmp_path_factory.mktemp("rust-run") / "run"
    r = run_floe(
        floe,
        ["run", "scenarios/thesis/uhi-general.toml", "--in-process", "--quiet", "--out", str(out)],
        py_env,
        timeout_s=300,
    )
    if not (out / "report.json").exists():
        pytest.fail(f"the reference run wrote no report:\n{r.stdout}\n{r.stderr}")
    report = json.loads((out / "report.json").read_text())
    assert report["error"] is None, report["error"]
    return out
