"""The world's numbers: materials, servos, batteries, pumps, valves, surfaces, end effectors (data/components.toml)."""

from __future__ import annotations

import functools
import tomllib
from pathlib import Path

DATA_FILE = Path(__file__).parent.parent / "data" / "components.toml"

# Categorical design fields and the data-file table each one chooses from.
CATEGORIES = {
    "material": "materials",
    "servo": "servos",
    "battery": "batteries",
    "regulator": "regulators",
    "pump": "pumps",
    "valve": "valves",
    "surface": "surfaces",
    "effector": "effectors",
    "obstacle": "obstacles",
}


@functools.cache
def catalogue() -> dict:
    """The parsed data file (read once)."""
    with open(DATA_FILE, "rb") as f:
        return tomllib.load(f)


def choices(field: str) -> list[str]:
    """Names a categorical design field may take, e.g. choices('material')."""
    return sorted(catalogue()[CATEGORIES[field]])


def spec(field: str, name: str) -> dict:
    """The data-file entry of one component, e.g. spec('servo', 'mg996r')."""
    table = catalogue()[CATEGORIES[field]]
    if name not in table:
        raise ValueError(f"{field}: unknown choice {name!r}; choose one of {', '.join(sorted(table))}")
    return table[name]


def constant(section: str, key: str) -> float:
    """A scalar from an unnamed section, e.g. constant('cups', 'seal_tilt_deg')."""
    return float(catalogue()[section][key])
