"""What a result row says about itself, for every study module (no imports: the lowest of them)."""

from __future__ import annotations


def is_simulated(row: dict) -> bool:
    """Tells whether a row of results.csv or designs.csv was simulated (one that failed validation has no metrics)."""
    return row["finite"] is not None
