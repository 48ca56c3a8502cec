"""The thesis heuristic phi' = phi + d exp(-c tau) D: weights, reduction to plain clipping, and
fewer excursions than plain clipping from the thesis start (unit square, notch region)."""

import math

import numpy as np
import pytest

from hetcov.scenario.schema import Density
from hetcov.control.heuristic import HeuristicController, heuristic_weight
from hetcov.control.outer import outer_step
from hetcov.geometry.region import Region

from _nonconvex_sim import simulate_single, unit_square_start


def _notch():
    from hetcov.density import make_density
    region = Region.from_preset("notch")
    return region, make_density(Density.parse({"kind": "uniform", "normalise": True}), region)


def test_weight_and_clock():
    assert heuristic_weight(0.0) == 2.0
    assert heuristic_weight(4.0) == pytest.approx(2.0 * math.exp(-2.0))
    region, density = _notch()
    ctrl = HeuristicController(region, density, clock="iterations")
    poses = np.zeros((15, 5))
    poses[:, :2] = unit_square_start()
    alive = np.ones(15, bool)
    ws = [ctrl.step(100.0 * k, poses, alive).extras["heuristic_weight"] for k in range(3)]
    # iterations count 1, 2, ... as the thesis code's Lloyd counter: the first weight is d e^-0.5
    assert ws == pytest.approx([2.0 * math.exp(-0.5), 2.0 * math.exp(-1.0), 2.0 * math.exp(-1.5)])
    with pytest.raises(ValueError):
        HeuristicController(region, density, clock="hours")


def test_zero_weight_is_plain_clipping_and_costs_use_true_phi():
    region, density = _notch()
    pts = np.random.default_rng(2).uniform(0, 10, (40, 2))
    pts = pts[region.contains(pts)][:15]
    poses = np.zeros((15, 5))
    poses[:, :2] = pts
    alive = np.ones(15, bool)
    plain = HeuristicController(region, density, d=0.0).step(0.0, poses, alive)
    heur = HeuristicController(region, density).step(0.0, poses, alive)
    ref = outer_step(pts, region, density)
    assert np.allclose(plain.setpoints, ref.centroid, atol=1e-12)
    assert heur.H == pytest.approx(ref.H, rel=1e-12)             # cost under the true phi
    assert heur.H_centroid == pytest.approx(ref.H_centroid, rel=1e-12)
    assert np.allclose(heur.masses, ref.mass)
    # D pulls every centroid towards the interior: no setpoint nearer the boundary than plain's
    assert np.all(region.boundary_distance(heur.setpoints)
                  >= region.boundary_distance(plain.setpoints) - 1e-9)
    # lost agents get no cell and keep their pose as setpoint
    alive[3] = False
    dec = HeuristicController(region, density).step(0.0, poses, alive)
    assert dec.masses[3] == 0.0 and np.allclose(dec.setpoints[3], pts[3])


@pytest.mark.slow
def test_heuristic_cuts_time_outside_on_thesis_start():
    # the thesis' iteration view: setpoints held for 10 s (clock in iterations, as its code did)
    region, density = _notch()
    results = {}
    for name, ctrl in (("plain", HeuristicController(region, density, d=0.0)),
                       ("heuristic", HeuristicController(region, density, clock="iterations"))):
        decisions, _ = simulate_single(ctrl, unit_square_start(), h=0.05, stop=80.0,
                                       outer_every=200)
        results[name] = (ctrl.summary(), decisions[-1].H)
    plain, heur = results["plain"][0], results["heuristic"][0]
    assert plain["time_outside"] > 0.0 and plain["max_excursion"] > 0.05
    assert heur["time_outside"] < plain["time_outside"]
    assert heur["max_excursion"] < plain["max_excursion"]
