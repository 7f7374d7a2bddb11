"""The explorer at scale: folders of 4 096 (full.toml's shape) and 100 000 designs (a search), made
by the study's own code with a synthetic engine, opened in headless Chromium.

    python benchmarks/explorer_load.py [--out /tmp/explorer_load] [--designs 100000]

For each folder: the seconds `wallbot explore` takes, explorer.html's size, and in the browser
the seconds to a drawn page, to a design's card after a click on the front, and to the
highlighted count after a brush of a parallel-coordinates axis. Prints a table and writes
benchmarks/results/explorer_load.json. Nothing is simulated: `synthetic_evaluate` has
simulate_batch's signature and makes numbers that follow the design (heavier and longer-legged
designs load their servos more, larger cups hold better, steeper walls cost more), so every
constraint binds somewhere; the tables, ranks and history are the study's own.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import wallbot_mjx  # noqa: F401  (sets the XLA flag before JAX starts)
from wallbot_mjx.cli.explore import STUDY
from wallbot_mjx.engines.fold import METRICS
from wallbot_mjx.export import explorer
from wallbot_mjx.study import config as sweep_config
from wallbot_mjx.study import search, sweep, tables

CHROMIUM = "/usr/bin/chromium"
# Flags that run Chromium headless on a closed network (no sandbox as root, no GPU: SwiftShader WebGL).
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync"]
VIEWPORT = {"width": 1500, "height": 1000}
STALL_NM = {"mg996r": 1.1, "ds3218": 2.0, "ax12a": 1.5}  # synthetic: the order of the data file's, not its values
BATTERY_WH = {"lipo_3s_1300": 14.4, "lipo_3s_2200": 24.4, "lipo_3s_5000": 55.5, "liion_3s2p_18650": 72.0}


def synthetic_evaluate(designs, inclinations_deg, cfg):
    """simulate_batch's signature and output, from closed forms of the design: no simulation."""
    angle = np.radians(np.asarray(inclinations_deg, float))[None, :]
    col = lambda f: np.array([getattr(d, f) for d in designs], float)[:, None]
    links = col("a1_m") + col("a2_m") + col("a3_m") + col("a4_m")
    carbon = np.array([d.material == "carbon_fibre" for d in designs], float)[:, None]
    stall = np.array([STALL_NM.get(d.servo, 1.5) for d in designs], float)[:, None]
    mass = 1.0 + links * (6.0 - 2.5 * carbon) + 0.3 * col("n_pumps") + col("payload_kg")
    weight = mass * 9.81
    cup_force = col("vacuum_kpa") * 1e3 * np.pi * (col("cup_diameter_m") / 2) ** 2 * col("cup_area_factor")
    torque = weight * links / 4 * (0.45 + 0.55 * np.sin(angle))
    load = weight * np.maximum(np.sin(angle), 0.15)  # on the floor the cups still carry the gait's pull
    shear = 3 * 0.6 * cup_force / load
    pull_off = 3 * cup_force / (0.35 * load * links / col("body_length_m"))
    fell = shear < 1.0
    ratio = torque / stall
    speed = col("stride_m") / col("period_s") * (1 - 0.35 * np.sin(angle)) * (1 - 0.3 * np.clip(ratio - 0.6, 0, 1))
    speed = np.where(fell, -0.2, speed)
    advance = np.maximum(speed, 1e-4)
    power = 14 + 9 * mass * np.sin(angle) + 24 * ratio + 4 * col("n_pumps")
    battery_wh = np.array([BATTERY_WH.get(d.battery, 24.4) for d in designs], float)[:, None]
    endurance = battery_wh * 3600 * 0.8 / power
    n, m = len(designs), angle.size
    out = {key: np.zeros((n, m), np.float32) for key in METRICS}
    out.update({key: np.broadcast_to(value, (n, m)).astype(np.float32) for key, value in {
        "climb_speed_m_s": speed, "speed_m_s": speed, "mean_power_w": power, "servo_power_w": power - 14,
        "pump_power_w": 4 * col("n_pumps"), "electronics_power_w": 1.5, "energy_per_m_j": power / advance,
        "cost_of_transport": power / (weight * advance), "slip_m": 0.001 / np.maximum(shear, 0.1),
        "peak_torque_ratio": ratio, "min_adhesion_margin": np.minimum(shear, pull_off) * 0.8,
        "min_shear_margin": shear, "min_pull_off_margin": pull_off, "rms_torque_ratio": ratio * 1.3,
        "time_above_continuous_s": np.where(ratio * 1.3 > 1.0, 60.0, 0.0), "servo_current_peak_a": ratio * 20,
        "servo_current_rms_a": ratio * 9, "regulator_peak_ratio": ratio * 20 / 30,
        "regulator_continuous_ratio": ratio * 9 / 15, "battery_current_peak_a": ratio * 6 + 2,
        "battery_current_ratio": (ratio * 6 + 2) / 40, "endurance_s": endurance,
        "climb_height_per_charge_m": endurance * np.maximum(speed, 0), "mass_kg": mass, "cup_force_n": cup_force,
        "max_payload_kg": np.maximum(np.minimum(shear, pull_off) / 2 - 1, 0) * mass,
        "cycle_period_s": col("period_s"), "measured_s": 8.0, "crossing_time_s": np.nan, "crossing_delay_s": np.nan,
    }.items()})
    out.update({key: np.broadcast_to(value, (n, m)).copy() for key, value in {
        "fell": fell, "peeled": pull_off < 1.2, "reachable": links < 0.33, "finite": True, "crossed": True}.items()})
    out["min_attached_cups"] = np.full((n, m), 3, np.int32)
    return out, None


