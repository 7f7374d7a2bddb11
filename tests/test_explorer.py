"""`wallbot explore`: the page's data against the folder's CSV files, the constraints against the
sweep's own verdicts, the live folder, and (marker `browser`) the page itself in headless Chromium.

The folders are made by the study's own code (run_sweep, run_search) with the synthetic engine of
benchmarks/explorer_load.py (simulate_batch's signature, closed forms of the design, no physics),
so every constraint binds somewhere and the tables, ranks and history are the study's.
"""

import base64
import dataclasses
import importlib.util
import json
import shutil
import time
import urllib.request
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from wallbot_mjx.cli.explore import STUDY
from wallbot_mjx.export import explorer, mjcf, report
from wallbot_mjx.study import config, search, sweep, tables

_BENCHMARK = Path(__file__).parents[1] / "benchmarks" / "explorer_load.py"
_spec = importlib.util.spec_from_file_location("explorer_load", _BENCHMARK)
load = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(load)

SMALL = config.parse(
    {
        "name": "small",
        "samples": 40,
        "sampler": "sobol",
        "inclinations_deg": [0, 45, 90],
        "duration_s": 8.0,  # the shortest that measures a whole gait cycle (the synthetic engine simulates none)
        "chunk_size": 16,
        # link width and wall each make valid designs alone, not together: some draws fail validation
        "design": {
            "a1_m": [0.05, 0.09],
            "a2_m": [0.05, 0.09],
            "link_width_m": [0.012, 0.03],
            "link_wall_m": [0.001, 0.0095],
            "cup_diameter_m": [0.025, 0.05],
            "stride_m": [0.02, 0.06],
            "material": ["aluminium_6061", "carbon_fibre"],
            "servo": ["mg996r", "ds3218"],
        },
    }
)
# The page's float32 columns in display units against the CSV's float64 SI values: float32 keeps
# 24 bits (6e-8 relative); the card prints 4 significant digits (5e-4 relative).
FLOAT32 = 1e-6
SHOWN = 5e-4


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("explore") / "small"
    sweep.run_sweep(SMALL, out, load.synthetic_evaluate)
    return out


