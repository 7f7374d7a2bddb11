"""Designs off the nominal point: manufacturing tolerances, a payload that varies, climb
angles the search never saw.

A perturbed variant of a design moves every link a1-a4 by +-2 mm, the cup force by +-10 %
(its effective area factor, which scales the force alone) and the payload by +-20 %, each by
a sign of one shared table: the corners of the tolerance box, in antithetic pairs (a corner
and its opposite), so each quantity is tried both ways. Every design gets the same corners:
designs are compared on equal terms.

- The robust objective (`wallbot search --robust`): each design runs nominal and perturbed in
  the same batch; its row is the worst case over the variants (search.worst_case), feasible only if
  every variant is.
- The re-evaluation (search.reevaluate, `wallbot search --robust` and `wallbot report --robust`):
  each front design, nominal and perturbed, at the search's angles and at UNSEEN_INCLINATIONS_DEG;
  robustness.csv says which stay feasible.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

UNSEEN_INCLINATIONS_DEG = (30.0, 60.0, 75.0)
LINKS = ("a1_m", "a2_m", "a3_m", "a4_m")
LINK_TOLERANCE_M = 0.002
CUP_FORCE_TOLERANCE = 0.10
PAYLOAD_TOLERANCE = 0.20
PERTURBED_VARIANTS = 4  # two corners of the tolerance box and their opposites
SIGN_SEED = 20261215  # fixed: the same corners for every search, so fronts compare
ROBUSTNESS_CSV = "robustness.csv"
ROBUSTNESS_RESULTS_CSV = "robustness_results.csv"


def corner_signs(count: int = PERTURBED_VARIANTS) -> np.ndarray:
    """Returns (count, 6) signs of the perturbations (links, cup force, payload): pairs of opposite corners."""
    if count < 2 or count % 2:
        raise ValueError(f"perturbed variants: an even number >= 2, got {count}")
    corners = np.random.default_rng(SIGN_SEED).choice([-1.0, 1.0], size=(count // 2, len(LINKS) + 2))
    return np.stack([corners, -corners], axis=1).reshape(count, -1)


def variants(point: dict, signs: np.ndarray) -> list[dict]:
    """Returns the point, then one perturbed copy per row of `signs`."""
    out = [point]
    for s in signs:
        moved = {f: point[f] + s[j] * LINK_TOLERANCE_M for j, f in enumerate(LINKS)}
        moved["cup_area_factor"] = min(1.0, point["cup_area_factor"] * (1 + s[4] * CUP_FORCE_TOLERANCE))
        moved["payload_kg"] = point["payload_kg"] * (1 + s[5] * PAYLOAD_TOLERANCE)
        moved = {f: float(f"{v:.6g}") for f, v in moved.items()}  # as the samplers round: exact in a CSV
        out.append({**point, **moved})
    return out


def read_summary(folder) -> list[dict]:
    """Reads the rows of a folder's robustness.csv, typed."""

    def cell(key: str, text: str):
        if key == "fails":
            return text
        if text in ("True", "False"):
            return text == "True"
        return None if text == "" else float(text)

    with open(Path(folder) / ROBUSTNESS_CSV, newline="") as f:
        return [{k: cell(k, v) for k, v in r.items()} for r in csv.DictReader(f)]
