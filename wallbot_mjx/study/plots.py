"""A sweep's figures (PNG, matplotlib's Agg renderer, no display needed) in results/<name>/plots/.

speed_vs_angle.png, power_vs_angle.png  the baseline and the top designs against the climb
    angle (the paper's Figs. 13 and 14); crosses mark angles where a constraint broke
pareto.png  the designs in the two objectives (speed x power, or x climb height per charge; a
    mission's time x energy): the feasible ones coloured by mass, the front joined and its design
    IDs labelled, the infeasible ones marked by the constraint that rules them out (REASONS), the
    baseline boxed; beside the mean over the angles, a panel per angle (feasible there or not)
speed_by_parameter.png, power_by_parameter.png  each varied field, in its unit, against the
    objectives (a mission: time_by_parameter.png, energy_by_parameter.png, and legs.png, each
    leg's time for the baseline and the front's best)

A robot that fell has no speed and no power (its run has none: fold.WINDOW_METRICS), so designs
and angles where it fell are left out of the figures; the legends count them. The rows given
are simulated ones (tables.is_simulated): a design that failed validation has no figure.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from wallbot_mjx.engines.fold import HOLD_SETTLE_S
from wallbot_mjx.study import files, pareto

if TYPE_CHECKING:  # for annotations: a config is read by field, never built here
    from wallbot_mjx.study.config import SweepConfig

TOP_DESIGNS = 5
LEG_NAMES = ("front-right", "front-left", "rear-left", "rear-right")  # geometry.LEG_SIGNS' order
OBJECTIVE_AXES = {"climb_speed_m_s": ("climb speed (mm/s)", 1e3), "mean_power_w": ("mean power (W)", 1.0),
                  "climb_height_per_charge_m": ("climb height per charge (m)", 1.0),
                  "mission_time_s": ("mission time (s)", 1.0), "mission_energy_j": ("mission energy (kJ)", 1e-3)}
# An infeasible design is marked by the first of these groups its reason names (config.Constraints'
# names): what rules it out, from the most basic failure down. (group, constraint names, marker, colour)
REASONS = (
    ("peeled", ("peeled",), "v", "C3"),
    ("adhesion margin", ("adhesion margin", "shear margin", "pull-off margin"), "x", "C1"),
    ("servo torque", ("stalled", "servo rms torque", "servo time above rating"), "+", "C4"),
    ("current", ("regulator peak current", "regulator continuous current", "battery current"), "s", "C5"),
    ("out of reach", ("unreachable",), "^", "C6"),
    ("other", (), "d", "0.5"),
)
# Field units for the axes: a field's unit suffix -> (unit shown, scale); the link names the paper's.
UNITS = {"_m": ("mm", 1e3), "_s": ("s", 1.0), "_deg": ("°", 1.0), "_deg_s": ("°/s", 1.0), "_kg": ("kg", 1.0),
         "_kpa": ("kPa", 1.0)}


def write_all(folder: Path, rows: list[dict], table: list[dict], config: SweepConfig) -> None:
    """Every figure of the sweep; rows are the typed, simulated rows of results.csv, table those of designs.csv."""
    top = [d["design_id"] for d in pareto.front(table, config.objectives) if d["design_id"] != 0][:TOP_DESIGNS]
    if config.mission:
        _save(folder / "legs.png", legs(rows, [0, *top], config))
        panels = (("mission_time_s", "time_by_parameter"), ("mission_energy_j", "energy_by_parameter"))
    else:
        for metric, name in (("climb_speed_m_s", "speed_vs_angle"), ("mean_power_w", "power_vs_angle")):
            _save(folder / f"{name}.png", versus_angle(rows, [0, *top], metric))
        panels = (("climb_speed_m_s", "speed_by_parameter"), ("mean_power_w", "power_by_parameter"))
    _save(folder / "pareto.png", front(table, config, [] if config.mission else rows))
    for metric, name in panels:
        _save(folder / f"{name}.png", by_parameter(table, config, metric))


def legs(rows: list[dict], design_ids: list[int], config: SweepConfig) -> Figure:
    """Each mission leg's time for the given designs, side by side (a leg never finished: no bar)."""
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    names = [leg.name for leg in config.mission]
    width = 0.8 / max(len(design_ids), 1)
    for k, design_id in enumerate(design_ids):
        mine = sorted((r for r in rows if r["design_id"] == design_id), key=lambda r: r["leg"])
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
        mine = [r for r in rows if r["design_id"] == design_id]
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


