"""What several test modules share: the fast fake simulator, a results folder's files, the
committed exports and the MuJoCo C vs MJX tolerances."""

import dataclasses
import time
from pathlib import Path

import numpy as np

from wallbot_mjx.engines.fold import METRICS
from wallbot_mjx.robot import components
from wallbot_mjx.robot.design import CATEGORICAL_FIELDS, Design
from wallbot_mjx.study import config, tables

FAKE = config.parse(
    {
        "name": "fake",
        "samples": 40,
        "sampler": "sobol",
        "inclinations_deg": [0, 45, 90],
        "duration_s": 8.0,
        "chunk_size": 16,
        # link width and wall each make valid designs alone, not together: some draws fail validation
        "design": {
            "a1_m": [0.05, 0.09],
            "link_width_m": [0.012, 0.03],
            "link_wall_m": [0.001, 0.0095],
            "cup_diameter_m": [0.02, 0.05],
            "stride_m": [0.02, 0.06],
            "material": ["aluminium_6061", "carbon_fibre"],
        },
    }
)
NAN_ABOVE_A1_M = 0.086  # fake_evaluate goes NaN for longer links, as a diverging rollout would
UNMEASURED_ABOVE_CUP_M = 0.048  # ... and its gait cycle outlasts the run for larger cups


def fake_evaluate(designs, inclinations_deg, cfg, calls=None, delay_s=0.0):
    """simulate_batch's signature and output, in microseconds: climbing slows and costs more
    with the angle and the mass; a cup too small for the mass slips off steep walls."""
    if calls is not None:
        calls.append([dataclasses.asdict(d) for d in designs])
    time.sleep(delay_s)
    n, angle = len(designs), np.radians(np.asarray(inclinations_deg, float))[None, :]
    col = lambda f: np.array([getattr(d, f) for d in designs], float)[:, None]
    mass = 1.6 + 0.3 * np.array([d.material == "aluminium_6061" for d in designs], float)[:, None]
    cup_force = col("vacuum_kpa") * 1e3 * np.pi * (col("cup_diameter_m") / 2) ** 2 * 0.8
    margin = 3 * cup_force * 0.6 / (mass * 9.8 * np.sin(angle) + 1e-3)  # 0.6: the default surface's friction
    speed = col("stride_m") / col("period_s") * (1 - 0.5 * np.sin(angle) * mass / 2)
    power = 16 + 12 * np.sin(angle) * mass + 300 * speed
    out = {m: np.zeros((n, angle.size), np.float32) for m in METRICS}
    out.update(
        climb_speed_m_s=speed,
        mean_power_w=power,
        min_adhesion_margin=np.minimum(margin, 100.0),
        peak_torque_ratio=0.3 + 0.3 * np.sin(angle) * mass + 0 * speed,
        mass_kg=mass + 0 * angle,
        fell=margin < 1.0,
        peeled=margin < 1.2,
        reachable=np.ones((n, angle.size), bool),
        measured_s=np.where(col("cup_diameter_m") > UNMEASURED_ABOVE_CUP_M, 0.0, 8.0) + 0 * angle,
        # the limits from practice, all within their defaults: only the margin above decides
        min_shear_margin=np.full((n, angle.size), 100.0),
        min_pull_off_margin=np.full((n, angle.size), 100.0),
        rms_torque_ratio=0.5 + 0 * speed,
        regulator_peak_ratio=0.5 + 0 * speed,
        regulator_continuous_ratio=0.5 + 0 * speed,
        battery_current_ratio=0.1 + 0 * speed,
        climb_height_per_charge_m=3600.0 * speed,
    )
    diverged = (col("a1_m") > NAN_ABOVE_A1_M) & (angle >= 0)
    out = {m: np.where(diverged, np.nan, v).astype(np.float32) if m not in tables.FLAGS else v for m, v in out.items()}
    out["finite"] = ~diverged
    out["fell"] = out["fell"] | diverged
    out["min_attached_cups"] = np.full((n, angle.size), 3, np.int32)
    return out, None


def final_files(folder: Path) -> dict:
    """Every file of a results folder but the run's records (the manifest, chunks/*.json: their
    timings and nodes differ), by relative path."""
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "manifest.json" and not (p.parent.name == "chunks" and p.suffix == ".json")
    }


