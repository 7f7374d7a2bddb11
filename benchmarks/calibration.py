"""Does `wallbot calibrate` recover hidden values of the model's estimates, with honest intervals?

Each draw: hidden values of full_torque_error_deg, friction and lip_gap_um drawn uniformly inside
their data-file ranges (one numpy generator, seeded, draw after draw); the baseline simulated with
them on MuJoCo C at 45 and 90 deg for 8 s, sampled at 50 Hz with Gaussian noise of 0.5 mm on the
travel and 0.05 A on the current (a string potentiometer's and a hall current sensor's, one
sample). A draw whose robot does not climb (falls, peels or slides down the wall) in a fitted run
or at the held-out 60 deg is drawn again (a builder calibrates with climbs; the count is kept).
Then `calibrate` from the data file's values, each 95 % interval checked against the hidden value,
and the held-out climb at 60 deg predicted on the fitted values (the overlay) against the hidden
model's climb speed and mean power, beside the data file's values' prediction.

    nice python benchmarks/calibration.py --draws 20 --out benchmarks/results/calibration.json

The JSON is rewritten after every draw (draws, the summary the docs quote, the generator's
state): `--resume` continues a run that was stopped, with the draws it would have made.

To spread the fits over the cores of a larger host: `--prepare DIR` draws only (cheap), `--from DIR --only K ...`
fits those draws, one process each, and `--merge A.json B.json ... --out X.json` joins them.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import wallbot_mjx  # noqa: F401  (CPU-safe XLA flags before JAX starts)
from wallbot_mjx import engines
from wallbot_mjx.robot.design import Design
from wallbot_mjx.study import calibrate

ESTIMATES = ("full_torque_error_deg", "friction", "lip_gap_um")
FITTED = (("wall45", 45.0, 0.0), ("wall90", 90.0, 0.0))
HELD_OUT = ("held_out60", 60.0, 0.0)
DURATION_S = 8.0  # a warm-up gait cycle and one measured cycle of the baseline (4 s); --duration-s for more
NOISE = (5e-4, 0.05)
SAMPLE_HZ = 50.0
WITHIN = 0.03  # the bar for the held-out prediction
KEYS = calibrate.PREDICTED  # climb speed and mean power
PREPARED = "prepared.json"  # --prepare's index: the setup, the draws written and the rejected count


def draw(rng: np.random.Generator, design: Design) -> dict[str, float]:
    return {name: float(rng.uniform(*calibrate.KNOBS[name].bounds(design))) for name in ESTIMATES}


def predict(design: Design, values: dict[str, float], evaluate, duration_s: float) -> dict[str, float]:
    """The held-out climb's metrics with the estimates at `values`."""
    placeholder = np.zeros(1)
    run = calibrate.Run(HELD_OUT[0], HELD_OUT[1], HELD_OUT[2], placeholder, placeholder, placeholder)
    out = calibrate.simulate(design, list(values), np.array([list(values.values())]), (run,), duration_s, evaluate)
    return {k: float(out.metrics[k][0, 0]) for k in (*KEYS, "fell", "peeled")}


def held_out_jitter(design: Design, truth: dict[str, float], evaluate, duration_s: float) -> float:
    """The standard deviation, mm/s, of the held-out climb speed over calibrate.JITTER_REPLICAS runs at
    the hidden values moved a calibrate.JITTER_STEP (calibrate.jitter_columns): the model's own
    scatter at the held-out angle, which no fit can beat."""
    bounds = np.array([calibrate.KNOBS[name].bounds(design) for name in truth])
    x = np.array(list(truth.values()))
    columns = calibrate.jitter_columns(x, bounds[:, 0], bounds[:, 1], calibrate.JITTER_REPLICAS)
    placeholder = np.zeros(1)
    run = calibrate.Run(HELD_OUT[0], HELD_OUT[1], HELD_OUT[2], placeholder, placeholder, placeholder)
    out = calibrate.simulate(design, list(truth), columns, (run,), duration_s, evaluate)
    return float(1e3 * np.std(np.asarray(out.metrics["climb_speed_m_s"])[:, 0], ddof=1))


def climbs(metrics: dict) -> bool:
    """The robot climbed: on the wall, no cup peeled, it went up."""
    return not (np.any(metrics["fell"]) or np.any(metrics["peeled"])) and bool(np.all(metrics["climb_speed_m_s"] > 0))


