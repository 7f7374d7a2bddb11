"""What `wallbot calibrate` leaves: calibration.toml (the verdict, each estimate's fit and 95 %
interval, the `[overlay]` that `--calibration` applies through components.apply_overlay, the
front it moved, and the design) and the system-identification toolbox's HTML report.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from wallbot_mjx.study import files
from wallbot_mjx.study.calibration_options import PREDICTED

if TYPE_CHECKING:  # for annotations: a calibration is read by field, never built here
    from wallbot_mjx.study.calibrate import Calibration, FrontShift

CALIBRATION_TOML = "calibration.toml"
REPORT_HTML = "report.html"


def write(out_dir, cal: Calibration, measured_dir, engine: str, front: FrontShift | None = None) -> Path:
    """Writes calibration.toml and report.html in out_dir; returns the TOML's path.

    Args:
        out_dir: folder to write them in (made if missing).
        cal: the calibration's result.
        measured_dir: the folder of measured runs it was fitted to (recorded as [calibration] measured).
        engine: name of the engine the fit ran on.
        front: how the fitted numbers moved a results folder's front (`--front`), or None.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files.write_atomic(out / CALIBRATION_TOML, calibration_toml(cal, measured_dir, engine, front))
    files.write_atomic(out / REPORT_HTML, report(cal, front).build())
    return out / CALIBRATION_TOML


def _number(value: float) -> str:
    if np.isnan(value):
        return "nan"
    return repr(float(value)) if np.isfinite(value) else ("inf" if value > 0 else "-inf")


def calibration_toml(cal: Calibration, measured_dir, engine: str, front: FrontShift | None = None) -> str:
    """Returns the calibration as TOML text.

    The tables: [calibration] (verdict and findings), [runs.NAME] (residuals), [fit.NAME] (each
    estimate), [[predicted]] (the climbs at the angles not measured), [overlay] (what `--calibration`
    applies), [front] and [design] (so the file is also a --design file).

    Args:
        cal: the calibration's result.
        measured_dir: the folder of measured runs it was fitted to.
        engine: name of the engine the fit ran on.
        front: how the fitted numbers moved a results folder's front, or None (no [front] table).
    """
    q = json.dumps  # a JSON string is a TOML basic string
    lines = [
        "# wallbot calibrate: estimates of data/components.toml fitted to measured climbs (docs/calibration.md).",
        "# `wallbot sweep|search|simulate --calibration THIS_FILE` runs on its [overlay].",
        "",
        "[calibration]",
        f"measured = {q(str(measured_dir))}",
        f"engine = {q(engine)}",
        f"reproduces = {str(cal.reproduces).lower()}",
        "findings = [\n" + "".join(f"    {q(f)},\n" for f in cal.findings) + "]",
        "",
    ]
    for r in cal.runs:
        lines += [
            f"[runs.{q(r.name)}]  # residual RMS over the expected noise (the sensors' and the model's jitter)",
            f"travel_rms = {_number(r.travel_rms)}",
            f"current_rms = {_number(r.current_rms)}",
            "",
        ]
    for e in cal.estimates:
        lines += [
            f"[fit.{e.name}]",
            f"entry = {q(e.entry)}",
            f"nominal = {_number(e.nominal)}",
            f"value = {_number(e.value)}",
            "interval_95 = [{}, {}]".format(*map(_number, e.interval))
            + ("" if e.identified else "  # its range: the runs leave it open"),
            f"range = [{_number(e.low)}, {_number(e.high)}]",
            f"identified = {str(e.identified).lower()}",
            "",
        ]
    for pr in cal.predictions:
        lines += [
            "[[predicted]]  # the fitted model at an angle not measured, 95 % intervals (docs/calibration.md)",
            f"inclination_deg = {_number(pr.inclination_deg)}",
            f"climbs = {str(pr.climbs).lower()}" + ("" if pr.climbs else "  # it falls or peels there: no interval"),
        ]
        for metric, value, half in zip(PREDICTED, pr.value, pr.half_width):
            lines.append(f"{metric} = {_number(value)}")
            if np.isfinite(half):
                lines.append(f"{metric}_interval_95 = [{_number(value - half)}, {_number(value + half)}]")
        lines.append("")
    for table, entries in cal.overlay.items():
        for name, values in entries.items():
            lines += [f"[overlay.{table}.{q(name)}]"] + [f"{k} = {_number(v)}" for k, v in values.items()] + [""]
    if front is not None:
        lines += [
            "[front]",
            f"folder = {q(front.folder)}",
            f"stay = {front.stay}",
            f"leave = {front.leave}",
            f"join = {front.join}",
            "",
        ]
    return "\n".join(lines) + "\n" + cal.design.to_toml()


def report(cal: Calibration, front: FrontShift | None = None):
    """Builds the toolbox's HTML report (a sysid ReportBuilder).

    It shows the findings, the parameters and their 95 % intervals and correlations, each run's
    measured, nominal and fitted signals (bin means), the optimiser's path.
    """
    from mujoco.sysid.report.builder import ReportBuilder
    from mujoco.sysid.report.sections.covariance import Covariance
    from mujoco.sysid.report.sections.group import GroupSection
    from mujoco.sysid.report.sections.insights import AutomatedInsights
    from mujoco.sysid.report.sections.optimization_trace import OptimizationTrace
    from mujoco.sysid.report.sections.parameter_distribution import ParameterDistribution
    from mujoco.sysid.report.sections.parameters import ParametersTable
    from mujoco.sysid.report.sections.signals import SignalReport

    class Findings(AutomatedInsights):
        """The toolbox's insights (estimates at a bound), led by the calibration's findings."""

        def _generate_insights(self):
            first = "success" if cal.reproduces else "warning"
            mine = [
                {"type": first if i == 0 else "info", "title": "Verdict" if i == 0 else "Finding", "message": f}
                for i, f in enumerate(cal.findings)
            ]
            if front is not None:
                mine.append({"type": "info", "title": "Front", "message": front.sentence()})
            return mine + [i for i in super()._generate_insights() if i["type"] == "warning"]

        @property
        def title(self) -> str:
            return "Findings"

        @property
        def is_open(self) -> bool:  # the toolbox folds its insights away; the verdict leads this report
            return True

    t = cal.toolbox
    fitted, initial = t["fitted"], t["initial"]
    rb = ReportBuilder(f"wallbot calibrate: {', '.join(e.name for e in cal.estimates)}")
    rb.add_section(Findings("Findings", fitted, anchor="findings"))
    rb.add_section(ParametersTable("Parameters", fitted, initial, anchor="parameters"))
    half = np.array([min(e.half_width, max(e.value - e.low, e.high - e.value)) for e in cal.estimates])
    rb.add_section(ParameterDistribution("95 % intervals", fitted, initial, confidence_intervals=half, anchor="dist"))
    rb.add_section(Covariance("Covariance and correlation", t["covariance"], fitted, anchor="cov"))
    signals = [
        SignalReport(f"Run {s.name}", s.gt_model, ts_dict={"measured": m, "nominal": n, "fitted": p})
        for s, m, n, p in zip(t["sequences"], t["measured"], t["nominal"], t["predicted"])
    ]
    rb.add_section(GroupSection("Runs: measured, nominal and fitted (bin means)", signals, anchor="runs"))
    extras = t["result"].get("extras", {})
    if extras.get("objective"):
        rb.add_section(
            OptimizationTrace(
                "Optimiser",
                extras["objective"],
                extras["candidate"],
                bounds=fitted.get_bounds(),
                param_names=fitted.get_non_frozen_parameter_names(),
                anchor="opt",
            )
        )
    return rb
