"""One Markdown page on one design of a sweep or search (`wallbot report results/<name>`).

Reads the results folder (designs.csv, pareto.csv, results.csv, manifest.json, plots/)
and writes `report.md` beside them: where the design sits on the front, its parameters
next to the baseline's, its mass budget, its metrics per inclination, and the plots.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from wallbot_mjx.engines import fold
from wallbot_mjx.export.explorer import EXPLORER_HTML
from wallbot_mjx.robot import mass
from wallbot_mjx.robot.design import FIELD_TYPES, Design, Params
from wallbot_mjx.study import robust, tables

REPORT_MD = "report.md"


def _table(head: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(tables.display(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _front_section(row: dict, front: list[dict], table: list[dict], pareto_csv: Path) -> list[str]:
    feasible = [d for d in table if d["feasible"]]
    out = ["## Where it sits on the front", ""]
    if not row["feasible"]:
        out += [f"Infeasible: {row['reason'] or 'see results.csv'}.", ""]
    elif row["pareto_rank"] == 0:
        place = next(i for i, d in enumerate(front) if d["design_id"] == row["design_id"])
        out += [f"On the Pareto front (rank 0): number {place + 1} of {len(front)} by climb speed. "
                f"Export it with `wallbot export --pareto {pareto_csv} --row {place}`.", ""]
    else:
        out += [f"Pareto rank {row['pareto_rank']} (0 is the front).", ""]
    if feasible and row["feasible"]:
        slower = sum(d["climb_speed_m_s"] < row["climb_speed_m_s"] for d in feasible)
        thirstier = sum(d["mean_power_w"] > row["mean_power_w"] for d in feasible)
        out += [f"Of {len(feasible)} feasible designs of {len(table)}, it is faster than {slower} "
                f"and draws less power than {thirstier}.", ""]
    rows = [[("**→ %s**" if d["design_id"] == row["design_id"] else "%s") % d["design_id"],
             d["climb_speed_m_s"], d["mean_power_w"], d["mass_kg"], d["energy_per_m_j"]] for d in front]
    return out + _table(["design_id", "climb_speed_m_s", "mean_power_w", "mass_kg", "energy_per_m_j"], rows)


def _parameters(design: Design) -> list[str]:
    base = Design.baseline().to_dict()
    rows = [[field, value, base[field], "" if value == base[field] else "changed"]
            for field, value in design.to_dict().items()]
    return ["## Parameters", ""] + _table(["field", "value", "baseline", "vs baseline"], rows)


def _mass_budget(design: Design) -> list[str]:
    p = Params.from_designs(design)
    budget = {k: float(v) for k, v in mass.budget(p).items()}
    total = float(mass.total_mass_kg(p))
    rows = [[group, kg, 100 * kg / total] for group, kg in budget.items()]
    return ["## Mass budget", ""] + _table(["group", "kg", "% of total"], rows + [["**total**", total, 100.0]])


def _per_inclination(row: dict, rows: list[dict]) -> list[str]:
    mine = sorted((r for r in rows if r["design_id"] == row["design_id"]), key=lambda r: r["inclination_deg"])
    head = ["metric"] + [f"{r['inclination_deg']:g}°" for r in mine] + ["over inclinations"]
    body = [[key] + [r[key] for r in mine] + [row[key]] for key in fold.METRICS]
    return ["## Metrics per inclination", ""] + _table(head, body)


def _robustness(folder: Path) -> list[str]:
    """The front off the nominal point, where `wallbot report --robust` or `wallbot search --robust`
    re-evaluated it (robustness.csv)."""
    if not (folder / robust.ROBUSTNESS_CSV).exists():
        return []
    rows = robust.read_summary(folder)
    out = ["## Off the nominal point", "",
           f"Each front design re-run nominal and at {robust.PERTURBED_VARIANTS} corners of the tolerances (links "
           f"±{robust.LINK_TOLERANCE_M * 1e3:g} mm, cup force ±{robust.CUP_FORCE_TOLERANCE:.0%}, payload "
           f"±{robust.PAYLOAD_TOLERANCE:.0%}), at the search's angles and at "
           f"{', '.join(f'{a:g}' for a in robust.UNSEEN_INCLINATIONS_DEG)}°; worst case over the corners at the "
           f"search's angles. {sum(r['stays_feasible'] for r in rows)} of {len(rows)} stay feasible at every angle "
           "and corner.", ""]
    if not rows:
        return out
    head = [k for k in rows[0] if k != "fails"]
    return out + _table(head, [[r[k] for k in head] for r in rows])


def _plots(folder: Path, out: Path) -> list[str]:
    pictures = sorted((folder / "plots").glob("*.png"))
    if not pictures:
        return []
    lines = ["## Plots", ""]
    for picture in pictures:
        lines += [f"![{picture.stem}]({Path(os.path.relpath(picture, out.parent)).as_posix()})", ""]
    return lines


def render(folder, design_id: int | None = None, out: Path | None = None) -> str:
    """The report's Markdown for design `design_id` (default: the fastest on the front)."""
    folder = Path(folder)
    out = out or folder / REPORT_MD
    table = [tables.typed(r) for r in tables.read_csv(folder / "designs.csv")]
    front = [tables.typed(r) for r in tables.read_csv(folder / "pareto.csv")]
    if design_id is None:
        if not front:
            raise ValueError(f"{folder / 'pareto.csv'} has no design: choose one with --design")
        design_id = front[0]["design_id"]
    row = next((d for d in table if d["design_id"] == design_id), None)
    if row is None:
        raise ValueError(f"--design: no design_id {design_id} in {folder / 'designs.csv'}")
    design = tables.design_from_row({k: row[k] for k in FIELD_TYPES})
    per_angle = [tables.typed(r) for r in tables.read_csv(folder / "results.csv")]
    manifest_path = folder / "manifest.json"
    manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
    lines = [f"# Design {design_id} of `{folder.name}`", "",
             f"Results folder `{folder}`; git commit {manifest.get('git_commit', 'unknown')}, "
             f"device {manifest.get('device', 'unknown')}.", ""]
    explorer_link = Path(os.path.relpath(folder / EXPLORER_HTML, out.parent)).as_posix()
    lines += [(f"Every design of the folder, interactively: [{EXPLORER_HTML}]({explorer_link}) "
               f"(`wallbot explore {folder}` writes it)."), ""]
    lines += _front_section(row, front, table, folder / "pareto.csv")
    lines += _robustness(folder)
    lines += _parameters(design) + _mass_budget(design) + _per_inclination(row, per_angle) + _plots(folder, out)
    return "\n".join(lines)
