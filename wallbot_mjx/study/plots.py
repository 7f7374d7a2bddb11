"""A sweep's figures (PNG, matplotlib's Agg renderer, no display needed) in results/<name>/plots/.

speed_vs_angle.png, power_vs_angle.png  the baseline and the top designs against the climb
    angle (the paper's Figs. 13 and 14); crosses mark angles where a constraint broke
pareto.png  feasible designs in the two objectives (speed x power, or x climb height per
    charge; a mission's time x energy), coloured by mass, the front joined
speed_by_parameter.png, power_by_parameter.png  each varied field against the objectives
    (a mission: time_by_parameter.png, energy_by_parameter.png, and legs.png, each leg's time
    for the baseline and the front's best)

A robot that fell has no meaningful speed (it is the speed of its fall), so designs and
angles where it fell are left out of the figures; the legends count them.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from wallbot_mjx.study import files, pareto

if TYPE_CHECKING:  # for annotations: a config is read by field, never built here
    from wallbot_mjx.study.config import SweepConfig

TOP_DESIGNS = 5
OBJECTIVE_AXES = {"climb_speed_m_s": ("climb speed (mm/s)", 1e3), "mean_power_w": ("mean power (W)", 1.0),
                  "climb_height_per_charge_m": ("climb height per charge (m)", 1.0),
                  "mission_time_s": ("mission time (s)", 1.0), "mission_energy_j": ("mission energy (kJ)", 1e-3)}


def write_all(folder: Path, rows: list[dict], table: list[dict], config: SweepConfig) -> None:
    """Every figure of the sweep; rows are the typed rows of results.csv, table those of designs.csv."""
    top = [d["design_id"] for d in pareto.front(table, config.objectives) if d["design_id"] != 0][:TOP_DESIGNS]
    if config.mission:
        _save(folder / "legs.png", legs(rows, [0, *top], config))
        panels = (("mission_time_s", "time_by_parameter"), ("mission_energy_j", "energy_by_parameter"))
    else:
        for metric, name in (("climb_speed_m_s", "speed_vs_angle"), ("mean_power_w", "power_vs_angle")):
            _save(folder / f"{name}.png", versus_angle(rows, [0, *top], metric))
        panels = (("climb_speed_m_s", "speed_by_parameter"), ("mean_power_w", "power_by_parameter"))
    _save(folder / "pareto.png", front(table, config.objectives))
    for metric, name in panels:
        _save(folder / f"{name}.png", by_parameter(table, config, metric))


def legs(rows: list[dict], design_ids: list[int], config: SweepConfig) -> Figure:
    """Each mission leg's time for the given designs, side by side (a leg never finished: no bar)."""
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    names = [leg.name for leg in config.mission]
    width = 0.8 / max(len(design_ids), 1)
    for k, design_id in enumerate(design_ids):
        mine = sorted((r for r in rows if r["design_id"] == design_id and r["finite"] is not None),
                      key=lambda r: r["leg"])
        if mine:
            times = [r["leg_time_s"] if np.isfinite(r["leg_time_s"]) else np.nan for r in mine]
            ax.bar(np.arange(len(mine)) + k * width, times, width,
                   label="baseline" if design_id == 0 else f"design {design_id}")
    ax.set_xticks(np.arange(len(names)) + width * (len(design_ids) - 1) / 2, names, fontsize=8, rotation=10)
    ax.set(ylabel="leg time (s)", title="mission legs: the baseline and the front's best")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    return fig


