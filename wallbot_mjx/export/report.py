"""One Markdown page on one design of a sweep or search (`wallbot report results/<name>`).

Reads the results folder (designs.csv, pareto.csv, results.csv, config.json, manifest.json,
plots/) and writes `report.md` beside them: why this design (the constraints that bind it, per
angle, against their limits), the design beside the runner-up and the baseline, where it sits
on the front, the fields that vary, its mass budget, its metrics per inclination, its export's
render and replay check where they exist, and the plots. Over the angles, margins and limits
are the worst angle's (tables.WORST_ALWAYS), never a mean.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from wallbot_mjx.engines import fold
from wallbot_mjx.export import layout
from wallbot_mjx.export.explorer import EXPLORER_HTML
from wallbot_mjx.robot import mass
from wallbot_mjx.robot.design import FIELD_TYPES, Design, Params
from wallbot_mjx.study import robust, tables
from wallbot_mjx.study.config import OBJECTIVES, Constraints, of_folder

REPORT_MD = "report.md"
REPLAY_JSON, PICTURES = layout.REPLAY_JSON, layout.PICTURES
# Beside the runner-up and the baseline: the objectives' kind of figures, then the worst angle's margins.
COMPARED = (
    "climb_speed_m_s",
    "mean_power_w",
    "energy_per_m_j",
    "climb_height_per_charge_m",
    "mass_kg",
    "min_adhesion_margin",
    "min_shear_margin",
    "min_pull_off_margin",
    "max_payload_kg",
    "rms_torque_ratio",
    "peak_torque_ratio",
)


def _table(head: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(tables.display(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _why(row: dict, mine: list[dict], constraints: Constraints) -> list[str]:
    """The constraints at every angle against their limits, the binding one (least headroom) first."""
    out = ["## Why this design", ""]
    if not row["feasible"]:
        out += [f"Infeasible: {row['reason'] or 'see results.csv'}.", ""]
    flags = [
        name
        for name, broken in (("fell", row["fell"]), ("peeled", row["peeled"]), ("unreachable", not row["reachable"]))
        if broken
    ]
    verdict = ", ".join(flags) if flags else "no fall, no peel, every target in reach"
    out += [
        (
            f"At every angle: {verdict}. The limits, per angle, the closest first (headroom: how far inside "
            "the limit the worst angle is, as a share of the limit; below 0 it breaks the limit):"
        ),
        "",
    ]
    limits = []
    for limit in constraints.limits():
        values = [r[limit.metric] for r in mine]
        room = [limit.headroom(v) for v in values if v is not None]
        limits.append((min(room) if room and len(room) == len(values) else None, limit, values))
    limits.sort(key=lambda item: (item[0] is None, item[0] if item[0] is not None else 0.0))
    head = ["constraint", "limit"] + [f"{r['inclination_deg']:g}°" for r in mine] + ["headroom"]
    body = []
    for k, (room, limit, values) in enumerate(limits):
        name = f"**{limit.name}** (binding)" if k == 0 and room is not None else limit.name
        body.append([name, f"{limit.sense} {limit.limit:g}", *values, "–" if room is None else f"{room:+.0%}"])
    return out + _table(head, body)


def _side_by_side(row: dict, front: list[dict], table: list[dict], varied: list[str]) -> list[str]:
    """The design beside the runner-up (the next on the front; its first if the design is not on it)
    and the baseline."""
    others = [d for d in front if d["design_id"] != row["design_id"]]
    place = next((i for i, d in enumerate(front) if d["design_id"] == row["design_id"]), None)
    runner = others[place] if place is not None and place < len(others) else others[-1] if others else None
    baseline = next((d for d in table if d["design_id"] == 0), None)
    shown = (
        [("this design", row)]
        + ([("runner-up", runner)] if runner else [])
        + ([("baseline", baseline)] if baseline and baseline["design_id"] != row["design_id"] else [])
    )
    head = ["", *(f"{name} ({d['design_id']})" for name, d in shown)]
    body = [["feasible", *(d["feasible"] for _, d in shown)]]
    body += [[key, *(d[key] for _, d in shown)] for key in COMPARED]
    body += [[f"`{field}`", *(d[field] for _, d in shown)] for field in varied]
    note = (
        "Over the angles: speed, power and range are the results folder's aggregate; margins, payload and "
        "torques the worst angle's."
    )
    return ["## Beside the runner-up and the baseline", "", note, ""] + _table(head, body)


# How the report says that a design beats others on an objective: the default pair in words
BEATS = {"climb_speed_m_s": "is faster than {n}", "mean_power_w": "draws less power than {n}"}


def _front_section(
    row: dict, front: list[dict], table: list[dict], pareto_csv: Path, objectives: dict[str, str]
) -> list[str]:
    feasible = [d for d in table if d["feasible"]]
    out = ["## Where it sits on the front", ""]
    first = next(iter(objectives))
    if row["pareto_rank"] == 0:
        place = next(i for i, d in enumerate(front) if d["design_id"] == row["design_id"])
        by = "climb speed" if first == "climb_speed_m_s" else f"`{first}`"
        out += [
            (
                f"On the Pareto front (rank 0): number {place + 1} of {len(front)} by {by}. "
                f"Export it with `wallbot export --pareto {pareto_csv} --row {place}`."
            ),
            "",
        ]
    elif row["feasible"]:
        out += [f"Pareto rank {row['pareto_rank']} (0 is the front).", ""]
    if feasible and row["feasible"]:
        beats = []
        for key, sense in objectives.items():
            n = sum((d[key] < row[key]) if sense == "max" else (d[key] > row[key]) for d in feasible)
            better = "higher" if sense == "max" else "lower"
            beats.append(BEATS.get(key, f"is better on `{key}` ({better} is better) than {{n}}").format(n=n))
        out += [f"Of {len(feasible)} feasible designs of {len(table)}, it {' and '.join(beats)}.", ""]
    rows = [
        [
            ("**→ %s**" if d["design_id"] == row["design_id"] else "%s") % d["design_id"],
            d["climb_speed_m_s"],
            d["mean_power_w"],
            d["mass_kg"],
            d["energy_per_m_j"],
        ]
        for d in front
    ]
    return out + _table(["design_id", "climb_speed_m_s", "mean_power_w", "mass_kg", "energy_per_m_j"], rows)


def _parameters(design: Design, varied: list[str]) -> list[str]:
    base = Design.baseline().to_dict()
    values = design.to_dict()
    shown = [f for f in FIELD_TYPES if f in varied or values[f] != base[f]]
    rows = [[field, values[field], base[field], "" if values[field] == base[field] else "changed"] for field in shown]
    return [
        "## Parameters",
        "",
        "The fields the results folder varies, and any other this design changes; every "
        "other field is the baseline's (the whole design: `wallbot export` writes design.toml).",
        "",
    ] + _table(["field", "value", "baseline", "vs baseline"], rows)


def _mass_budget(design: Design) -> list[str]:
    p = Params.from_designs(design)
    budget = {k: float(v) for k, v in mass.budget(p).items()}
    total = float(mass.total_mass_kg(p))
    rows = [[group, kg, 100 * kg / total] for group, kg in budget.items()]
    return ["## Mass budget", ""] + _table(["group", "kg", "% of total"], rows + [["**total**", total, 100.0]])


def _per_inclination(row: dict, mine: list[dict], aggregate: str) -> list[str]:
    head = ["metric"] + [f"{r['inclination_deg']:g}°" for r in mine] + [f"over the angles ({aggregate}; limits: worst)"]
    body = [[key] + [r[key] for r in mine] + [row[key]] for key in fold.METRICS]
    return [
        "## Metrics per inclination",
        "",
        "– : no value (after a fall there are no rates or margins; see fold.METRICS for each metric).",
        "",
    ] + _table(head, body)


def _robustness(folder: Path) -> list[str]:
    """The front off the nominal point, where `wallbot report --robust` or `wallbot search --robust`
    re-evaluated it (robustness.csv)."""
    if not (folder / robust.ROBUSTNESS_CSV).exists():
        return []
    rows = robust.read_summary(folder)
    out = [
        "## Off the nominal point",
        "",
        f"Each front design re-run nominal and at {robust.PERTURBED_VARIANTS} corners of the tolerances (links "
        f"±{robust.LINK_TOLERANCE_M * 1e3:g} mm, cup force ±{robust.CUP_FORCE_TOLERANCE:.0%}, payload "
        f"±{robust.PAYLOAD_TOLERANCE:.0%}), at the search's angles and at "
        f"{', '.join(f'{a:g}' for a in robust.UNSEEN_INCLINATIONS_DEG)}°; worst case over the corners at the "
        f"search's angles. {sum(r['stays_feasible'] for r in rows)} of {len(rows)} stay feasible at every angle "
        "and corner.",
        "",
    ]
    if not rows:
        return out
    head = [k for k in rows[0] if k != "fails"]
    return out + _table(head, [[r[k] for k in head] for r in rows])


def _export(export: Path | None, out: Path, command: str, design: Design) -> list[str]:
    """The export's render and its replay in plain MuJoCo against its prediction, where they exist."""
    lines = ["## The export: render and replay check", ""]
    if export is None or not (export / layout.METRICS_JSON).exists():
        return lines + [
            f"Not exported yet: `{command}`, then `wallbot replay FOLDER --out FOLDER/{REPLAY_JSON}` "
            "and `wallbot render FOLDER --out FOLDER/climb.gif` put the check and the picture here.",
            "",
        ]
    exported = Design.from_toml(export / layout.DESIGN_TOML) if (export / layout.DESIGN_TOML).is_file() else None
    if exported is None or not _same_design(exported, design):
        return lines + [
            f"The export folder `{export}` holds another design than this one: no render or replay check. "
            f"`{command}` exports this one.",
            "",
        ]
    lines += [f"Export folder `{export}`.", ""]
    for picture in sorted(p for p in export.iterdir() if p.suffix in PICTURES):
        lines += [f"![{picture.stem}]({_relative(picture, out)})", ""]
    predicted = json.loads((export / layout.METRICS_JSON).read_text())
    replayed = json.loads((export / REPLAY_JSON).read_text()) if (export / REPLAY_JSON).exists() else []
    if not replayed:
        return lines + [f"No replay check yet: `wallbot replay {export} --out {export / REPLAY_JSON}`.", ""]
    body = []
    for replay in replayed:
        match = next((p for p in predicted if p["inclination_deg"] == replay["inclination_deg"]), None)
        if match:
            body += [
                [f"{key} at {replay['inclination_deg']:g}°", match.get(key), replay[key]]
                for key in ("climb_speed_m_s", "mean_power_w", "min_adhesion_margin", "fell")
            ]
    engine = predicted[0].get("engine", "mjx")
    return lines + _table(["metric", f"prediction ({engine})", "replay (plain MuJoCo C, gait.csv)"], body)


