"""Scenario files (TOML) as a Python component reads them: the ``[scenario]`` header (Δt,
duration, seed) and every section verbatim as nested dicts (``services/floe/src/scenario.rs``
defines and validates them; this loader only reads)."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

__all__ = ["Scenario", "load_scenario"]


def _round(x: float) -> int:
    """Rust's `f64::round` for non-negative values (half away from zero), as an integer."""
    return int(math.floor(x + 0.5))


@dataclass
class Scenario:
    """A loaded scenario file."""

    path: Path
    data: dict[str, Any]

    @property
    def name(self) -> str:
        return self.data["scenario"]["name"]

    @property
    def seed(self) -> int:
        return int(self.data["scenario"]["seed"])

    @property
    def dt_s(self) -> float:
        return float(self.data["scenario"]["dt_s"])

    @property
    def duration_s(self) -> float:
        return float(self.data["scenario"]["duration_s"])

    @property
    def dt_ns(self) -> int:
        """Δt in integer nanoseconds (``Scenario::dt_ns``)."""
        return _round(self.dt_s * 1e9)

    @property
    def last_tick(self) -> int:
        """Last tick of the run (inclusive): duration / Δt (``Scenario::last_tick``)."""
        return _round(self.duration_s / self.dt_s)

    def section(self, name: str) -> dict[str, Any]:
        """A top-level section (``controller``, ``plant``, …); KeyError names it when absent."""
        try:
            return self.data[name]
        except KeyError:
            raise KeyError(f"{self.path}: no [{name}] section") from None


def load_scenario(path: str | Path, seed: int | None = None) -> Scenario:
    """Reads a scenario file; `seed` overrides ``[scenario] seed`` (and a generated ice field's
    seed), as ``floe run --seed`` does."""
    p = Path(path)
    with p.open("rb") as f:
        data = tomllib.load(f)
    for section in ("scenario", "mission"):
        if section not in data:
            raise ValueError(f"{p}: not a floe scenario (no [{section}] section)")
    if seed is not None:
        data["scenario"]["seed"] = seed
        ice = data.get("ice", {})
        if ice.get("source") == "generated":
            ice["seed"] = seed
    return Scenario(p, data)
