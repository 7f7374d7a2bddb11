"""The search (every method, robust objective, resume) on a fast synthetic evaluator with
simulate_batch's signature."""

import json
import shutil
from pathlib import Path

import numpy as np
import optax
import pytest

from helpers import fake_evaluate, final_files
from wallbot_mjx import cli
from wallbot_mjx.export.report import render
from wallbot_mjx.study import es, optimisers, pareto, robust, sampling, search, sweep, tables
from wallbot_mjx.study.config import parse

PEERS_FIGURES = Path(__file__).parents[1] / "benchmarks" / "results" / "search_peers" / "figures.json"

CONFIG = parse(
    {
        "name": "search-test",
        "samples": 8,
        "sampler": "sobol",
        "seed": 3,
        "inclinations_deg": [0, 90],
        "duration_s": 12.0,
        "chunk_size": 16,
        "design": {
            "stride_m": [0.02, 0.06],
            "period_s": [3.0, 6.0],
            "cup_diameter_m": [0.02, 0.05],
            "material": ["aluminium_6061", "carbon_fibre"],
        },
    }
)
# A generation of 3 x (2 x 2 + 1) = 15 designs; 8 initial + 4 generations + 2 of a fifth.
OPTIONS = search.SearchOptions(method="es", budget=70, members=3, pairs=2, sigma=0.1, learning_rate=0.1)


def run(folder, method="es", **changes):
    options = search.SearchOptions(**{**OPTIONS.__dict__, "method": method, **changes})
    return search.run_search(CONFIG, folder, options, evaluate=fake_evaluate)


def read(folder, name="designs.csv"):
    return [tables.typed(r) for r in tables.read_csv(folder / name)]


@pytest.fixture(scope="module")
def searched(tmp_path_factory):
    folder = tmp_path_factory.mktemp("search")
    return folder, run(folder)


def test_writes_front_history_and_plot_at_the_exact_budget(searched):
    folder, front = searched
    history = tables.read_csv(folder / "history.csv")
    assert [int(h["simulations"]) for h in history] == [8, 23, 38, 53, 68, 70]
    assert (folder / "plots" / "convergence.png").stat().st_size > 0
    assert len(tables.read_csv(folder / "pareto.csv")) == len(front) > 0
    assert [d["design_id"] for d in read(folder)] == list(range(OPTIONS.budget))
    volumes = [float(h["hypervolume"]) for h in history]
    assert volumes == sorted(volumes)  # of everything seen so far: never shrinks


@pytest.mark.parametrize("method", search.METHOD_NAMES)
def test_every_method_spends_the_budget_deterministically(method, tmp_path):
    run(tmp_path / "a", method)
    run(tmp_path / "b", method)
    for name in ("designs.csv", "history.csv", "results.csv"):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text(), name
    table = read(tmp_path / "a")
    assert len(table) == OPTIONS.budget
    baseline = sampling.points(CONFIG)[0]
    assert all(table[0][f] == baseline[f] for f in CONFIG.varied)  # the baseline starts every method
    for d in table:  # every asked design inside the design space
        for f, (low, high) in CONFIG.ranges.items():
            assert low <= d[f] <= high, (method, f)
        assert d["material"] in CONFIG.choices["material"]


@pytest.mark.parametrize("method", ["tpe", "pymoo-nsga2"])
def test_each_generation_is_one_batch(method, tmp_path):
    calls = []
    run_counting = lambda d, a, c: (calls.append(len(d)), fake_evaluate(d, a, c))[1]
    options = search.SearchOptions(**{**OPTIONS.__dict__, "method": method})
    search.run_search(CONFIG, tmp_path, options, evaluate=run_counting)
    assert calls == [8, 15, 15, 15, 15, 2]  # the initial sample, four generations, the budget's last 2


class Killed(Exception):
    pass


@pytest.mark.parametrize("method", ["es", "tpe", "tpe-es", "pymoo-nsga2", "cmaes"])
def test_a_killed_search_resumes_to_the_same_files(method, tmp_path, monkeypatch):
    monkeypatch.setattr(search, "TPE_ES_HANDOVER", 23)  # tpe-es hands over before the kill
    run(tmp_path / "whole", method)
    calls = []

    def dies_in_generation_three(designs, inclinations_deg, cfg):
        calls.append(len(designs))
        if len(calls) == 4:
            raise Killed
        return fake_evaluate(designs, inclinations_deg, cfg)

    options = search.SearchOptions(**{**OPTIONS.__dict__, "method": method})
    with pytest.raises(Killed):
        search.run_search(CONFIG, tmp_path / "killed", options, evaluate=dies_in_generation_three)
    assert len(list((tmp_path / "killed" / "generations").glob("*.csv"))) == 3
    resumed = []
    search.run_search(
        CONFIG,
        tmp_path / "killed",
        options,
        evaluate=lambda d, a, c: (resumed.append(len(d)), fake_evaluate(d, a, c))[1],
    )
    assert sum(resumed) == OPTIONS.budget - 8 - 2 * options.batch  # only the missing generations ran
    assert final_files(tmp_path / "killed") == final_files(tmp_path / "whole")