def front(table: list[dict], config: SweepConfig, rows: list[dict]) -> Figure:
    """The designs in the first objective x the second: the mean over the angles (designs.csv's
    `table`) on top and, given results.csv's `rows`, a panel per angle below it."""
    angles = sorted({r["inclination_deg"] for r in rows})
    cols = max(len(angles), 1)
    fig = Figure(figsize=(max(7.0, 4.0 * cols), 5.0 + 3.6 * bool(angles)), layout="constrained")
    grid = fig.add_gridspec(1 + bool(angles), cols, height_ratios=[1.5, 1.0][: 1 + bool(angles)])
    axes = [fig.add_subplot(grid[0, :])] + [fig.add_subplot(grid[1, k]) for k in range(len(angles))]
    best = pareto.front(table, config.objectives)
    masses = [d["mass_kg"] for d in [*table, *rows] if d["feasible"] and _on_wall(d)]
    norm = (min(masses), max(masses)) if masses else (0.0, 1.0)
    dots = _objective_panel(axes[0], table, config.objectives, best, f"{config.aggregate} over the angles", norm)
    for ax, angle in zip(axes[1:], angles):
        at = [r for r in rows if r["inclination_deg"] == angle]
        _objective_panel(ax, at, config.objectives, [], f"at {angle:g}° (circled: the front's designs)", norm,
                         {d["design_id"] for d in best})
    if dots is not None:
        fig.colorbar(dots, ax=axes[0], label="mass (kg) of a feasible design", pad=0.01)
    first, second = config.objectives
    better = {"climb_speed_m_s": "faster is right", "mission_time_s": "faster is left",
              "mean_power_w": "cheaper is down", "mission_energy_j": "cheaper is down",
              "climb_height_per_charge_m": "farther is up"}
    fell = sum(1 for d in table if not _on_wall(d))
    fig.suptitle(f"Designs: {better[first]}, {better[second]}; numbers: the Pareto front's design IDs"
                 + (f"; {fell} that fell at some angle not shown" if fell else ""), fontsize=11)
    legend = {}
    for ax in axes:  # every marker any panel uses, once
        for handle, label in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(label, handle)
    axes[0].legend(legend.values(), legend.keys(), fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                   borderaxespad=0)
    return fig


