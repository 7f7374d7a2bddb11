"""What several test modules share: the fast fake simulator, a results folder's files, the
committed exports and the MuJoCo C vs MJX tolerances."""

import dataclasses
import time
from pathlib import Path

import numpy as np

from wallbot_mjx.engines.fold import METRICS
from wallbot_mjx.robot.design import Design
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
# full space x 0/45/90 deg, 12 s; benchmarks/results/agreement_cpu.json): no verdict differs;
# over the 80 runs that stay on the wall, speed within 4.4 % at the 95th percentile (9.7 % at
# worst, a design whose servos stall), power within 2.2 % at worst.
AGREEMENT = {"climb_speed_m_s": 0.05, "mean_power_w": 0.025}