@pytest.fixture(scope="module")
def small_search(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("explore") / "small-search"
    options = search.SearchOptions(method="sobol", budget=88, members=2, pairs=5)  # 40 first, then 2 x 22
    search.run_search(SMALL, out, options, evaluate=load.synthetic_evaluate)
    return out


class Running(NamedTuple):
    """A finished folder copied as it was while its run went on: no tables, its last chunk (or
    generation) file held back until `land()`."""

    folder: Path
    last: Path
    held: bytes

    def land(self) -> None:
        self.last.write_bytes(self.held)


def running(finished: Path, into: Path) -> Running:
    folder = into / finished.name
    shutil.copytree(finished, folder)
    for name in ("designs.csv", "results.csv", "pareto.csv", "history.csv"):
        (folder / name).unlink(missing_ok=True)
    last = max([*folder.glob("chunks/*.csv"), *folder.glob("generations/*.csv")])
    held = last.read_bytes()
    last.unlink()
    return Running(folder, last, held)


def decoded(column: dict) -> np.ndarray:
    return np.frombuffer(base64.b64decode(column["bdata"]), dtype=column["dtype"])


def embedded(page: str) -> dict:
    """The data a written explorer page carries."""
    start = page.index('<script id="wallbot-data" type="application/json">')
    return json.loads(page[page.index(">", start) + 1 : page.index("</script>", start)])


def test_units_are_the_designers():
    assert explorer.unit("a1_m") == ("a1 (mm)", "mm", 1e3)
    assert explorer.unit("climb_speed_m_s") == ("climb speed (mm/s)", "mm/s", 1e3)
    assert explorer.unit("mean_power_w") == ("mean power (W)", "W", 1.0)
    assert explorer.unit("mass_kg") == ("mass (kg)", "kg", 1.0)
    assert explorer.unit("climb_height_per_charge_m").unit == "m"  # hundreds of metres: not in mm
    assert explorer.unit("peak_torque_ratio") == ("peak torque ratio", "", 1.0)


def test_constraints_judge_every_row_as_the_sweep_did(small):
    """Each results.csv row breaks exactly the constraints its reason names (Constraints.violations)."""
    folder = explorer.read(small, STUDY)
    checks = explorer.constraints_of(folder.config)
    reasons = folder.results["reason"]
    simulated = ~np.char.startswith(reasons.astype(str), tables.INVALID)
    assert simulated.sum() > 60 and (~simulated).sum() > 0  # both kinds of rows are checked
    broken = {c.name: explorer.broken(c, explorer._floats(folder.results[c.metric])) for c in checks}
    named = set()
    for k in np.flatnonzero(simulated):
        mine = {name for name, b in broken.items() if b[k]}
        assert mine == set(filter(None, reasons[k].split("; "))), (k, reasons[k])
        named |= mine
    assert len(named) >= 4  # several constraints break somewhere, not one alone


def test_binding_is_a_broken_constraint_or_the_nearest_limit(small):
    folder = explorer.read(small, STUDY)
    checks, worst, _ = explorer.constraint_margins(folder)
    names = explorer.binding(folder, checks, worst)
    feasible = folder.designs["feasible"] == "True"
    assert feasible.sum() >= 3 and (~feasible).sum() >= 3
    for k, name in enumerate(names):
        reason = folder.designs["reason"][k]
        if reason.startswith(tables.INVALID):
            assert name == "invalid design"
        elif not feasible[k]:
            assert name in [r.split(" at ")[0] for r in reason.split("; ")], (name, reason)
        else:  # feasible: the limit with the least room, every one of them held
            soft = [j for j, c in enumerate(checks) if c.limit is not None]
            assert name == checks[min(soft, key=lambda j: worst[k, j])].name
            assert all(worst[k, j] >= 1 for j in soft)


def test_page_data_is_the_folder_in_display_units(small):
    folder = explorer.read(small, STUDY)
    data = explorer.page_data(small, folder)
    rows = tables.read_csv(small / "designs.csv")
    for name in ("a1_m", "stride_m", "climb_speed_m_s", "mean_power_w"):
        want = np.array([float(r[name] or "nan") for r in rows]) * explorer.unit(name).factor
        np.testing.assert_allclose(decoded(data["columns"][name]), want, rtol=FLOAT32)
    servo = data["columns"]["servo"]
    assert [servo["labels"][c] for c in decoded(servo["codes"])] == [r["servo"] for r in rows]
    assert data["meta"]["baseline"] == 0 and data["meta"]["feasible"] == sum(r["feasible"] == "True" for r in rows)
    # per-angle detail: results.csv's rows, design by design
    detail = data["detail"]
    values = decoded(detail["values"]).reshape(len(rows), 3, len(detail["metrics"]))
    speed = detail["metrics"].index("climb_speed_m_s")
    results = tables.read_csv(small / "results.csv")
    want = np.array([float(r["climb_speed_m_s"] or "nan") for r in results]).reshape(len(rows), 3) * 1e3
    np.testing.assert_allclose(values[:, :, speed], want, rtol=FLOAT32)


def test_export_rows_name_the_design_the_card_shows(small):
    """The card's `wallbot export --pareto CSV --row K` reads back (as the export command does) the design clicked."""
    data = explorer.page_data(small, explorer.read(small, STUDY))
    rows = tables.read_csv(small / "designs.csv")
    on_front = decoded(data["export"]["pareto_rows"])
    assert (on_front >= 0).sum() == len(tables.read_csv(small / "pareto.csv")) > 0
    for i, row in enumerate(rows):
        csv_path, k = (small / "pareto.csv", on_front[i]) if on_front[i] >= 0 else (small / "designs.csv", i)
        if row["reason"].startswith(tables.INVALID):
            continue
        design, _ = mjcf.choose(pareto_csv=csv_path, row=int(k))
        assert design == tables.design_from_row(row)


def test_the_card_shows_a_render_where_one_exists(small, tmp_path):
    folder = tmp_path / "rendered"
    shutil.copytree(small, folder)
    (folder / explorer.RENDERS).mkdir()
    picture = b"\x89PNG\r\n\x1a\n not a real picture, but the card only embeds the bytes"
    (folder / explorer.RENDERS / "7.png").write_bytes(picture)
    (folder / explorer.RENDERS / "notes.png").write_bytes(picture)  # not a design's: left out
    renders = explorer.page_data(folder, explorer.read(folder, STUDY))["renders"]
    assert list(renders) == ["7"] and renders["7"]["type"] == "image"
    assert base64.b64decode(renders["7"]["src"].split(",", 1)[1]) == picture


def test_a_run_in_progress_reads_as_the_finished_one(small, small_search, tmp_path):
    """Without its tables, a folder's chunks (generations) give the same designs, ranks and history."""
    for finished in (small, small_search):
        run = running(finished, tmp_path)
        run.land()
        whole, partial = explorer.read(finished, STUDY), explorer.read(run.folder, STUDY)
        assert whole.complete and not partial.complete
        for name in ("design_id", "a1_m", "feasible", "pareto_rank", "reason", "climb_speed_m_s"):
            assert list(partial.designs[name]) == list(whole.designs[name]), name
        if finished == small_search:
            assert partial.ends == whole.ends == [40, 62, 84, 88]
            np.testing.assert_allclose(partial.history["hypervolume"], whole.history["hypervolume"], rtol=1e-12)


def test_search_page_has_its_figures(small_search):
    data = explorer.page_data(small_search, explorer.read(small_search, STUDY))
    figures = data["search"]
    assert decoded(figures["history"]["data"][0]["x"]).tolist() == [40, 62, 84, 88]
    assert len(figures["generations"]["data"]) == 4  # one front a generation (fewer than GENERATION_FRONTS)


def test_serve_rewrites_the_page_as_the_run_writes(small, tmp_path):
    """--serve: /version changes when another chunk lands, and explorer.html is rewritten to match."""
    run = running(small, tmp_path)
    server = explorer.serve(run.folder, STUDY, port=0, interval_s=0.2)
    try:
        base = server.url.rsplit("/", 1)[0]
        before = json.loads(urllib.request.urlopen(f"{base}/version").read())["version"]
        assert embedded((run.folder / "explorer.html").read_text())["meta"]["version"] == before
        run.land()
        deadline = time.monotonic() + 30  # a rebuild of this folder takes well under a second
        while (now := json.loads(urllib.request.urlopen(f"{base}/version").read())["version"]) == before:
            assert time.monotonic() < deadline, "the server did not see the new chunk"
            time.sleep(0.1)
        meta = embedded(urllib.request.urlopen(server.url).read().decode())["meta"]
        assert meta["version"] == now and meta["designs"] == 40 and not meta["complete"]
    finally:
        server.stop.set()
        server.thread.join(timeout=10)


def test_the_report_links_to_the_explorer(small):
    assert "[explorer.html](explorer.html)" in report.render(small)
    beside = small.parent / "elsewhere" / "r.md"
    assert "](../small/explorer.html)" in report.render(small, out=beside)


@pytest.mark.parametrize(
    "sweep_file", sorted((Path(__file__).parents[1] / "sweeps").glob("*.toml")), ids=lambda path: path.stem
)
def test_every_sweep_file_gets_an_explorer(sweep_file, tmp_path):
    """quick, full and the facade mission, each cut to 12 designs: the page names its angles (a
    mission: its legs), objectives and varied fields as the sweep file does."""
    cfg = config.load(sweep_file)
    cfg = dataclasses.replace(cfg, samples=12, chunk_size=12)
    sweep.run_sweep(cfg, tmp_path / cfg.name, load.synthetic_evaluate)
    meta = embedded(explorer.write(tmp_path / cfg.name, STUDY).read_text())["meta"]
    legs = [leg.name for leg in cfg.mission] if cfg.mission else None
    assert meta["designs"] == 12 and meta["kind"] == ("mission" if legs else "sweep")
    assert meta["objectives"] == [list(item) for item in cfg.objectives.items()]
    assert meta["angles"] == (legs or [float(a) for a in cfg.inclinations_deg])
    assert set(meta["varied"]) <= set(cfg.ranges) | set(cfg.choices)


def test_a_folder_that_is_none_is_one_line(tmp_path):
    from wallbot_mjx import cli

    assert cli.main(["explore", str(tmp_path)]) == 2


@pytest.mark.parametrize(
    "name, edit, says",
    [
        ("designs.csv", lambda text: "garbage,,,\n", "no column design_id"),
        ("designs.csv", lambda text: text[: text.rindex(",")] + "\n", "cells, the header"),  # the last row cut
        ("config.json", lambda text: text[:-9], "config.json: not valid JSON"),
    ],
)
def test_a_damaged_folder_is_one_line_naming_the_file(small, tmp_path, capsys, name, edit, says):
    from wallbot_mjx import cli

    folder = shutil.copytree(small, tmp_path / "damaged")
    (folder / name).write_text(edit((folder / name).read_text()))
    assert cli.main(["explore", str(folder), "--out", str(tmp_path / "page")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and says in err


def _chromium_missing() -> str | None:
    if not Path(load.CHROMIUM).exists():
        return f"no {load.CHROMIUM} (Debian's chromium package; .ci/run installs it)"
    if importlib.util.find_spec("playwright") is None:
        return "playwright is not installed (pip install -e '.[test]')"
    return None


@pytest.mark.browser
@pytest.mark.skipif(_chromium_missing() is not None, reason=str(_chromium_missing()))
def test_the_page_in_a_real_browser(small, small_search, tmp_path):
    """Click a front point: the card shows its ID and fields; brush two axes: the highlighted count
    is the CSV's; a screenshot that is not blank; a search served while it runs shows its figures
    and reloads when a generation lands; no console errors."""
    from matplotlib.image import imread
    from playwright.sync_api import sync_playwright

    rows = tables.read_csv(small / "designs.csv")
    front = [r for r in rows if r["pareto_rank"] == "0"]
    clicked = min(front, key=lambda r: float(r["mean_power_w"]))  # the page opens on the fastest
    errors: list = []
    with sync_playwright() as p:
        browser = load.launch(p)
        page = load.open_page(browser, explorer.write(small, STUDY), errors)
        load.click_design(page, int(clicked["design_id"]))
        for field in SMALL.varied:
            shown = page.locator(f'#card-fields td[data-field="{field}"]').inner_text()
            if tables.FIELD_TYPES[field] == "str":
                assert shown == clicked[field]
            else:
                assert float(shown) == pytest.approx(float(clicked[field]) * explorer.unit(field).factor, rel=SHOWN)
        a1 = load.brush(page, SMALL.varied.index("a1_m"))
        count = lambda: int(page.locator("#count").get_attribute("data-count"))
        inside = [r for r in rows if a1[0] <= float(r["a1_m"]) * 1e3 <= a1[1]]
        page.wait_for_function(f"document.getElementById('count').dataset.count === '{len(inside)}'", timeout=10_000)
        speed = load.brush(page, len(SMALL.varied), 0.05, 0.5)  # the first objective's axis, its upper half
        both = [r for r in inside if r["climb_speed_m_s"] and speed[0] <= float(r["climb_speed_m_s"]) * 1e3 <= speed[1]]
        page.wait_for_function(f"document.getElementById('count').dataset.count === '{len(both)}'", timeout=10_000)
        assert 0 < count() < len(inside) < len(rows)
        shot = tmp_path / "explorer.png"
        page.screenshot(path=str(shot), full_page=True)
        pixels = imread(shot)[..., :3]
        # not blank: many colours, and a good share of the page not white (points, lines, text, panels)
        assert len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 500
        assert (pixels.min(axis=2) < 0.9).mean() > 0.05

        # a search still running, served: its figures link to the card, and the page reloads when a
        # generation lands
        run = running(small_search, tmp_path)
        server = explorer.serve(run.folder, STUDY, port=0, interval_s=0.2)
        try:
            live = load.open_page(browser, server.url, errors)
            assert "Run in progress" in live.locator("#status").inner_text()
            assert live.evaluate("N") == 84  # generations of 40, 22 and 22 so far
            assert live.locator("#generations .scatterlayer .trace").count() == 3  # a front a generation
            with live.expect_event("load", timeout=60_000):  # the page reloads itself
                run.land()
            live.wait_for_function("document.getElementById('count').dataset.count !== undefined", timeout=60_000)
            assert live.evaluate("N") == 88
        finally:
            server.stop.set()
            server.thread.join(timeout=10)
        browser.close()
    assert not errors
