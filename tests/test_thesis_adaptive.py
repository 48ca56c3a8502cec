"""The thesis' discrete adaptive iteration (hetcov.reproduce.thesis_adaptive) reproduces its Chapter 4
reductions; its bugs are what the numbers depend on; the same iteration in hetcov's units with the
gains derived in hetcov.control.adaptive gives the same costs; the Chapter 4 configs carry those gains."""

from pathlib import Path

import numpy as np
import pytest

from hetcov.reproduce import thesis_adaptive as ta
from hetcov.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
@pytest.mark.parametrize("case", ta.CASES, ids=[c.name for c in ta.CASES])
def test_reproduces_the_thesis_within_one_point(case):
    r = ta.run_case(case.name)
    assert abs(r.reduction - case.reduction) < 1.0
    assert len(r.costs) == 100 and r.param_error[-1] < r.param_error[0]
    assert r.below_a_min > 0 and r.a_hat.min() < 0          # the unclamped step, kept


@pytest.mark.slow
def test_the_numbers_depend_on_the_scripts_bugs():
    assert ta.run("random", swap=False).reduction == pytest.approx(39.28, abs=0.01)
    assert ta.run("random", own_move=True).reduction == pytest.approx(49.92, abs=0.01)
    assert ta.run("random", centroid="true").reduction == pytest.approx(57.61, abs=0.01)
    assert ta.run("unit", swap=False, own_move=True).reduction == pytest.approx(93.49, abs=0.01)


@pytest.mark.slow
def test_same_iteration_in_hetcovs_units_with_the_derived_gains():
    """Gamma_j = Gamma_code c_j^2 / (dA Z), gamma_a = gamma_code dA Z / T, a_min_j = c_j a_min / Z: the
    script's iteration in hetcov's units gives the script's costs (up to rounding; the unit start is
    symmetric about x = y, so last-bit rounding decides its ties and moves it by up to 0.3 points)."""
    code, ours = ta.run("random"), ta.run("random", units="ours")
    np.testing.assert_allclose(ours.costs / ours.costs[0], code.costs / code.costs[0], rtol=1e-12)
    assert abs(ta.run("unit", units="ours").reduction - ta.run_case("adaptive_unit").reduction) < 0.3


def test_derived_gains_and_the_configs():
    g = ta.thesis_gains(period=10.0)
    assert g["Z"] == pytest.approx(6111.03, abs=0.01)
    assert g["Gamma"][:9] == pytest.approx(np.full(9, 3.3313e-3), rel=1e-4)
    assert g["Gamma"][9] == pytest.approx(1.5725e-8, rel=1e-4)
    assert g["gamma_a"] == pytest.approx(122.22, rel=1e-4)
    assert g["a_min"] == pytest.approx(np.r_[np.full(9, 0.1), 2.1727e-4], rel=1e-4)
    for case in ta.CASES:
        s = load_scenario(ROOT / "configs" / "thesis" / f"{case.scenario}.yaml")
        a = s.adaptive
        gains = ta.thesis_gains(period=s.timing.outer_period)
        assert a.estimate_constant and a.memory == "instantaneous"
        assert np.asarray(a.Gamma) == pytest.approx(gains["Gamma"], rel=1e-4)
        assert a.gamma_a == pytest.approx(gains["gamma_a"], rel=1e-4)
        assert np.asarray(a.a_min) == pytest.approx(gains["a_min"], rel=1e-4)
        # the script's numbering: 1-5 unicycles, 6-10 double, 11-15 single integrators, agent i at point i
        assert [x.kind for x in s.agents] == ["unicycle"] * 5 + ["double_integrator"] * 5 + ["single_integrator"] * 5
        px, py = ta.start(case.start)
        assert np.allclose(s.initial_poses[:, :2], np.column_stack([px, py]))
        assert s.timing.stop_time == 99 * s.timing.outer_period        # 100 outer steps, t = 0 .. 990