def _objective_panel(ax, points: list[dict], objectives: dict[str, str], best: list[dict], title: str,
                     norm: tuple[float, float], marked: set = frozenset()):
    """One panel of `front`: points (designs or one angle's rows) on the wall, feasible coloured by
    mass, infeasible by REASONS; `best` joined and its IDs labelled; `marked` IDs circled (the
    front of the mean, on an angle's panel); norm: the mass colour scale's (min, max). Returns the
    feasible points' scatter (for a colour bar)."""
    (first, (xlabel, xscale)), (second, (ylabel, yscale)) = ((k, OBJECTIVE_AXES[k]) for k in objectives)
    on_wall = [d for d in points if _on_wall(d)]

    def xy(group):
        return [d[first] * xscale for d in group], [d[second] * yscale for d in group]

    for name, reasons, marker, colour in REASONS:
        group = [d for d in on_wall if not d["feasible"] and _reason_group(d["reason"]) == name]
        if group:
            ax.scatter(*xy(group), marker=marker, color=colour, s=22, linewidth=1, label=f"infeasible: {name}")
    feasible = [d for d in on_wall if d["feasible"]]
    dots = ax.scatter(*xy(feasible), c=[d["mass_kg"] for d in feasible], cmap="viridis", vmin=norm[0], vmax=norm[1],
                      edgecolor="k", linewidth=0.3, s=30, zorder=3, label="feasible") if feasible else None
    if best:
        ax.plot(*xy(best), "-", color="C3", zorder=2, label="Pareto front")
        for d in best:
            ax.annotate(str(d["design_id"]), (d[first] * xscale, d[second] * yscale), textcoords="offset points",
                        xytext=(4, 4), fontsize=8, color="C3")
    circled = [d for d in on_wall if d["design_id"] in marked]
    if circled:
        ax.scatter(*xy(circled), s=110, facecolor="none", edgecolor="C3", zorder=4)
        for d in circled:
            ax.annotate(str(d["design_id"]), (d[first] * xscale, d[second] * yscale), textcoords="offset points",
                        xytext=(5, 5), fontsize=8, color="C3")
    baseline = [d for d in on_wall if d["design_id"] == 0]
    if baseline:
        ax.scatter(*xy(baseline), marker="s", s=120, facecolor="none", edgecolor="k", zorder=4,
                   label="baseline (design 0)" + ("" if baseline[0]["feasible"] else ", infeasible"))
    if not feasible:
        ax.text(0.5, 0.5, "no feasible design", transform=ax.transAxes, ha="center")
    ax.set(xlabel=xlabel, ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    return dots


def _reason_group(reason: str) -> str:
    """The REASONS group of an infeasible design's reason ('servo rms torque at 0, 45 deg; shear margin at 90 deg')."""
    broken = {part.split(" at ")[0].split(" on legs ")[0] for part in reason.split("; ")}
    return next((name for name, names, _, _ in REASONS if broken & set(names)), REASONS[-1][0])


def field_label(field: str) -> tuple[str, float]:
    """(axis label with its unit, scale from the field's SI value): 'a1_m' -> ('link a1 (mm)', 1e3)."""
    for suffix in sorted(UNITS, key=len, reverse=True):
        if field.endswith(suffix):
            unit, scale = UNITS[suffix]
            name = field[: -len(suffix)]
            break
    else:
        unit, scale, name = "", 1.0, field
    name = f"link {name}" if name in ("a1", "a2", "a3", "a4") else name.replace("_", " ")
    return (f"{name} ({unit})" if unit else name), scale


def by_parameter(table: list[dict], config: SweepConfig, metric: str) -> Figure:
    """One panel per varied field: the metric of every design on the wall against the field, in its unit."""
    label, scale = OBJECTIVE_AXES[metric]
    fields = config.varied
    cols = min(4, len(fields))
    rows = -(-len(fields) // cols)
    fig = Figure(figsize=(3.3 * cols, 2.5 * rows + 0.9), layout="constrained")
    simulated = [d for d in table if _on_wall(d)]
    for k, field in enumerate(fields):
        ax = fig.add_subplot(rows, cols, k + 1)
        names = config.choices.get(field)
        xlabel, xscale = (field.replace("_", " "), 1.0) if names else field_label(field)
        for feasible, style in ((False, {"marker": "x", "color": "0.65"}), (True, {"marker": "o", "color": "C0"})):
            group = [d for d in simulated if d["feasible"] == feasible]
            x = [names.index(d[field]) if names else d[field] * xscale for d in group]
            ax.plot(x, [d[metric] * scale for d in group], linestyle="none", markersize=4,
                    label="feasible" if feasible else "infeasible", **style)
        if names:
            ax.set_xticks(range(len(names)), [n.replace("_", " ") for n in names], fontsize=7)
            ax.set_xlim(-0.5, len(names) - 0.5)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.supylabel(label, fontsize=9)
    fell = sum(1 for d in table if not _on_wall(d))
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper right", ncol=2, fontsize=8)
    fig.suptitle(f"{label.split(' (')[0]} by design parameter ({config.aggregate} over the angles"
                 + (f"; {fell} design{'s' * (fell > 1)} that fell not shown)" if fell else ")"), fontsize=10)
    return fig


def _on_wall(design: dict) -> bool:
    """Stayed on the wall (at every angle, for a row of designs.csv)."""
    return bool(design["finite"]) and not design["fell"]


def _save(path: Path, fig: Figure) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    files.write_atomic(path, buffer.getvalue())


def write_traces(trace: dict, rows: list[dict], design, out: Path, hold: bool = False) -> None:
    """`wallbot simulate`'s figures, each line cut where its run fell (rows' fell_at_s): body travel
    up-slope, power, the cups' vacuum (a claw's or magnet's engagement) and attachment, and for a
    heading other than up-slope or a turn the body's path on the wall; the trace itself as
    trace.npz. trace: fold.Trace's fields, leaves (n_angles, rows, ...); rows: metrics.json's; hold:
    the run held every cup (RunConfig.hold), no gait."""
    t = np.asarray(trace["time_s"][0])
    upto = [t <= (r["fell_at_s"] if r["fell_at_s"] is not None else np.inf) for r in rows]

    def cut(values, i):  # NaN after the fall of run i: the line stops there
        return np.where(upto[i].reshape(-1, *[1] * (np.ndim(values) - 1)), values, np.nan)

    labels = [f"{r['inclination_deg']:g}°" + (f" (fell at {r['fell_at_s']:.2f} s)" if r["fell"] else "") for r in rows]
    body = np.asarray(trace["body_pos"])

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    settle = HOLD_SETTLE_S if hold else rows[0]["cycle_period_s"]
    ax.axvspan(0.0, min(settle, t[-1]), color="0.92", label="settling (not measured)" if hold else
               "warm-up cycle (not measured)")
    if design.stride_m > 0 and not hold:
        plan = 1e3 * design.stride_m / settle * np.cos(np.radians(design.heading_deg))
        ax.plot(t, plan * t, ":", color="0.4", label=f"the gait's plan, {plan:.3g} mm/s")
    for i, label in enumerate(labels):
        line, = ax.plot(t, cut(1e3 * (body[i, :, 1] - body[i, 0, 1]), i), label=label)
        if rows[i]["fell"]:
            last = np.flatnonzero(upto[i])[-1]
            ax.plot(t[last], 1e3 * (body[i, last, 1] - body[i, 0, 1]), "x", color=line.get_color(), markersize=10)
    ax.set(xlabel="time (s)", ylabel="body travel up-slope (mm)",
           title="Body travel along the wall" + (" (x: fell; the line stops there)" if any(r["fell"] for r in rows)
                                                 else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(out / "body_height.png", fig)

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.add_subplot()
    for i, label in enumerate(labels):
        ax.plot(t, cut(np.asarray(trace["power_w"][i]), i), label=label, lw=0.8)
    ax.set(xlabel="time (s)", ylabel="electrical power (W)", title="Power drawn from the battery")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(out / "power.png", fig)

    held = "vacuum" if design.effector == "suction_cup" else "engagement"
    fig = Figure(figsize=(8.5, 0.6 + 2.0 * len(rows)), layout="constrained")
    axes = fig.subplots(len(rows), 1, squeeze=False, sharex=True)[:, 0]
    for i, ax in enumerate(axes):
        for leg, name in enumerate(LEG_NAMES):
            ax.plot(t, cut(np.asarray(trace["vacuum"][i, :, leg]), i), lw=1, label=f"{name} {held}")
        ax.plot(t, cut(np.asarray(trace["attached"][i]).sum(-1) / 4.0, i), "k--", lw=1, label="attached cups / 4")
        ax.set(ylabel="fraction of full", title=f"{design.effector.replace('_', ' ')} {held} at {labels[i]}",
               ylim=(-0.05, 1.05))
        ax.title.set_fontsize(9)
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    _save(out / "cups.png", fig)

    if (design.heading_deg or design.turn_deg_s) and not hold:
        _save(out / "path.png", path(body, upto, labels, design, float(t[-1]), rows[0]["cycle_period_s"]))
    np.savez_compressed(out / "trace.npz", **{k: np.asarray(v) for k, v in trace.items()})


def path(body: np.ndarray, upto: list[np.ndarray], labels: list[str], design, duration_s: float,
         cycle_s: float) -> Figure:
    """The body's path in the wall plane (x right, y up-slope) against the gait's plan (a straight line
    along the heading at stride / cycle): body (n_angles, rows, 3), upto (n_angles,) of (rows,) masks
    (before any fall)."""
    fig = Figure(figsize=(6, 5), layout="constrained")
    ax = fig.add_subplot()
    if design.stride_m > 0:
        reach = 1e3 * design.stride_m / cycle_s * duration_s
        heading = np.radians(design.heading_deg)
        ax.plot([0, reach * np.sin(heading)], [0, reach * np.cos(heading)], ":", color="0.4",
                label=f"the gait's plan: heading {design.heading_deg:g}°")
    for i, label in enumerate(labels):
        xy = 1e3 * (body[i, upto[i], :2] - body[i, 0, :2])
        line, = ax.plot(xy[:, 0], xy[:, 1], label=label)
        ax.plot(xy[-1, 0], xy[-1, 1], "o", color=line.get_color(), markersize=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="across the wall, to the right (mm)", ylabel="up-slope (mm)",
           title="Body path on the wall, seen from outside (dot: where it ended)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig
