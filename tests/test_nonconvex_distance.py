"""D(q), the exact distance to the boundary of Q (holes included), against hand-computed points."""

import numpy as np
import pytest
import shapely

from hetcov.geometry.region import Region

T1, T2 = 10 / 3, 20 / 3                                 # the notch's corners (the thesis code's)
NOTCH_POINTS = [
    ((5.0, 2.5), 2.5),                                  # bottom and notch floor equally near
    ((1.0, 1.0), 1.0),
    ((2.0, 4.5), np.hypot(T1 - 2.0, 5.0 - 4.5)),        # nearest: the reflex corner (10/3, 5)
    ((5.0, 4.0), 1.0),                                  # notch floor below
    ((8.0, 8.0), 8.0 - T2),                              # right arm: notch wall x = 20/3
    ((1.5, 9.0), 1.0),                                  # left arm: top edge
    ((T1, 7.0), 0.0),                                   # on the notch wall
    ((7.0, 4.9), np.hypot(7.0 - T2, 0.1)),              # below the corner (20/3, 5), right of it
]

HOLE = [(3.0, 3.0), (7.0, 3.0), (7.0, 7.0), (3.0, 7.0)]
HOLED_POINTS = [
    ((5.0, 2.0), 1.0),                                  # between the bottom edge and the hole
    ((1.0, 5.0), 1.0),                                  # left wall
    ((2.5, 5.0), 0.5),                                  # hole's left side
]


def _region_points():
    notch = Region.from_preset("notch")
    holed = Region.from_vertices([(0, 0), (10, 0), (10, 10), (0, 10)], holes=[HOLE])
    return [(notch, NOTCH_POINTS), (holed, HOLED_POINTS)]


@pytest.mark.parametrize("case", [0, 1])
def test_boundary_distance_hand_computed(case):
    region, table = _region_points()[case]
    q = np.array([p for p, _ in table])
    expected = np.array([d for _, d in table])
    assert np.allclose(region.boundary_distance(q), expected, atol=1e-12)


def test_holed_corner_values():
    region = Region.from_vertices([(0, 0), (10, 0), (10, 10), (0, 10)], holes=[HOLE])
    q = np.array([[2.0, 2.0], [8.0, 8.0], [2.5, 2.5]])
    # (2, 2): walls at 2, hole corner (3, 3) at sqrt 2 -> sqrt 2; (2.5, 2.5): corner at sqrt(0.5)
    expected = np.array([np.sqrt(2.0), np.sqrt(2.0), np.sqrt(0.5)])
    assert np.allclose(region.boundary_distance(q), expected, atol=1e-12)


def test_boundary_distance_matches_shapely_on_random_points():
    rng = np.random.default_rng(3)
    for region in (Region.from_preset("notch"), Region.from_preset("L-obstacle"), _region_points()[1][0]):
        q = rng.uniform(0, 10, (2000, 2))
        q = q[region.contains(q)]
        assert np.allclose(region.boundary_distance(q), shapely.distance(region.polygon.boundary,
                                                                         shapely.points(q)), atol=1e-12)
