"""Our hypervolume and Pareto ranks against moocore's and pymoo's, which nobody here wrote."""

import numpy as np
import pytest

from wallbot_mjx.study import pareto

moocore = pytest.importorskip("moocore")


def cloud(seed: int, n: int = 80) -> np.ndarray:
    """Speed-like and power-like values with exact ties and points beyond the reference."""
    rng = np.random.default_rng(seed)
    values = np.column_stack([rng.random(n) * 0.02, 15 + 30 * rng.random(n)])
    values[:10] = values[10:20]  # exact ties
    values[20:25, 0] = values[30:35, 0]  # ties in one objective
    return np.round(values, 4 + seed % 3)


@pytest.mark.parametrize("seed", range(6))
def test_hypervolume_matches_moocore_and_pymoo(seed):
    from pymoo.indicators.hv import HV

    values, reference = cloud(seed), (0.001, 40.0)  # some points slower or thirstier than the reference
    ours = pareto.hypervolume_2d(values, [True, False], reference)
    theirs = moocore.hypervolume(values, ref=reference, maximise=[True, False])
    minimised = values * [-1.0, 1.0]  # pymoo minimises every objective
    inside = minimised[(minimised < [-reference[0], reference[1]]).all(1)]
    pymoo_value = HV(ref_point=np.array([-reference[0], reference[1]]))(inside)
    # The same sum of rectangles in float64, in another order: equal to rounding.
    assert ours == pytest.approx(theirs, rel=1e-12) and ours == pytest.approx(pymoo_value, rel=1e-12)
    assert ours > 0


@pytest.mark.parametrize("seed", range(6))
def test_pareto_ranks_match_moocore(seed):
    values = cloud(seed)
    np.testing.assert_array_equal(
        pareto.ranks(values, [True, False]), moocore.pareto_rank(values, maximise=[True, False])
    )
