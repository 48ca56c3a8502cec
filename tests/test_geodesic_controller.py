"""The geodesic option keeps agents inside the region: a hole never gets an agent, while plain
clipping drives one into it from the same start."""

import numpy as np
import pytest

from hetcov.scenario.schema import Density
from hetcov.control.geodesic import GeodesicController, InnerModel
from hetcov.control.excursions import ExcursionMonitor
from hetcov.control.heuristic import HeuristicController
from hetcov.geometry.region import Region

from _nonconvex_sim import simulate_single

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
HOLE = [(3.0, 3.0), (7.0, 3.0), (7.0, 7.0), (3.0, 7.0)]


def _setup():
    from hetcov.density import make_density
    region = Region.from_vertices(SQUARE, holes=[HOLE])
    return region, make_density(Density.parse({"kind": "uniform", "normalise": True}), region)


@pytest.mark.parametrize("start", [[[1.0, 1.0]], [[0.5, 0.5], [1.5, 0.5], [0.5, 1.5]]])
def test_plain_clipping_enters_the_hole(start):
    region, density = _setup()
    ctrl = HeuristicController(region, density, d=0.0)
    simulate_single(ctrl, start, h=0.05, stop=3.0)
    assert ctrl.summary()["hole_entries"] >= 1


@pytest.mark.parametrize("start", [[[1.0, 1.0]], [[0.5, 0.5], [1.5, 0.5], [0.5, 1.5]]])
def test_geodesic_never_enters_the_hole(start):
    region, density = _setup()
    ctrl = GeodesicController(region, density, resolution=0.25)
    decisions, trace = simulate_single(ctrl, start, h=0.02, stop=6.0, outer_every=2, record=True)
    s = ctrl.summary()
    assert s["hole_entries"] == 0 and s["time_outside"] == 0.0 and s["max_excursion"] == 0.0
    assert region.contains(trace.reshape(-1, 2)).all()           # sub-sampled paths too
    cost = np.array([d.extras["cost_geodesic"] for d in decisions])
    assert cost[-1] < cost[0]
    assert np.all(np.diff(cost) <= 1e-6 * cost[0])               # a descent flow for H_geo


def test_unicycle_on_wall_does_not_reverse_out():
    # heading east on the left wall, target up-left: the polar law would back out of Q at once
    region, density = _setup()
    model = InnerModel([2])
    ctrl = GeodesicController(region, density, resolution=0.25, model=model)
    poses = np.array([[0.0, 1.0, 0.0, 0.0, 0.0]])
    dec = ctrl.step(0.0, poses, np.ones(1, bool))
    path = model.paths(poses, np.array([0]), dec.setpoints, np.ones(1))
    assert region.contains(path.reshape(-1, 2)).all()
    assert np.linalg.norm(dec.setpoints[0] - poses[0, :2]) > 0   # it does move


def test_excursion_monitor_hand_made_track():
    region, _ = _setup()
    mon = ExcursionMonitor(region)
    track = [[5.0, 1.0], [5.0, -0.5], [5.0, -0.2], [5.0, 1.0], [1.0, 1.0], [2.0, 5.0], [8.0, 5.0],
             [8.0, 9.0]]
    for k, p in enumerate(track):
        mon.observe(0.1 * k, 0.1, np.array([[p[0], p[1], 0, 0, 0]]))
    s = mon.summary()
    assert s["time_outside"] == pytest.approx(0.2)               # two samples below y = 0
    assert s["max_excursion"] == pytest.approx(0.5)
    assert s["hole_entries"] == 1                                # (2,5) -> (8,5) cuts the hole
    assert mon.timeseries()["outside_distance"].shape == (8, 1)


def test_lost_agent_gets_no_cell():
    region, density = _setup()
    model = InnerModel([0, 1, 2])
    ctrl = GeodesicController(region, density, resolution=0.25, model=model)
    poses = np.array([[1.0, 1.0, 0, 0, 0], [8.0, 1.0, 0, 0, 0], [1.0, 8.0, 0, 0, 0]])
    alive = np.array([True, False, True])
    dec = ctrl.step(0.0, poses, alive)
    assert dec.masses[1] == 0.0 and np.allclose(dec.setpoints[1], poses[1, :2])
    assert dec.masses[alive].sum() == pytest.approx(1.0, rel=1e-9)
    assert region.contains(dec.setpoints).all()