MODELS = Path(__file__).parents[1] / "models"
BASELINE_FOLDER = MODELS / "baseline"
# The fastest design on the front of an ES search of `sweeps/quick.toml` (seed 0), exported with
# `wallbot export --pareto .../pareto.csv --row 0 --out models/quick_search`.
SEARCHED_FOLDER = MODELS / "quick_search"
CARBON = Design.baseline().replace(material="carbon_fibre", a1_m=0.06, a2_m=0.06)
DURATION_S = 12.0  # 3 gait cycles: one of warm-up, two measured (the export's default)
# MuJoCo C vs MJX, relative. Measured on the engine-agreement panel (32 Sobol designs over the
# full space x 0/45/90 deg, 12 s; benchmarks/results/agreement_cpu.json): over the 80 runs that
# stay on the wall in both, speed within 3.3-5.2 % at the 95th percentile (10-15 % at worst, designs
# whose servos stall), power within 2.2-3.4 % at worst, in its runs at commits 22bfb72 and 3d40dde
# (docs/engines.md).
AGREEMENT = {"climb_speed_m_s": 0.05, "mean_power_w": 0.035}


# Sensible ranges around the baseline for every numeric design field; all give valid designs
# (vacuum below every pump's maximum, tube wall below half the width).
RANGES = {
    "a1_m": (0.05, 0.09),
    "a2_m": (0.05, 0.09),
    "a3_m": (0.04, 0.06),
    "a4_m": (0.05, 0.07),
    "approach_angle_deg": (45.0, 75.0),
    "standoff_m": (0.06, 0.08),
    "reach_fraction": (0.4, 0.8),
    "body_length_m": (0.16, 0.24),
    "body_width_m": (0.11, 0.17),
    "body_thickness_m": (0.003, 0.006),
    "link_width_m": (0.015, 0.025),
    "link_wall_m": (0.001, 0.003),
    "cup_diameter_m": (0.03, 0.06),
    "cup_height_m": (0.008, 0.016),
    "vacuum_kpa": (30.0, 60.0),
    "cup_area_factor": (0.6, 0.9),
    "n_pumps": (1, 4),
    "payload_kg": (0.0, 0.3),
    "stride_m": (0.02, 0.06),
    "period_s": (3.0, 6.0),
    "lift_height_m": (0.01, 0.03),
    "attach_dwell_s": (0.2, 0.4),
    "release_dwell_s": (0.1, 0.2),
    "cup_press_m": (0.0, 0.002),
    "foothold_feedback": (0.0, 1.0),  # gait only: no model field
    "heading_deg": (-180.0, 180.0),
    "turn_deg_s": (-5.0, 5.0),  # gait only, as is the obstacle (a flat wall here):
    "obstacle_height_m": (0.0, 0.03),
    "obstacle_width_m": (0.0, 0.05),
    "obstacle_at_m": (0.1, 0.5),
}

# (rtol, atol) per field the builder sets. Both sides start from the same float32 Params and
# model.py evaluates mass.py / ik.py in float32 too (jnp without x64), so what is left is
# float32 rounding order against MuJoCo's float64 storage and derivations.
SPEC = (1e-6, 1e-9)  # the same float32 formulas: a few ulp (1.2e-7 each); atol for zeros that come out 1e-10
ANGLES = (0.0, 2e-6)  # IK angles (|x| < 6 rad, float32 ulp <= 4.8e-7) jitted here, op by op in model.py:
# arctan2/arcsin differ by a few ulp between the two; observed 9.5e-7
SUMS = (1e-5, 1e-8)  # sums of float32 products over the tree (CRB, subtree masses): observed < 3e-6
# relative; atol: the CRB takes inertias about the tree's centre of mass, ~0.2 m from the feet, where
# a 0.19 kg magnet is ~8e-3 kg m^2 that cancels to its ball joint's 1.3e-4: ~3e-9 left (observed 2.6e-9)
INVERSE = (1e-4, 0.0)  # through M^-1 at qpos0: cond(M) ~ 2e4 bounds the float32 error by ~1e-3; observed
# < 3e-6, so 1e-4 has margin yet catches a wrong formula (not averaging the free joint's dofs moves
# them by 5-30 %, a missing cup armature by orders of magnitude)


def random_designs(n: int, seed: int) -> list[Design]:
    rng = np.random.default_rng(seed)
    designs = []
    for _ in range(n):
        values = {
            k: (int(rng.integers(lo, hi + 1)) if isinstance(lo, int) else float(rng.uniform(lo, hi)))
            for k, (lo, hi) in RANGES.items()
        }
        # an obstacle adds scene geometry (a topology the MJX template lacks: MJX refuses it)
        values.update({k: str(rng.choice(components.choices(k))) for k in CATEGORICAL_FIELDS if k != "obstacle"})
        designs.append(Design.from_dict(values))
    return designs
