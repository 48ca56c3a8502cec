"""Geodesic distances and the geodesic cost against hand-computed values and closed forms."""

import numpy as np
import pytest

from hetcov.scenario.schema import Density
from hetcov.control.outer import geodesic_cost, outer_step
from hetcov.geometry.geodesic import GeodesicField
from hetcov.geometry.region import Region

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
HOLE = [(3.0, 3.0), (7.0, 3.0), (7.0, 7.0), (3.0, 7.0)]


def _uniform(region):
    from hetcov.density import make_density
    return make_density(Density.parse({"kind": "uniform", "normalise": True}), region)


def test_notch_distances_hand_computed():
    f = GeodesicField(Region.from_preset("notch"), 0.2)
    assert np.allclose(sorted(map(tuple, f.reflex)), [(10 / 3, 5.0), (20 / 3, 5.0)])
    d, hop = f.distances(np.array([2.0, 8.0]), np.array([[8.0, 8.0], [2.0, 1.0], [5.0, 2.0]]))
    around = 2 * np.hypot(4 / 3, 3.0) + 10 / 3                 # via both reflex corners
    assert d[0] == pytest.approx(around, abs=1e-12)
    assert d[1] == pytest.approx(7.0, abs=1e-12)                # in sight
    assert d[2] == pytest.approx(np.hypot(4 / 3, 3.0) + np.hypot(5 / 3, 3.0), abs=1e-12)
    assert np.allclose(hop, [[10 / 3, 5.0], [2.0, 1.0], [10 / 3, 5.0]])


def test_hole_distances_hand_computed():
    f = GeodesicField(Region.from_vertices(SQUARE, holes=[HOLE]), 0.2)
    assert len(f.reflex) == 4                                   # every hole corner is reflex for Q
    d, _ = f.distances(np.array([5.0, 1.0]), np.array([[5.0, 9.0], [1.0, 5.0]]))
    assert d[0] == pytest.approx(2 * np.hypot(2.0, 2.0) + 4.0, abs=1e-12)  # two corners and a side
    assert d[1] == pytest.approx(np.hypot(4.0, 4.0), abs=1e-12)           # in sight past (3, 3)


@pytest.mark.parametrize("res", [0.2, 0.1])
def test_geodesic_cost_equals_euclidean_in_convex_region(res):
    region = Region.from_vertices(SQUARE)
    density = _uniform(region)
    pts = np.random.default_rng(5).uniform(0.5, 9.5, (12, 2))
    exact = outer_step(pts, region, density).H
    assert geodesic_cost(pts, region, density, res) == pytest.approx(exact, rel=1e-12)
    f = GeodesicField(region, res)                              # the raw grid, no exact shortcut
    _, mass, H, g = f.evaluate(pts, density(f.nodes))
    assert mass.sum() == pytest.approx(1.0, rel=1e-12)
    assert abs(H - exact) < 0.05 * res ** 2                     # O(h^2) midpoint/label error


def test_geodesic_cost_resolution_convergence_holed():
    region = Region.from_vertices(SQUARE, holes=[HOLE])
    density = _uniform(region)
    pts = np.array([[1.0, 1.0], [8.0, 2.0], [2.0, 8.5], [9.0, 9.0], [5.0, 1.5]])
    st = outer_step(pts, region, density)
    costs = []
    for r in (0.2, 0.1, 0.05):                                  # the grid, corrected by the exact figures
        f = GeodesicField(region, r)
        costs.append(f.evaluate(pts, density(f.nodes), exact=st)[2])
    assert abs(costs[1] - costs[2]) < 0.5 * abs(costs[0] - costs[1]) + 1e-7
    assert abs(costs[1] - costs[2]) < 1e-3 * costs[2]
    exact = geodesic_cost(pts, region, density, 0.05)           # the exact geodesic cells
    assert abs(costs[2] - exact) < abs(costs[1] - exact) and abs(costs[2] - exact) < 1e-5
    # the geodesic cost is never below the Euclidean one
    assert exact >= st.H - 1e-9
