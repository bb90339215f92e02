"""Writes ``scenarios/python/*.toml``: a thesis scenario with one service replaced by a Python
participant. Each file is the thesis file (``scenarios/thesis/``, written by ``floe scenario
write``) with a new name and a ``[participants.<name>]`` section, so a test can check that the
two still agree everywhere else.

    python python/tools/python_scenarios.py          # rewrites the files
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

#: (output stem, thesis stem, participant, command, description suffix)
PYTHON_SCENARIOS = [
    (
        "uhi-general-python",
        "uhi-general",
        "controller",
        ["python3", "python/examples/uhi_controller.py"],
        "with the Python controller (python/examples/uhi_controller.py)",
    ),
]


def render(stem: str, thesis: str, participant: str, command: list[str], suffix: str) -> str:
    src = (REPO / "scenarios" / "thesis" / f"{thesis}.toml").read_text()
    body = src.split("\n[scenario]\n", 1)
    if len(body) != 2:
        raise ValueError(f"scenarios/thesis/{thesis}.toml: no [scenario] section")
    text = "[scenario]\n" + body[1]
    text, n = re.subn(r'(?m)^name = "[^"]*"$', f'name = "{stem}"', text, count=1)
    text, m = re.subn(r'(?m)^(description = "[^"]*)"$', rf'\1, {suffix}"', text, count=1)
    if n != 1 or m != 1:
        raise ValueError(f"scenarios/thesis/{thesis}.toml: [scenario] has no name/description line")
    cmd = ", ".join(f'"{c}"' for c in command)
    header = (
        f"# floe scenario `{stem}` — scenarios/thesis/{thesis}.toml with the {participant} replaced by a\n"
        "# Python participant (floe starts the command with --name --scenario --session … appended).\n"
        "# Written by `python python/tools/python_scenarios.py`; run floe from the repository root with a\n"
        "# python3 on PATH that has the floe package installed (`pip install ./python`).\n\n"
    )
    return header + text.rstrip("\n") + f"\n\n[participants.{participant}]\ncommand = [{cmd}]\n"


def main() -> int:
    out = REPO / "scenarios" / "python"
    out.mkdir(parents=True, exist_ok=True)
    for stem, thesis, participant, command, suffix in PYTHON_SCENARIOS:
        path = out / f"{stem}.toml"
        path.write_text(render(stem, thesis, participant, command, suffix))
        print(f"wrote {path.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
