"""The world's numbers: materials, servos, batteries, pumps, valves, surfaces, end effectors (data/components.toml).

A calibration (`wallbot calibrate`, study/calibrate.py) replaces some of them with values fitted to a
prototype's measured climbs: `apply_overlay` writes its `[overlay]` over the data file, in this one
place, so every engine and the export read the calibrated numbers; `overlay_record` says what was
replaced, for the manifests. `bounds` reads the range a calibration may fit an estimate within (its
`<key>_range` entry in the data file), and `extended` adds entries for a while (the fit's candidates).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import math
from pathlib import Path
from typing import Iterator

import tomllib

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
_APPLIED: list[dict] = []  # the overlays applied in this process, in order (overlay_record)


@functools.cache
def catalogue() -> dict:
    """Returns the parsed data file (read once), with any overlay applied over it."""
    with open(DATA_FILE, "rb") as f:
        return tomllib.load(f)


def choices(field: str) -> list[str]:
    """Lists the names a categorical design field may take, e.g. choices('material')."""
    return sorted(catalogue()[CATEGORIES[field]])


def spec(field: str, name: str) -> dict:
    """Returns the data-file entry of one component, e.g. spec('servo', 'mg996r')."""
    table = catalogue()[CATEGORIES[field]]
    if name not in table:
        raise ValueError(f"{field}: unknown choice {name!r}; choose one of {', '.join(sorted(table))}")
    return table[name]


def constant(section: str, key: str) -> float:
    """Returns a scalar from an unnamed section, e.g. constant('cups', 'seal_tilt_deg')."""
    return float(catalogue()[section][key])


def bounds(field: str, name: str, key: str) -> tuple[float, float]:
    """Returns the range (low, high) a calibration may fit entry `name`'s `key` within.

    That is its `<key>_range` in the data file, e.g. bounds('servo', 'mg996r', 'full_torque_error_deg').
    """
    entry = spec(field, name)
    span = entry.get(f"{key}_range")
    if span is None:
        raise ValueError(
            f"{CATEGORIES[field]}.{name}.{key}: the data file gives no range to fit it within; "
            f"add {key}_range = [low, high] with its source"
        )
    low, high = (float(v) for v in span)
    return low, high


def apply_overlay(overlay: dict, source: str) -> None:
    """Writes overlay[table][name][key] = value over the data file for the rest of the process.

    The overlay is a calibration.toml's `[overlay]`; `source` names it in overlay_record. Every key
    must already be a number in the data file, so a typo cannot add a number nobody reads.

    Apply it before anything is simulated: numbers read inside compiled functions (unnamed
    sections such as [cups]) are fixed when those compile.
    """
    data = catalogue()
    for table, entries in overlay.items():
        for name, values in _mapping(table, entries).items():
            entry = data.get(table, {}).get(name)
            if not isinstance(entry, dict):
                raise ValueError(f"{source}: overlay.{table}.{name} is not an entry of the data file")
            for key, value in _mapping(f"{table}.{name}", values).items():
                if (
                    not isinstance(entry.get(key), (int, float))
                    or isinstance(value, bool)
                    or not isinstance(value, (int, float))
                ):
                    raise ValueError(
                        f"{source}: overlay.{table}.{name}.{key} must replace a number of the data file with a number"
                    )
                _check_value(f"{source}: overlay.{table}.{name}.{key}", float(value), entry, key)
    for table, entries in overlay.items():
        for name, values in entries.items():
            data[table][name].update({k: float(v) for k, v in values.items()})
    text = repr(sorted((t, n, sorted(v.items())) for t, e in overlay.items() for n, v in e.items()))
    _APPLIED.append(
        {"source": str(source), "sha256": hashlib.sha256(text.encode()).hexdigest()[:16], "overlay": overlay}
    )


def _check_value(where: str, value: float, entry: dict, key: str) -> None:
    """A replacing value is finite, inside the entry's `<key>_range` where the data file gives one
    (a fit's bounds), and positive where the data file's value is."""
    if not math.isfinite(value):
        raise ValueError(f"{where}: must be a finite number, got {value!r}")
    span = entry.get(f"{key}_range")
    if span is not None:
        low, high = float(span[0]), float(span[1])
        slack = 1e-9 * max(abs(low), abs(high))  # a fit at its bound, rescaled (lip gap -> Ra), rounds off it
        if not low - slack <= value <= high + slack:
            raise ValueError(f"{where}: {value:g} is outside its range [{low:g}, {high:g}]")
    if entry[key] > 0 and not value > 0:
        raise ValueError(f"{where}: must be > 0 as the data file's {entry[key]:g} is, got {value:g}")


def read_toml(path) -> dict:
    """Reads a TOML file's tables, or raises a one-line ValueError naming the file."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path}: not valid TOML: {err}") from None


def load_overlay(path) -> None:
    """Applies a calibration file's `[overlay]` (`wallbot calibrate` writes it) through apply_overlay."""
    data = read_toml(path)
    if not data.get("overlay"):
        raise ValueError(
            f"{path}: no [overlay] to apply (a calibration whose fit did not reproduce the runs "
            "writes none: see its findings)"
        )
    apply_overlay(data["overlay"], str(path))


def apply_record(record: list[dict]) -> None:
    """Applies the overlays of an overlay_record (as a results folder's config.json or an export's
    metrics.json keeps it), in order, but for those this process applied already."""
    applied = {entry["sha256"] for entry in _APPLIED}
    for entry in record:
        if entry["sha256"] not in applied:
            apply_overlay(entry["overlay"], entry["source"])


def overlay_record() -> list[dict]:
    """Returns the overlays applied in this process (source, a digest of the values, the values).

    It is [] for the data file as shipped.
    """
    return list(_APPLIED)


def reset() -> None:
    """Restores the data file as shipped: every overlay dropped (a test that applied one)."""
    catalogue.cache_clear()
    _APPLIED.clear()


@contextlib.contextmanager
def extended(field: str, entries: dict[str, dict]) -> Iterator[None]:
    """Adds entries (name -> entry) to `field`'s table while the block runs, then removes them.

    They are candidate components of a calibration's batch, each a design may name.
    """
    table = catalogue()[CATEGORIES[field]]
    taken = sorted(set(entries) & set(table))
    if taken:
        raise ValueError(f"{field}: {taken[0]!r} is already an entry")
    table.update(entries)
    try:
        yield
    finally:
        for name in entries:
            table.pop(name, None)


def _mapping(where: str, value) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"overlay.{where}: expected a table")
    return value
