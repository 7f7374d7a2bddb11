"""What each end effector holds on each surface: a data-file `[effectors]` entry on a `[surfaces]`
one, resolved into the numbers `Params` carries (host-side, once per design; design.py passes the
entries, so this module reads no file).

Every effector holds with a normal force F pulling it onto the wall and slides at friction mu
times the wall's normal force, so it carries F pulled straight off the wall and mu F along it.
By its `holds_by`:
- suction (the cup): F = vacuum x area x effective-area factor (adhesion.cup_force_n, traced), mu
  the cup rubber's on the surface, the lip's leak gap from the surface's roughness;
- spines (the claw): shear capacity = spines x the surface's load per spine, pull-off a small
  fraction of it, so F = pull-off and mu = shear / F; where nothing catches, F = 0 and the hooks slide;
- magnetism (the magnet): on steel only, its pull through the paint film (the film is an air gap),
  mu of the pole face.
The effector's mass replaces the cup's; pumps and valves ride on board only with the cup.
"""

from __future__ import annotations

import numpy as np


def capacity_n(effector: dict, surface: dict) -> tuple[float, float]:
    """Returns (F, mu) of a claw or magnet entry on a surface entry.

    F is its normal holding force (what it carries pulled straight off the wall), mu its friction
    (mu F is what it carries along it).
    """
    if effector["holds_by"] == "spines":
        shear = effector["spines"] * surface["claw_spine_load_n"]
        if shear <= 0:
            return 0.0, effector["sliding_friction"]
        return effector["pull_off_fraction"] * shear, 1.0 / effector["pull_off_fraction"]
    if effector["holds_by"] == "magnetism":
        pull = (
            float(np.interp(surface["coating_mm"], effector["gap_mm"], effector["pull_n"])) if surface["steel"] else 0.0
        )
        return pull, effector["friction"]
    raise ValueError(f"effector: holds by {effector['holds_by']}; a cup's force is adhesion.cup_force_n")


def numbers(effector: dict, surface: dict, lip_gap_over_ra: float) -> dict:
    """Returns the Params entries an effector on a surface sets (design._numbers merges them last)."""
    lip_gap_um = lip_gap_over_ra * surface["ra_um"]
    if effector["holds_by"] == "suction":
        return dict(
            suction=1.0,
            friction=surface["friction"],
            lip_gap_um=lip_gap_um,
            effector_hold_n=0.0,
            effector_mass_kg=0.0,
            engage_time_s=1.0,
        )  # the cup's pump-down sets its engagement
    hold, friction = capacity_n(effector, surface)
    return dict(
        suction=0.0,
        friction=friction,
        lip_gap_um=lip_gap_um,
        effector_hold_n=hold,
        effector_mass_kg=effector["mass_kg"],
        engage_time_s=effector["engage_time_s"],
        release_tau_s=effector["release_time_constant_s"],
        # no pumps or valves on board: the effector's own holding power in the valves' place
        pump_power_w=0.0,
        pump_mass_kg=0.0,
        valve_mass_kg=0.0,
        valve_power_w=effector["hold_power_w"],
    )
