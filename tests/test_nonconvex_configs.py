"""The Chapter 5 scenarios load and build the controller they name."""

from pathlib import Path

import numpy as np
import pytest

from hetcov.control.factory import make_controller
from hetcov.control.geodesic import GeodesicController
from hetcov.control.heuristic import HeuristicController
from hetcov.scenario.load import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("path, cls, d", [
    ("configs/thesis/ch5_nonconvex.yaml", HeuristicController, 0.0),
    ("configs/thesis/ch5_nonconvex_heuristic.yaml", HeuristicController, 2052.24),
    ("configs/examples/geodesic_notch.yaml", GeodesicController, None),
    ("configs/examples/geodesic_L_obstacle.yaml", GeodesicController, None),
])
def test_config_builds_its_controller(path, cls, d):
    sc = load_scenario(ROOT / path)
    ctrl = make_controller(sc)
    assert type(ctrl) is cls
    if d is not None:
        assert ctrl.d == d and ctrl.c == 0.5 and ctrl.clock == "seconds"
    else:
        assert list(ctrl.model.kinds) == [0] * 5 + [1] * 5 + [2] * 5
    # the thesis' unit-square start, agents 1-5 single, 6-10 double, 11-15 unicycle
    i = np.arange(1, 16)
    start = np.c_[0.1 * (i % 4), 0.1 * np.floor(i / np.sqrt(15))]
    assert np.allclose(sc.initial_poses[:, :2], start)
    dec = ctrl.step(0.0, sc.initial_poses, np.ones(15, bool))
    assert sc.region.contains(dec.setpoints).all()


def test_heuristic_config_has_the_thesis_codes_strength():
    """Table 5.1's d = 2 is the thesis code's, on a per-node density summing to 1 with D in pixels;
    the config carries it converted to hetcov's units (2052.24 on the notch, 2040.2 on the square)."""
    from hetcov.control.heuristic import thesis_code_strength
    sc = load_scenario(ROOT / "configs/thesis/ch5_nonconvex_heuristic.yaml")
    assert sc.nonconvex.heuristic.d == pytest.approx(thesis_code_strength(2.0, sc.region, sc.density),
                                                     rel=1e-6)
    assert thesis_code_strength(2.0, sc.region, sc.density) == pytest.approx(2 * 8551 / (250 / 3 * 0.1))
    square = load_scenario(ROOT / "configs/thesis/ch3_uniform_random.yaml")
    assert thesis_code_strength(2.0, square.region, square.density) == pytest.approx(2040.2)
