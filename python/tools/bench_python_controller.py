"""Benchmark (not a test): ticks per second of a thesis run over Zenoh with the Python
controller in the loop, against the all-Rust run, in one benchmark (alternating, so both see the
same machine load).

    python python/tools/bench_python_controller.py [--rounds 2] [--duration-s 1000] [--floe PATH]

Run from the repository root with the venv that has the floe package (its python3 is put first
on PATH for the Python participant). Ticks per second = ticks / wall time of `floe run` as its
report gives it (process start and join included: about 1 s of a 1000 s mission's ~40 s).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def variant(src: Path, dst: Path, duration_s: float | None) -> Path:
    text = src.read_text()
    if duration_s is not None:
        text = "\n".join(
            f"duration_s = {duration_s!r}" if line.startswith("duration_s = ") else line for line in text.splitlines()
        ) + "\n"
    dst.write_text(text)
    return dst


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--duration-s", type=float, default=None, help="shorten the mission (default: the scenario's)")
    p.add_argument("--floe", default=str(REPO / "target" / "release" / "floe"))
    a = p.parse_args()
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    cases = {
        "all-Rust": REPO / "scenarios" / "thesis" / "uhi-general.toml",
        "Python controller": REPO / "scenarios" / "python" / "uhi-general-python.toml",
    }
    rates: dict[str, list[float]] = {k: [] for k in cases}
    digests: dict[str, set[str]] = {k: set() for k in cases}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds):
            for name, src in cases.items():
                scen = variant(src, Path(tmp) / f"{src.stem}.toml", a.duration_s)
                out = Path(tmp) / f"{src.stem}-{r}"
                subprocess.run([a.floe, "run", str(scen), "--quiet", "--out", str(out)], cwd=REPO, env=env,
                               capture_output=True, text=True, timeout=1800)
                rep = json.loads((out / "report.json").read_text())
                if rep["error"]:
                    print(f"{name}: run failed: {rep['error']}", file=sys.stderr)
                    return 1
                rate = rep["ticks"] / rep["wall_time_s"]
                rates[name].append(rate)
                digests[name].add(rep["digest"])
                print(f"round {r + 1} {name:18s} {rep['ticks']} ticks in {rep['wall_time_s']:.2f} s: {rate:7.0f} ticks/s",
                      flush=True)
    print()
    print(f"{'case':18s} {'median ticks/s':>15s} {'min':>7s} {'max':>7s}")
    for name, v in rates.items():
        print(f"{name:18s} {statistics.median(v):15.0f} {min(v):7.0f} {max(v):7.0f}")
    ratio = statistics.median(rates["Python controller"]) / statistics.median(rates["all-Rust"])
    print(f"Python / Rust: {ratio:.2f}; same digest in every run: {len(digests['all-Rust'] | digests['Python controller']) == 1}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