def make_search(out: Path, designs: int) -> Path:
    """A Sobol search of quick.toml's space to `designs` designs (batches of 900), synthetic engine."""
    if not (out / "history.csv").exists():
        config = sweep_config.load(ROOT / "sweeps" / "quick.toml")
        options = search.SearchOptions(method="sobol", budget=designs, members=100, pairs=4)
        search.run_search(config, out, options, evaluate=synthetic_evaluate)
    return out


def make_full(out: Path) -> Path:
    """full.toml's sweep (4 096 designs x 7 angles), synthetic engine."""
    if not (out / "designs.csv").exists():
        sweep.run_sweep(sweep_config.load(ROOT / "sweeps" / "full.toml"), out, synthetic_evaluate)
    return out


def launch(playwright):
    """Debian's Chromium, headless, through Playwright (no browser download)."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)


def open_page(browser, where, errors: list):
    """A page on the explorer (a file, or a served URL), drawn (its highlighted count set); console
    errors go to `errors`."""
    page = browser.new_page(viewport=VIEWPORT)
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(str(where) if str(where).startswith("http") else Path(where).resolve().as_uri(), timeout=300_000)
    page.wait_for_function("document.getElementById('count').dataset.count !== undefined", timeout=300_000)
    return page


def brush(page, axis: int, low: float = 0.25, high: float = 0.6) -> list:
    """Drags the mouse along parallel-coordinates axis `axis` from `low` to `high` of its height
    (0 = top); returns the range the page brushed on it, in the axis's units."""
    rect = page.locator("#parcoords g.y-axis").nth(axis).locator(".axis-brush rect.background")
    rect.scroll_into_view_if_needed()
    box = rect.bounding_box()
    x = box["x"] + box["width"] / 2
    page.mouse.move(x, box["y"] + low * box["height"])
    page.mouse.down()
    page.mouse.move(x, box["y"] + high * box["height"], steps=10)
    page.mouse.up()
    page.wait_for_function(f"document.getElementById('parcoords').data[0].dimensions[{axis}].constraintrange",
                           timeout=300_000)
    return page.evaluate(f"document.getElementById('parcoords').data[0].dimensions[{axis}].constraintrange")


def click_design(page, design_id: int) -> None:
    """Clicks design `design_id`'s point on the front, where the page drew it."""
    page.locator("#front").scroll_into_view_if_needed()
    point = page.evaluate("""id => {
        const L = document.getElementById('front')._fullLayout, i = idIndex.get(id);
        return [L.xaxis._offset + L.xaxis.l2p(col[S.x][i]), L.yaxis._offset + L.yaxis.l2p(col[S.y][i])];
    }""", design_id)
    box = page.locator("#front .main-svg").first.bounding_box()
    page.mouse.click(box["x"] + point[0], box["y"] + point[1])
    page.wait_for_function(f"document.getElementById('card-title')?.dataset.design === '{design_id}'", timeout=300_000)


def measure(folder: Path) -> dict:
    """Build, size and browser timings of one folder's explorer."""
    from playwright.sync_api import sync_playwright

    tick = time.perf_counter()
    html = explorer.write(folder, STUDY)
    built = time.perf_counter() - tick
    designs = tables.read_csv(folder / "designs.csv")
    # the page opens on the front's fastest design: click the other end of the front
    thrifty = min((d for d in designs if d["pareto_rank"] == "0"), key=lambda d: float(d["mean_power_w"]))
    errors: list = []
    with sync_playwright() as p:
        browser = launch(p)
        tick = time.perf_counter()
        page = open_page(browser, html, errors)
        loaded = time.perf_counter() - tick
        tick = time.perf_counter()
        click_design(page, int(thrifty["design_id"]))
        clicked = time.perf_counter() - tick
        tick = time.perf_counter()
        low, high = brush(page, 0)
        page.wait_for_function("Number(document.getElementById('count').dataset.count) < "
                               f"{len(designs)}", timeout=300_000)
        brushed = time.perf_counter() - tick
        count = int(page.locator("#count").get_attribute("data-count"))
        first = search.config_of(folder).varied[0]  # the first axis
        in_csv = sum(low <= float(d[first]) * explorer.unit(first).factor <= high for d in designs)
        page.screenshot(path=str(folder / "explorer.png"), full_page=True)
        browser.close()
    return {"folder": str(folder), "designs": len(designs), "build_s": round(built, 2),
            "html_mb": round(html.stat().st_size / 1e6, 2), "load_s": round(loaded, 2),
            "click_to_card_s": round(clicked, 2),
            "brush_to_count_s": round(brushed, 2), "highlighted": count, "highlighted_in_csv": in_csv,
            "console_errors": errors}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="/tmp/explorer_load", help="where the synthetic folders go")
    parser.add_argument("--designs", type=int, default=100_000, help="designs of the search folder")
    args = parser.parse_args()
    out = Path(args.out)
    rows = []
    for folder, make in ((out / "full-synthetic", make_full),
                         (out / f"search-{args.designs}", lambda p: make_search(p, args.designs))):
        tick = time.perf_counter()
        folder = make(folder)
        name = folder.name
        print(f"{name}: folder ready in {time.perf_counter() - tick:.0f} s", flush=True)
        rows.append(measure(folder))
        print(json.dumps(rows[-1]), flush=True)
    head = ["folder", "designs", "build_s", "html_mb", "load_s", "click_to_card_s", "brush_to_count_s"]
    print(tables.text_table(head, [[Path(r["folder"]).name, *[r[k] for k in head[1:]]] for r in rows]))
    summary = {"machine": "project CPU (2 cores), Debian chromium, headless, SwiftShader WebGL", "runs": rows}
    (ROOT / "benchmarks" / "results" / "explorer_load.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