def _with_cell(text: str, column: str, value: str) -> str:
    """CSV text with the first row's cell of `column` set to `value`."""
    header, first, *rest = text.splitlines(keepends=True)
    cells = first.rstrip("\r\n").split(",")
    cells[header.rstrip("\r\n").split(",").index(column)] = value
    return header + ",".join(cells) + first[len(first.rstrip("\r\n")) :] + "".join(rest)


@pytest.mark.parametrize("damage", ["cut mid-row", "cut at a row", "not a number", "other columns"])
def test_a_damaged_generation_file_is_simulated_again(damage, searched, tmp_path):
    """A generation file changed on disk is warned about by name and simulated again; the search
    ends on the undisturbed search's files."""
    copy = tmp_path / "copy"
    shutil.copytree(searched[0], copy)
    path = copy / "generations" / "generation_00002.csv"
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    damaged = {
        "cut mid-row": text[: len(text) - len(lines[-1]) // 2],
        "cut at a row": "".join(lines[:-1]),
        "not a number": _with_cell(text, "climb_speed_m_s", "oops"),
        "other columns": text.replace("variant", "variety", 1),
    }[damage]
    path.write_text(damaged)
    with pytest.warns(sweep.DamagedChunkWarning, match="generation_00002.csv"):
        run(copy)
    assert final_files(copy) == final_files(searched[0])


@pytest.mark.parametrize("method", ["es", "tpe-es"])
def test_a_larger_budget_goes_on_to_the_files_of_a_search_of_that_budget(method, tmp_path, monkeypatch):
    monkeypatch.setattr(search, "TPE_ES_HANDOVER", 23)
    run(tmp_path / "whole", method)
    run(tmp_path / "longer", method, budget=60)  # ends inside the fourth generation (8 + 3 x 15 + 7)
    computed = []
    run_counting = lambda d, a, c: (computed.append(len(d)), fake_evaluate(d, a, c))[1]
    options = search.SearchOptions(**{**OPTIONS.__dict__, "method": method})
    search.run_search(CONFIG, tmp_path / "longer", options, evaluate=run_counting)
    assert sum(computed) == OPTIONS.budget - 60  # the cut generation completed, nothing run twice
    assert final_files(tmp_path / "longer") == final_files(tmp_path / "whole")
    with pytest.raises(ValueError, match="smaller budget"):
        run(tmp_path / "longer", method, budget=50)


def test_a_folder_of_another_search_is_refused(searched):
    folder, _ = searched
    with pytest.raises(ValueError, match="holds a search by es; give --method es"):
        run(folder, "tpe")


def test_the_search_improves_on_its_initial_sample(searched):
    folder, front = searched
    table = read(folder)
    reference = pareto.reference_point(table, CONFIG.objectives)
    initial = [d for d in table if d["design_id"] < CONFIG.samples]
    assert pareto.table_hypervolume(front, CONFIG.objectives, reference) > pareto.table_hypervolume(
        initial, CONFIG.objectives, reference
    )


def test_tpe_es_asks_as_tpe_then_starts_es_on_every_design_told(tmp_path, monkeypatch):
    monkeypatch.setattr(search, "TPE_ES_HANDOVER", 23)  # the initial 8 and one TPE generation
    run(tmp_path / "tpe", "tpe")
    run(tmp_path / "both", "tpe-es")
    tpe, both = read(tmp_path / "tpe"), read(tmp_path / "both")
    fields = lambda table: [{f: d[f] for f in CONFIG.varied} for d in table]
    assert fields(both[:23]) == fields(tpe[:23])
    assert fields(both[23:]) != fields(tpe[23:])
    # Each es member's first centre is the told design that scores best for its weights (a
    # distinct one per member), as es starts on an initial sample.
    scalarise = optimisers.Scalarise(both[:23], CONFIG.objectives)
    weights = optimisers.member_weights(OPTIONS.members)
    starts = optimisers.distinct_starts(both[:23], weights, scalarise)
    per_member = 2 * OPTIONS.pairs + 1
    for k, start in enumerate(starts):
        centre = both[23 + k * per_member]
        for f in CONFIG.ranges:
            assert centre[f] == pytest.approx(both[start][f], rel=1e-3), f  # round_sig's 4 digits


@pytest.mark.parametrize("method", ["es", "tpe-es"])
def test_a_design_space_without_numeric_ranges_is_refused_before_any_simulation(method, tmp_path):
    choices_only = parse(
        {
            "name": "choices",
            "samples": 4,
            "sampler": "sobol",
            "seed": 0,
            "inclinations_deg": [90],
            "duration_s": 8.0,
            "chunk_size": 4,
            "design": {"material": ["aluminium_6061", "carbon_fibre"]},
        }
    )
    calls = []
    with pytest.raises(ValueError, match="at least one numeric range"):
        search.run_search(
            choices_only,
            tmp_path,
            search.SearchOptions(method=method, budget=40),
            evaluate=lambda d, a, c: (calls.append(len(d)), fake_evaluate(d, a, c))[1],
        )
    assert calls == []


def test_the_default_is_the_benchmarks_best_method():
    """At every budget benchmarks/search_peers.py measured, the default has the best mean
    hypervolume over the seeds, among the methods run that far (a tie allowed: below its handover
    tpe-es is TPE, the same runs)."""
    figures = json.loads(PEERS_FIGURES.read_text())
    volumes = figures["hypervolume_mm_s_w"]  # method -> budget -> seed -> hypervolume
    for b in figures["budgets"]:
        means = {m: np.mean(list(v[str(b)].values())) for m, v in volumes.items() if v[str(b)]}
        assert search.SearchOptions(budget=b).method == search.default_method(b)
        robust_budget = b * (1 + robust.PERTURBED_VARIANTS)  # the same designs, each with its variants
        assert search.SearchOptions(budget=robust_budget, robust=True).method == search.default_method(b)
        assert means[search.default_method(b)] == max(means.values()), (b, means)


@pytest.mark.parametrize("name", ["nsga2", "pymoo-nsga2"])
def test_a_library_backed_method_refuses_an_older_state(name):
    """Optuna and pymoo mutate their own state: going on from an older state must raise, not ask
    from the library's newer one."""
    points = sampling.points(CONFIG)
    row = lambda k: {"climb_speed_m_s": 0.01 * k, "mean_power_w": 20.0 + k, "feasible": True, "finite": True}
    chosen = search.method(search.SearchOptions(method=name, budget=70))
    first = chosen.init(optimisers.Problem(CONFIG, points, [row(k) for k in range(len(points))], 4, CONFIG.seed))
    second, asked = chosen.ask(first)
    chosen.tell(second, [row(k) for k in range(len(asked))])
    with pytest.raises(optimisers.StaleState):
        chosen.ask(first)


def test_the_es_elite_never_worsens():
    rng = np.random.default_rng(0)
    optimiser = optax.adam(0.1)
    state = es.init(np.full(3, 0.5), 1.0, optimiser)
    elites = [state.elite_score]
    for _ in range(20):
        noise = rng.standard_normal((2, 3))
        points = es.ask(state, noise, 0.1)
        state = es.tell(state, points, noise, rng.random(len(points)) + 0.5, 0.1, optimiser)
        elites.append(state.elite_score)
    assert elites == sorted(elites, reverse=True) and elites[-1] < 1.0


def test_members_start_apart():
    weights = np.array([0.5, 0.5, 0.5])  # one weight thrice: the same best design would start all three
    table = [
        {"climb_speed_m_s": s, "mean_power_w": 20.0, "feasible": True, "finite": True, "fell": False, "reason": ""}
        for s in (0.01, 0.02, 0.03, 0.04)
    ]
    assert optimisers.distinct_starts(table, weights, optimisers.Scalarise(table, CONFIG.objectives)) == [3, 2, 1]


def test_scalarisation_is_scaled_by_feasible_designs_not_by_a_fall():
    # A fallen robot's "climb speed" is its slide (m/s): scaled by it, every real speed
    # difference would vanish and the search would minimise power alone.
    row = lambda speed, watts, ok, fell=False: {
        "climb_speed_m_s": speed,
        "mean_power_w": watts,
        "feasible": ok,
        "finite": True,
        "fell": fell,
        "reason": "" if ok else "fell",
    }
    table = [row(0.010, 20.0, True), row(0.014, 30.0, True), row(-40.0, 25.0, False, fell=True)]
    scalarise = optimisers.Scalarise(table, CONFIG.objectives)
    assert scalarise.ideal.tolist() == pytest.approx([0.014, 20.0])
    assert scalarise.scale.tolist() == pytest.approx([0.004, 10.0])
    assert scalarise(row(0.014, 30.0, True), 1.0) < scalarise(row(0.010, 30.0, True), 1.0)
    assert scalarise(table[2], 0.5) > max(scalarise(d, 0.5) for d in table[:2])


def test_perturbed_variants_move_each_quantity_by_its_tolerance():
    point = {"a1_m": 0.07, "a2_m": 0.06, "a3_m": 0.05, "a4_m": 0.055, "cup_area_factor": 0.8, "payload_kg": 0.5}
    signs = robust.corner_signs()
    nominal, *moved = robust.variants(point, signs)
    assert nominal == point
    for s, v in zip(signs, moved):
        # exact to round_sig's 6 significant digits
        assert [v[f] - point[f] for f in robust.LINKS] == pytest.approx(list(s[:4] * 0.002), abs=1e-7)
        assert v["cup_area_factor"] == pytest.approx(0.8 * (1 + 0.1 * s[4]), rel=1e-6)
        assert v["payload_kg"] == pytest.approx(0.5 * (1 + 0.2 * s[5]), rel=1e-6)
    assert (signs[0::2] == -signs[1::2]).all()  # corners and their opposites: each quantity both ways


@pytest.fixture(scope="module")
def robust_search(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robust")
    return folder, run(folder, "es", robust=True, budget=100)


def test_the_robust_objective_is_the_worst_case_over_the_variants(robust_search):
    folder, front = robust_search
    table = read(folder)
    assert len(table) == 100 // (1 + robust.PERTURBED_VARIANTS)
    rows = [
        tables.typed({k: v for k, v in r.items() if k != "variant"}) | {"variant": int(r["variant"])}
        for r in tables.read_csv(folder / search.ROBUST_RESULTS_CSV)
    ]
    per_variant = search.variant_tables(rows, 1 + robust.PERTURBED_VARIANTS, CONFIG)
    for k, d in enumerate(table):
        group = [t[k] for t in per_variant]
        assert d["climb_speed_m_s"] == min(g["climb_speed_m_s"] for g in group)
        assert d["mean_power_w"] == max(g["mean_power_w"] for g in group)
        assert d["feasible"] == all(g["feasible"] for g in group)
    assert len(tables.read_csv(folder / "results.csv")) == len(table) * len(CONFIG.inclinations_deg)  # nominal only
    assert all(d["feasible"] for d in front)


def test_the_front_is_re_evaluated_off_the_nominal_point(robust_search):
    folder, front = robust_search
    summary = robust.read_summary(folder)
    assert [r["design_id"] for r in summary] == [d["design_id"] for d in front]
    runs = tables.read_csv(folder / robust.ROBUSTNESS_RESULTS_CSV)
    angles = sorted({float(r["inclination_deg"]) for r in runs})
    assert angles == [0.0, 30.0, 60.0, 75.0, 90.0]
    for k, r in enumerate(summary):
        mine = [x for x in runs if int(x["design_id"]) == k]
        assert len(mine) == len(angles) * (1 + robust.PERTURBED_VARIANTS)
        at_60 = next(x for x in mine if x["variant"] == "0" and float(x["inclination_deg"]) == 60.0)
        assert r["feasible_at_60_deg"] == (at_60["feasible"] == "True")
        assert r["stays_feasible"] == all(x["feasible"] == "True" for x in mine)
        assert r["worst_climb_speed_m_s"] <= r["climb_speed_m_s"]


def test_report_robust_reevaluates_a_folder_and_says_which_designs_stay_feasible(searched, tmp_path):
    folder, front = searched
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy)
    summary = search.reevaluate_folder(copy, fake_evaluate)
    assert len(summary) == len(front)
    text = render(copy)
    assert "## Off the nominal point" in text
    assert f"{sum(r['stays_feasible'] for r in summary)} of {len(front)} stay feasible at every angle" in text


def test_bad_options_are_one_line_errors():
    with pytest.raises(ValueError, match="pairs"):
        search.SearchOptions(pairs=0)
    with pytest.raises(ValueError, match="method: expected one of es, nsga2"):
        search.SearchOptions(method="bayes")
    with pytest.raises(ValueError, match="budget"):
        search.SearchOptions(budget=0)
    with pytest.raises(ValueError, match="budget: must be >= 1, got -5"):  # checked before the default method reads it
        search.SearchOptions(budget=-5)


def test_the_command_refuses_bad_input_in_one_line(tmp_path, capsys):
    assert cli.main(["search", "sweeps/quick.toml", "--budget", "0", "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip() == "wallbot search: error: budget: must be >= 1, got 0"
    with pytest.raises(SystemExit):  # argparse names the choices
        cli.main(["search", "sweeps/quick.toml", "--method", "bayes"])
    assert not (tmp_path / "out").exists()