def versus_angle(rows: list[dict], design_ids: list[int], metric: str) -> Figure:
    label, scale = OBJECTIVE_AXES[metric]
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    for design_id in design_ids:
        mine = [r for r in rows if r["design_id"] == design_id and r["finite"] is not None]
        if not mine:
            continue
        angles = np.array([r["inclination_deg"] for r in mine])
        values = np.array([np.nan if r["fell"] else r[metric] for r in mine]) * scale
        order = np.argsort(angles)
        style = dict(color="black", linestyle="--") if design_id == 0 else {}
        line, = ax.plot(angles[order], values[order], marker="o", label="baseline" if design_id == 0 else
                        f"design {design_id}", **style)
        broken = np.array([not r["feasible"] for r in mine])
        ax.plot(angles[broken], values[broken], "x", color=line.get_color(), markersize=10)
    ax.set(xlabel="climb angle (deg): 0 floor, 90 wall", ylabel=label,
           title=f"{label.split(' (')[0]} vs climb angle: baseline and the front's fastest")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def front(table: list[dict], objectives: dict[str, str]) -> Figure:
    """Feasible designs in the first objective x the second, the front joined."""
    first, second = objectives
    (xlabel, xscale), (label, scale) = OBJECTIVE_AXES[first], OBJECTIVE_AXES[second]
    fig = Figure(figsize=(6, 4.5), layout="constrained")
    ax = fig.add_subplot()
    feasible = [d for d in table if d["feasible"]]
    others = [d for d in table if not d["feasible"] and _on_wall(d)]
    if others:
        ax.scatter([d[first] * xscale for d in others], [d[second] * scale for d in others],
                   marker="x", color="0.75", label=f"infeasible ({_fell_count(table)} that fell not shown)")
    if feasible:
        dots = ax.scatter([d[first] * xscale for d in feasible], [d[second] * scale for d in feasible],
                          c=[d["mass_kg"] for d in feasible], cmap="viridis", edgecolor="k", linewidth=0.3)
        fig.colorbar(dots, ax=ax, label="mass (kg)")
        best = pareto.front(table, objectives)
        ax.plot([d[first] * xscale for d in best], [d[second] * scale for d in best], "-", color="C3",
                label="Pareto front")
    else:
        ax.text(0.5, 0.5, "no feasible design", transform=ax.transAxes, ha="center")
    baseline = next(d for d in table if d["design_id"] == 0)
    if _on_wall(baseline):
        ax.plot(baseline[first] * xscale, baseline[second] * scale, "s", mfc="none", mec="k",
                markersize=10, label="baseline")
    better = {"climb_speed_m_s": "faster is right", "mission_time_s": "faster is left",
              "mean_power_w": "cheaper is down", "mission_energy_j": "cheaper is down",
              "climb_height_per_charge_m": "farther is up"}
    ax.set(xlabel=xlabel, ylabel=label, title=f"designs: {better[first]}, {better[second]}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def by_parameter(table: list[dict], config: SweepConfig, metric: str) -> Figure:
    """One panel per varied field: the metric of every simulated design against the field."""
    label, scale = OBJECTIVE_AXES[metric]
    fields = config.varied
    cols = min(4, len(fields))
    rows = -(-len(fields) // cols)
    fig = Figure(figsize=(3.2 * cols, 2.6 * rows), layout="constrained")
    simulated = [d for d in table if _on_wall(d)]
    for k, field in enumerate(fields):
        ax = fig.add_subplot(rows, cols, k + 1)
        names = config.choices.get(field)
        for feasible, style in ((False, dict(marker="x", color="0.7")), (True, dict(marker="o", color="C0"))):
            group = [d for d in simulated if d["feasible"] == feasible]
            x = [names.index(d[field]) if names else d[field] for d in group]
            ax.plot(x, [d[metric] * scale for d in group], linestyle="none", markersize=4,
                    label="feasible" if feasible else f"infeasible ({_fell_count(table)} that fell not shown)",
                    **style)
        if names:
            ax.set_xticks(range(len(names)), names, fontsize=7, rotation=15)
            ax.set_xlim(-0.5, len(names) - 0.5)
        ax.set_xlabel(field, fontsize=8)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    fig.axes[0].legend(fontsize=7)
    fig.suptitle(f"{label.split(' (')[0]} by design parameter ({config.aggregate} over inclinations)")
    return fig


def _on_wall(design: dict) -> bool:
    """Simulated, and stayed on the wall at every angle."""
    return bool(design["finite"]) and not design["fell"]


def _fell_count(table: list[dict]) -> int:
    return sum(1 for d in table if d["finite"] is not None and not _on_wall(d))


def _save(path: Path, fig: Figure) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    files.write_atomic(path, buffer.getvalue())


def write_traces(trace, angles, out: Path) -> None:
    """`wallbot simulate`'s figures: body height (up-slope travel), power and cup states over time,
    one figure per quantity, and the trace itself as trace.npz; trace leaves (n_angles, rows, ...)."""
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