def _same_design(a: Design, b: Design) -> bool:
    """Equal fields, numbers to the digits a CSV or TOML keeps of them."""
    return all(
        math.isclose(x, y, rel_tol=1e-6, abs_tol=1e-12) if isinstance(x, float) else x == y
        for x, y in zip(a.to_dict().values(), b.to_dict().values())
    )


def _plots(folder: Path, out: Path) -> list[str]:
    pictures = sorted((folder / "plots").glob("*.png"))
    if not pictures:
        return []
    lines = ["## Plots", ""]
    for picture in pictures:
        lines += [f"![{picture.stem}]({_relative(picture, out)})", ""]
    return lines


def _relative(path: Path, out: Path) -> str:
    return Path(os.path.relpath(path, out.parent)).as_posix()


def render(folder, design_id: int | None = None, out: Path | None = None, export: Path | None = None) -> str:
    """Renders the report's Markdown for design `design_id`.

    Args:
        folder: the results folder of a sweep or search.
        design_id: the design to report (default: the fastest on the front).
        out: the Markdown file the report's links are relative to (default: <folder>/report.md).
        export: the design's export folder (default: models/<folder name>_<design_id>, as
            `wallbot export --pareto` names it, if it exists).
    """
    folder = Path(folder)
    out = out or folder / REPORT_MD
    if not (folder / "designs.csv").is_file():
        raise ValueError(f"{folder}: no designs.csv; not a results folder of wallbot sweep or search")
    table = [tables.typed(r) for r in tables.read_csv(folder / "designs.csv")]
    front = [tables.typed(r) for r in tables.read_csv(folder / "pareto.csv")]
    if design_id is None:
        if not front:
            raise ValueError(f"{folder / 'pareto.csv'} has no design: choose one with --design")
        design_id = front[0]["design_id"]
    row = next((d for d in table if d["design_id"] == design_id), None)
    if row is None:
        raise ValueError(f"--design: no design_id {design_id} in {folder / 'designs.csv'}")
    if not tables.is_simulated(row):
        raise ValueError(f"--design: design {design_id} was not simulated ({row['reason']})")
    design = tables.design_from_row({k: row[k] for k in FIELD_TYPES})
    per_angle = [tables.typed(r) for r in tables.read_csv(folder / "results.csv")]
    mine = sorted((r for r in per_angle if r["design_id"] == design_id), key=lambda r: r["inclination_deg"])
    config = of_folder(folder) if (folder / "config.json").exists() else None
    constraints = config.constraints if config else Constraints()
    simulated = [d for d in table if tables.is_simulated(d)]
    varied = [f for f in FIELD_TYPES if len({d[f] for d in simulated}) > 1]
    manifest_path = folder / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
    place = next((i for i, d in enumerate(front) if d["design_id"] == design_id), None)
    command = (
        f"wallbot export --pareto {folder / 'pareto.csv'} --row {place}"
        if place is not None
        else f"wallbot export --design DESIGN.toml --out models/{folder.name}_{design_id}"
    )
    export = export if export is not None else Path("models") / f"{folder.name}_{design_id}"
    provenance = (
        f"Results folder `{folder}`; git commit {manifest.get('git_commit', 'unknown')}, "
        f"device {manifest.get('device', 'unknown')}, "
        f"engine {manifest.get('timings', {}).get('engine', 'unknown')}."
    )
    calibration = json.loads((folder / "config.json").read_text()).get("calibration") if config else None
    if calibration:
        provenance += (
            " Run on the calibrated numbers of "
            + ", ".join(f"`{entry['source']}` ({entry['sha256']})" for entry in calibration)
            + "."
        )
    lines = [f"# Design {design_id} of `{folder.name}`", "", provenance, ""]
    explorer_link = Path(os.path.relpath(folder / EXPLORER_HTML, out.parent)).as_posix()
    lines += [
        (
            f"Every design of the folder, interactively: [{EXPLORER_HTML}]({explorer_link}) "
            f"(`wallbot explore {folder}` writes it)."
        ),
        "",
    ]
    lines += _why(row, mine, constraints)
    lines += _side_by_side(row, front, table, varied)
    lines += _front_section(row, front, table, folder / "pareto.csv", config.objectives if config else OBJECTIVES)
    lines += _robustness(folder)
    lines += _parameters(design, varied) + _mass_budget(design)
    lines += _per_inclination(row, mine, config.aggregate if config else "mean")
    lines += _export(export if export.exists() else None, out, command, design) + _plots(folder, out)
    return "\n".join(lines)