def one(design: Design, truth: dict[str, float], measured, evaluate, duration_s: float) -> dict:
    started = time.perf_counter()
    cal = calibrate.calibrate(design, measured, list(ESTIMATES), evaluate)
    seconds = time.perf_counter() - started
    fitted = {e.name: e.value for e in cal.estimates}
    nominal = {e.name: e.nominal for e in cal.estimates}
    truth_60, fit_60, nominal_60 = (predict(design, v, evaluate, duration_s) for v in (truth, fitted, nominal))
    error = lambda got: {k: abs(got[k] / truth_60[k] - 1.0) for k in KEYS}
    at_60 = [p for p in cal.predictions if p.inclination_deg == HELD_OUT[1] and p.climbs]
    interval = {k: [v - h, v + h] for p in at_60 for k, v, h in zip(KEYS, p.value, p.half_width)}
    # mm/s: near a stall 3 % is a few um/s
    return {
        "truth": truth,
        "fitted": fitted,
        "interval_95": {e.name: list(e.interval) for e in cal.estimates},
        "identified": {e.name: e.identified for e in cal.estimates},
        "covered": {e.name: bool(e.interval[0] <= truth[e.name] <= e.interval[1]) for e in cal.estimates},
        "correlation": np.round(cal.correlation, 3).tolist(),
        "reproduces": cal.reproduces,
        "runs": {r.name: [round(r.travel_rms, 3), round(r.current_rms, 3)] for r in cal.runs},
        "held_out_truth": truth_60,
        "held_out_fitted": fit_60,
        "held_out_nominal": nominal_60,
        "held_out_error": error(fit_60),
        "held_out_error_nominal": error(nominal_60),
        "held_out_speed_error_mm_s": 1e3 * abs(fit_60["climb_speed_m_s"] - truth_60["climb_speed_m_s"]),
        # calibrate's own prediction of the held-out climb (Calibration.predictions): {} where it has none
        "held_out_interval_95": interval,
        "held_out_in_interval": {k: bool(lo <= truth_60[k] <= hi) for k, (lo, hi) in interval.items()},
        "held_out_jitter_sd_mm_s": held_out_jitter(design, truth, evaluate, duration_s),
        "findings": list(cal.findings),
        "fit_s": round(seconds, 1),
        "engine_calls": cal.toolbox["engine_calls"],
    }


def spread(values) -> dict:
    """Median, 95th percentile and largest of `values`; NaN (a model fell at the held-out angle): infinite."""
    a = np.nan_to_num(np.asarray(values, float), nan=np.inf)
    if not a.size:  # e.g. no draw with a held-out interval
        return {"median": None, "p95": None, "max": None}
    return {
        "median": round(float(np.median(a)), 3),
        "p95": round(float(np.percentile(a, 95)), 3),
        "max": round(float(np.max(a)), 3),
    }


def summary(draws: list[dict], rejected: int) -> dict:
    pairs = [(d, n) for d in draws for n in ESTIMATES]
    identified = [(d, n) for d, n in pairs if d["identified"][n]]
    rate = lambda sel: round(sum(d["covered"][n] for d, n in sel) / len(sel), 3) if sel else None
    within = [all(d["held_out_error"][k] <= WITHIN for k in KEYS) for d in draws]
    errors = {k: np.array([d["held_out_error"][k] for d in draws]) for k in KEYS}
    nominal = {k: np.array([d["held_out_error_nominal"][k] for d in draws]) for k in KEYS}
    return {
        "draws": len(draws),
        "rejected_draws": rejected,
        "reproduced": sum(d["reproduces"] for d in draws),
        "coverage_identified": rate(identified),
        "identified_pairs": len(identified),
        "coverage_all_with_ranges": rate(pairs),
        "coverage_by_estimate": {n: rate([(d, m) for d, m in identified if m == n]) for n in ESTIMATES},
        "identified_by_estimate": {n: sum(d["identified"][n] for d in draws) for n in ESTIMATES},
        "held_out_within_3pct": sum(within),
        "held_out_error_pct": {k: spread(100 * errors[k]) for k in KEYS},
        "held_out_error_pct_nominal": {k: spread(100 * nominal[k]) for k in KEYS},
        "held_out_speed_error_mm_s": spread([d["held_out_speed_error_mm_s"] for d in draws]),
        "held_out_predicted": sum(bool(d["held_out_interval_95"]) for d in draws),
        "held_out_in_interval_95": {k: sum(d["held_out_in_interval"].get(k, False) for d in draws) for k in KEYS},
        "held_out_half_width_pct": {
            k: spread(
                [
                    100 * (hi - lo) / (hi + lo)
                    for lo, hi in (d["held_out_interval_95"][k] for d in draws if d["held_out_interval_95"])
                ]
            )
            for k in KEYS
        },
        "held_out_misses": [
            {
                "truth_speed_mm_s": round(1e3 * d["held_out_truth"]["climb_speed_m_s"], 3),
                "error_pct": {k: round(100 * v, 2) for k, v in d["held_out_error"].items()},
                "speed_error_mm_s": round(d["held_out_speed_error_mm_s"], 3),
                "jitter_sd_mm_s": round(d["held_out_jitter_sd_mm_s"], 3),
                "interval_95_mm_s": [round(1e3 * v, 3) for v in d["held_out_interval_95"].get("climb_speed_m_s", [])],
            }
            for d, ok in zip(draws, within)
            if not ok
        ],
        "held_out_jitter_sd_mm_s": spread([d["held_out_jitter_sd_mm_s"] for d in draws]),
        "fit_s_median": float(np.median([d["fit_s"] for d in draws])),
    }


