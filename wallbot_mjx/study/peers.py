"""The peer methods of `wallbot search --method`, each through its library's own ask/tell, one
batch of `problem.batch` designs a generation, the initial sample told first:

    nsga2        Optuna's NSGA-II (NSGAIISampler, a population of one batch)
    tpe          Optuna's multi-objective TPE (TPESampler, multivariate, constant liar for batches)
    pymoo-nsga2  pymoo's NSGA-II over the unit cube (categorical fields by equal slices)
    sobol        no model: the sweep's Sobol sequence continued

Constraints reach each library its own way: Optuna's trial constraint (the count of broken
constraints, feasible at 0), pymoo's inequality constraint G <= 0. A design with no objective
values (not simulated, NaN) gets optimisers.NO_VALUE.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from wallbot_mjx.study import sampling
from wallbot_mjx.study.optimisers import Live, Method, Problem, objective_values, violations


class OptunaState(NamedTuple):
    problem: Problem
    study: Live  # of an optuna.Study: the library keeps the trials
    distributions: dict
    asked: list  # the trials of the generation asked last
    stamp: int = 0  # the step of `study` this state was made at


def _distributions(config) -> dict:
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    out = {}
    for f in config.varied:
        if f in config.choices:
            out[f] = CategoricalDistribution(config.choices[f])
        else:
            low, high = config.ranges[f]
            out[f] = IntDistribution(low, high) if isinstance(low, int) else FloatDistribution(low, high)
    return out


def optuna_method(kind: str) -> Method:
    """Optuna's sampler `kind` ('nsga2' or 'tpe') by ask/tell."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)

    def ask_trials(state: OptunaState, count: int, enqueue: list[dict] = ()) -> list:
        study = state.study.check(state.stamp)
        for point in enqueue:  # the initial sample: asked, so that NSGA-II counts it as its first generation
            study.enqueue_trial({f: _inside(state.distributions[f], point[f]) for f in state.distributions})
        return [study.ask(state.distributions) for _ in range(count)]

    def tell_trials(state: OptunaState, trials: list, rows: list[dict]) -> OptunaState:
        study, objectives = state.study.check(state.stamp), state.problem.config.objectives
        for trial, row in zip(trials, rows):
            trial.set_constraint("violations", violations(row))
            study.tell(trial, objective_values(row, objectives))
        return state._replace(asked=[], stamp=state.study.advance(state.stamp))

    def init(problem: Problem) -> OptunaState:
        directions = ["maximize" if s == "max" else "minimize" for s in problem.config.objectives.values()]
        if kind == "nsga2":
            sampler = optuna.samplers.NSGAIISampler(population_size=problem.batch, seed=problem.seed)
        else:
            sampler = optuna.samplers.TPESampler(seed=problem.seed, multivariate=True, constant_liar=True,
                                                 n_startup_trials=len(problem.points))
        state = OptunaState(problem, Live(optuna.create_study(directions=directions, sampler=sampler)),
                            _distributions(problem.config), [])
        return tell_trials(state, ask_trials(state, len(problem.points), problem.points), problem.rows)

    def ask(state: OptunaState):
        trials = ask_trials(state, state.problem.batch)
        base = sampling.base_point(state.problem.config)
        points = [{**base, **{f: _rounded(v) for f, v in t.params.items()}} for t in trials]
        return state._replace(asked=trials, stamp=state.study.advance(state.stamp)), points

    def tell(state: OptunaState, rows: list[dict]) -> OptunaState:
        return tell_trials(state, state.asked, rows)

    return Method(init, ask, tell)


def _inside(distribution, value):
    """An initial point's value as its distribution holds it (the baseline may lie outside a range)."""
    if hasattr(distribution, "choices"):
        return value if value in distribution.choices else distribution.choices[0]
    return type(value)(min(max(value, distribution.low), distribution.high))


def _rounded(value):
    return sampling.round_sig(value) if isinstance(value, float) else value


class PymooState(NamedTuple):
    problem: Problem
    algorithm: Live  # of pymoo's NSGA2: the library keeps the population
    pymoo_problem: object
    asked: object  # the pymoo Population asked last
    stamp: int = 0  # the step of `algorithm` this state was made at


def pymoo_nsga2_method() -> Method:
    from pymoo.algorithms.moo.nsga2 import NSGA2  # here, not at the top: pymoo takes a while to import
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.core.termination import NoTermination
    from pymoo.problems.static import StaticProblem

    def tell_population(state: PymooState, population, rows: list[dict]) -> PymooState:
        algorithm, objectives = state.algorithm.check(state.stamp), state.problem.config.objectives
        sign = np.array([-1.0 if s == "max" else 1.0 for s in objectives.values()])  # pymoo minimises
        values = np.array([objective_values(r, objectives) for r in rows]) * sign
        broken = np.array([[violations(r)] for r in rows], float)
        Evaluator().eval(StaticProblem(state.pymoo_problem, F=values, G=broken), population)
        algorithm.tell(infills=population)
        return state._replace(asked=None, stamp=state.algorithm.advance(state.stamp))

    def init(problem: Problem) -> PymooState:
        cube = np.array([sampling.to_cube(problem.config, p) for p in problem.points])
        dims = cube.shape[1]
        pymoo_problem = PymooProblem(n_var=dims, n_obj=2, n_ieq_constr=1, xl=np.zeros(dims), xu=np.ones(dims))
        algorithm = NSGA2(pop_size=problem.batch, sampling=cube)
        algorithm.setup(pymoo_problem, termination=NoTermination(), seed=problem.seed, verbose=False)
        state = PymooState(problem, Live(algorithm), pymoo_problem, None)
        return tell_population(state, algorithm.ask(), problem.rows)  # the first ask is the sampling: the initial sample

    def ask(state: PymooState):
        population = state.algorithm.check(state.stamp).ask()
        state = state._replace(asked=population, stamp=state.algorithm.advance(state.stamp))
        return state, sampling.from_cube(state.problem.config, population.get("X"))

    def tell(state: PymooState, rows: list[dict]) -> PymooState:
        return tell_population(state, state.asked, rows)

    return Method(init, ask, tell)


class SobolState(NamedTuple):
    problem: Problem
    drawn: int  # Sobol points used so far (design 0, the baseline, is none of them)


def sobol_method() -> Method:
    def init(problem: Problem) -> SobolState:
        return SobolState(problem, len(problem.points) - 1)

    def ask(state: SobolState):
        config, n = state.problem.config, state.problem.batch
        cube = sampling.UNIT_CUBES["sobol"](state.drawn + n, len(config.varied), config.seed)[state.drawn:]
        return state._replace(drawn=state.drawn + n), sampling.from_cube(config, cube)

    def tell(state: SobolState, rows: list[dict]) -> SobolState:
        return state

    return Method(init, ask, tell)
