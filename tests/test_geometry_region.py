import numpy as np
import pytest
import shapely

from hetcov.geometry.region import Region


def test_presets_area_and_orientation():
    sq = Region.from_preset("square")
    assert sq.area == pytest.approx(100.0) and sq.bounds == (0.0, 0.0, 10.0, 10.0)
    assert sq.diameter == pytest.approx(np.sqrt(200))
    notch = Region.from_preset("notch")
    assert notch.area == pytest.approx(100 - 10 / 3 * 5)
    lob = Region.from_preset("L-obstacle")
    assert lob.area == pytest.approx(100 - (10 / 3) * (5 - 10 / 3) - 2.5 * 5)
    for r in (sq, notch, lob):
        assert r.polygon.exterior.is_ccw
    assert sq.is_convex and not notch.is_convex and not lob.is_convex


def test_unknown_preset():
    with pytest.raises(ValueError, match="unknown region preset"):
        Region.from_preset("circle")


@pytest.mark.parametrize("ext, holes, msg", [
    ([[0, 0], [1, 1], [1, 0], [0, 1]], (), "Self-intersection"),
    ([[0, 0], [1, 1]], (), "at least 3"),
    ([[0, 0], [1, 1], [2, 2]], (), "zero area|invalid"),
    ([[0, 0], [1, 0], [1, 1], [0, 1]], [[[2, 2], [3, 2], [3, 3]]], "invalid polygon"),
    ([[0, 0], [1, 0], [float("nan"), 1]], (), "finite"),
    ("abc", (), "vertices"),
])
def test_invalid_polygons(ext, holes, msg):
    with pytest.raises(ValueError, match=msg):
        Region.from_vertices(ext, holes)


def test_holes_cw_and_area():
    r = Region.from_vertices([[0, 0], [10, 0], [10, 10], [0, 10]], [[[4, 4], [6, 4], [6, 6], [4, 6]]])
    assert r.area == pytest.approx(96.0)
    assert not r.polygon.interiors[0].is_ccw
    assert not r.is_convex


def test_contains_distances_against_shapely():
    rng = np.random.default_rng(0)
    for r in (Region.from_preset("notch"), Region.from_preset("L-obstacle"),
              Region.from_vertices([[0, 0], [10, 0], [10, 10], [0, 10]], [[[4, 4], [6, 4], [6, 6], [4, 6]]])):
        q = rng.uniform(-3, 13, (500, 2))
        pts = shapely.points(q)
        assert np.array_equal(r.contains(q), shapely.intersects(r.polygon, pts))
        np.testing.assert_allclose(r.distance_outside(q), shapely.distance(r.polygon, pts), atol=1e-12)
        np.testing.assert_allclose(r.boundary_distance(q), shapely.distance(r.polygon.boundary, pts),
                                   atol=1e-12)


def test_boundary_counts_as_inside():
    sq = Region.from_preset("square")
    q = np.array([[0, 0], [10, 5], [5, 10], [5, 5], [10.001, 5]])
    assert sq.contains(q).tolist() == [True, True, True, True, False]
    np.testing.assert_allclose(sq.boundary_distance(q), [0, 0, 0, 5, 0.001], atol=1e-12)