def accepted(args, design: Design, evaluate, rng_state=None):
    """Yields (draw, generator) draw after draw: draw (truth, measured) where the robot climbs, else None.

    rng_state: where a stopped run's generator was (--resume), or None for args.seed's start.
    """
    rng = np.random.default_rng(args.seed)
    if rng_state is not None:
        rng.bit_generator.state = rng_state
    while True:
        truth = draw(rng, design)
        measured, metrics = calibrate.synthesize(
            design, truth, list(FITTED), args.duration_s, NOISE, rng, evaluate, SAMPLE_HZ
        )
        if climbs(metrics) and climbs(predict(design, truth, evaluate, args.duration_s)):
            yield (truth, measured), rng
        else:
            print(f"draw {truth}: does not climb, drawn again", flush=True)
            yield None, rng


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--engine", default="mujoco_c")
    parser.add_argument(
        "--duration-s", type=float, default=DURATION_S, help="seconds of each fitted and held-out climb"
    )
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/calibration.json"))
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out: its draws, rejected draws and the generator's state",
    )
    parser.add_argument(
        "--prepare", type=Path, metavar="DIR", help="only draw: each draw's measured folder and truth into DIR"
    )
    parser.add_argument(
        "--from", dest="prepared", type=Path, metavar="DIR", help="fit the draws --prepare wrote in DIR"
    )
    parser.add_argument("--only", type=int, nargs="+", help="with --from: these draws (0-based)")
    parser.add_argument("--merge", type=Path, nargs="+", help="join these --from runs' JSON into --out")
    args = parser.parse_args()
    setup = {
        "estimates": ESTIMATES,
        "fitted_runs": FITTED,
        "held_out": HELD_OUT,
        "duration_s": args.duration_s,
        "noise_travel_m_current_a": NOISE,
        "sample_hz": SAMPLE_HZ,
        "seed": args.seed,
        "engine": args.engine,
    }
    if args.merge:
        parts = [json.loads(f.read_text()) for f in args.merge]
        draws = sorted((d for part in parts for d in part["draws"]), key=lambda d: d["draw"])
        save(args.out, parts[0]["setup"], draws, parts[0]["summary"]["rejected_draws"], None)
        print(json.dumps(summary(draws, parts[0]["summary"]["rejected_draws"]), indent=1))
        return
    evaluate = engines.choose(args.engine)
    design = Design.baseline()
    if args.prepared:
        prepared = json.loads((args.prepared / PREPARED).read_text())
        draws = []
        for k in args.only or range(prepared["draws"]):
            folder = args.prepared / f"draw_{k:02d}"
            truth = json.loads((folder / "truth.json").read_text())
            draws.append({"draw": k, **one(design, truth, calibrate.read_measured(folder), evaluate, args.duration_s)})
            report(draws[-1])
            save(args.out, {**prepared["setup"], **setup}, draws, prepared["rejected"], None)
        print(json.dumps(summary(draws, prepared["rejected"]), indent=1))
        return
    draws, rejected, rng_state = [], 0, None
    if args.resume:
        done = json.loads(args.out.read_text())
        if json.loads(json.dumps(setup)) != done["setup"]:
            raise SystemExit(f"{args.out}: another setup ({done['setup']}); run without --resume")
        draws, rejected, rng_state = done["draws"], done["summary"]["rejected_draws"], done["rng_state"]
    stream = accepted(args, design, evaluate, rng_state)
    while len(draws) < args.draws:
        got, rng = next(stream)
        if got is None:
            rejected += 1
            continue
        truth, measured = got
        k = len(draws)
        if args.prepare:
            folder = calibrate.write_measured(args.prepare / f"draw_{k:02d}", measured)
            (folder / "truth.json").write_text(json.dumps(truth) + "\n")
            draws.append(k)
            (args.prepare / PREPARED).write_text(
                json.dumps({"setup": setup, "draws": len(draws), "rejected": rejected}, indent=1) + "\n"
            )
            continue
        draws.append({"draw": k, **one(design, truth, measured, evaluate, args.duration_s)})
        report(draws[-1])
        save(args.out, setup, draws, rejected, rng)
    if not args.prepare:
        print(json.dumps(summary(draws, rejected), indent=1))


def report(d: dict) -> None:
    print(
        f"draw {d['draw']}: truth {d['truth']} fitted {d['fitted']} covered {d['covered']} identified "
        f"{d['identified']} held-out error {d['held_out_error']} in its interval {d['held_out_in_interval']} "
        f"({d['fit_s']} s)",
        flush=True,
    )


def save(out: Path, setup: dict, draws: list[dict], rejected: int, rng: np.random.Generator | None) -> None:
    """Writes the run so far: its setup, summary, draws and the generator's state (--resume reads them;
    None for a run of prepared draws)."""
    state = {"setup": setup, "summary": summary(draws, rejected), "draws": draws}
    if rng is not None:
        state["rng_state"] = rng.bit_generator.state
    out.write_text(json.dumps(state, indent=1) + "\n")


if __name__ == "__main__":
    main()
