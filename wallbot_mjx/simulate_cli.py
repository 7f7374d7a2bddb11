"""`wallbot simulate`: one design at one or more inclinations; a table, metrics.json and plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from wallbot_mjx import metrics
from wallbot_mjx.design import Design, parse_overrides
from wallbot_mjx.rollout import RunConfig
from wallbot_mjx.simulate import simulate

TRACE_EVERY = 10  # one plot point per 20 ms
TABLE = ("climb_speed_m_s", "mean_power_w", "servo_power_w", "energy_per_m_j", "slip_m", "fell", "peeled",
         "peak_torque_ratio", "min_adhesion_margin", "endurance_s")


def add_arguments(parser):
    parser.add_argument("--design", type=Path, help="design TOML ([design] table); default: the baseline")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="override design fields")
    parser.add_argument("--inclination", nargs="+", type=float, default=[90.0],
                        help="climb angles in degrees: 0 floor, 90 vertical wall, 180 ceiling")
    parser.add_argument("--duration", type=float, default=12.0, help="simulated seconds")
    parser.add_argument("--hold", action="store_true", help="all cups attached, no gait: report the drift")
    parser.add_argument("--out", type=Path, default=Path("results/simulate"))


def validate_inclinations(angles) -> list[float]:
    for angle in angles:
        if not 0.0 <= angle <= 180.0:
            raise ValueError(f"inclination: {angle} is outside [0, 180] degrees")
    return list(angles)


def main(args) -> int:
    design = Design.from_toml(args.design) if args.design else Design.baseline()
    design = Design.from_dict(parse_overrides(args.set), base=design)
    angles = validate_inclinations(args.inclination)
    if args.duration <= 0:
        raise ValueError(f"duration: must be > 0, got {args.duration}")
    out, trace = simulate(design, angles, RunConfig(duration_s=args.duration, hold=args.hold,
                                                    trace_every=TRACE_EVERY))
    rows = metrics.records(out, angles, design)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "metrics.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(_table(rows))
    plot_traces(trace, angles, args.out)
    print(f"wrote {args.out / 'metrics.json'} and plots in {args.out}")
    return 0


def _table(rows) -> str:
    head = ["incl_deg"] + list(TABLE)
    lines = ["  ".join(f"{h:>14}" for h in head)]
    for row in rows:
        cells = [row["inclination_deg"]] + [row[k] for k in TABLE]
        lines.append("  ".join(f"{cell(c):>14}" for c in cells))
    return "\n".join(lines)


def cell(value) -> str:
    if value is None:
        return "inf"
    if isinstance(value, bool):
        return str(value)
    return f"{value:.4g}"


def plot_traces(trace, angles, out: Path) -> None:
    """Body height (up-slope travel), power and cup states over time, one figure per quantity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = trace.time_s[0]
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, angle in enumerate(angles):
        ax.plot(t, 1e3 * (trace.body_pos[i, :, 1] - trace.body_pos[i, 0, 1]), label=f"{angle:g}°")
    ax.set(xlabel="time (s)", ylabel="body travel up-slope (mm)", title="Body height along the wall")
    ax.legend()
    fig.savefig(out / "body_height.png", dpi=120, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    for i, angle in enumerate(angles):
        ax.plot(t, trace.power_w[i], label=f"{angle:g}°")
    ax.set(xlabel="time (s)", ylabel="electrical power (W)", title="Power drawn from the battery")
    ax.legend()
    fig.savefig(out / "power.png", dpi=120, bbox_inches="tight")
    plt.close(fig)

    fig, axes = plt.subplots(len(angles), 1, figsize=(7, 2.2 * len(angles)), squeeze=False, sharex=True)
    for i, angle in enumerate(angles):
        ax = axes[i, 0]
        for leg in range(trace.vacuum.shape[-1]):
            ax.plot(t, trace.vacuum[i, :, leg], label=f"cup {leg} vacuum")
        ax.plot(t, trace.attached[i].sum(-1) / 4.0, "k--", lw=1, label="attached cups / 4")
        ax.set(ylabel="fraction", title=f"Cup states at {angle:g}°", ylim=(-0.05, 1.05))
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7, ncol=5, loc="lower left")
    fig.savefig(out / "cups.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    np.savez_compressed(out / "trace.npz", **{k: np.asarray(v) for k, v in trace._asdict().items()})
