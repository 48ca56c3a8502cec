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
    ("configs/thesis/ch5_nonconvex_heuristic.yaml", HeuristicController, 2.0),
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
