"""Moments on non-convex cells: exact density moments on an L-shaped region against a split into
rectangles, and the quadrature of D (distance to the boundary) against independent references."""

import numpy as np
import pytest
import shapely

from hetcov.scenario.schema import Density
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.distance import boundary_distance_moments
from hetcov.geometry.region import Region

L_SHAPE = [(0, 0), (6, 0), (6, 2), (2, 2), (2, 6), (0, 6)]
L_SPLIT = [[(0, 0), (6, 0), (6, 2), (0, 2)], [(0, 2), (2, 2), (2, 6), (0, 6)]]
L_POINTS = np.array([[1.0, 1.0], [4.5, 0.7], [0.8, 4.5], [1.9, 1.9]])


def _densities(region):
    from hetcov.density import make_density
    uniform = make_density(Density.parse({"kind": "uniform", "normalise": False}), region)
    mixture = make_density(Density.parse({"kind": "gaussian_mixture", "normalise": False,
                            "components": [{"weight": 1.0, "mean": [1.5, 1.5], "sigma": 1.2},
                                           {"weight": 0.5, "mean": [4.0, 1.0],
                                            "cov": [[0.8, 0.2], [0.2, 0.5]]}]}), region)
    return uniform, mixture


@pytest.mark.parametrize("which", [0, 1])
def test_L_region_moments_equal_rectangle_split(which):
    region = Region.from_vertices(L_SHAPE)
    whole = _densities(region)[which].moments(voronoi_cells(L_POINTS, region))
    mass, first, second = 0.0, 0.0, 0.0
    for rect in L_SPLIT:
        part = Region.from_vertices(rect)
        m = _densities(part)[which].moments(voronoi_cells(L_POINTS, part))
        mass, first, second = mass + m.mass, first + m.first, second + m.second
    assert np.allclose(whole.mass, mass, rtol=1e-12, atol=1e-14)
    assert np.allclose(whole.first, first, rtol=1e-12, atol=1e-13)
    assert np.allclose(whole.second, second, rtol=1e-12, atol=1e-12)
    # the L-corner agent's cell is non-convex; its centroid must match the split too
    c_whole = whole.first / whole.mass[:, None]
    assert np.allclose(c_whole, first / mass[:, None], atol=1e-10)


def test_distance_moments_rectangle_closed_form():
    # Q = [0,4]x[0,2]; layer cake {D >= r} = [r, 4-r] x [r, 2-r]:
    # cell x < 1: ∫D = ∫_0^1 (1-r)(2-2r) dr = 2/3, ∫D x = 5/12, ∫D y = 2/3; whole: ∫D = 10/3
    region = Region.from_vertices([(0, 0), (4, 0), (4, 2), (0, 2)])
    cells = [shapely.box(0, 0, 1, 2), shapely.box(1, 0, 4, 2)]
    m, f = boundary_distance_moments(cells, region)
    assert abs(m[0] - 2 / 3) < 2e-5 * (2 / 3)
    assert abs(f[0, 0] - 5 / 12) < 2e-5
    assert abs(m.sum() - 10 / 3) < 2e-5 * (10 / 3)
    m7, f7 = boundary_distance_moments(cells, region, max_level=7)
    assert abs(m7[0] - 2 / 3) < 3e-7 and abs(f7[0, 0] - 5 / 12) < 2e-7
    assert abs(m7.sum() - 10 / 3) < 1e-6          # error falls as 4^-level: the kinks are O(h^2)


def _ring_moments(geom):
    """Area and first moment of a (Multi)Polygon by Green's theorem (independent of the library)."""
    from shapely.geometry.polygon import orient
    A, F = 0.0, np.zeros(2)
    for p in getattr(geom, "geoms", [geom]):
        if p.is_empty or p.geom_type != "Polygon":
            continue
        p = orient(p, 1.0)
        for ring in [p.exterior, *p.interiors]:
            c = np.asarray(ring.coords)
            x0, y0, x1, y1 = c[:-1, 0], c[:-1, 1], c[1:, 0], c[1:, 1]
            cr = x0 * y1 - x1 * y0
            A += cr.sum() / 2
            F += [((x0 + x1) * cr).sum() / 6, ((y0 + y1) * cr).sum() / 6]
    return A, F


def _layer_cake(cell, region, r_max, panels=48, order=8):
    """∫_C D and ∫_C D q = ∫_0^rmax [∫_{C ∩ {D >= r}} (1, q)] dr with {D >= r} from shapely buffers."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0, r_max, panels + 1)
    boundary = region.polygon.boundary
    mass, first = 0.0, np.zeros(2)
    for a, b in zip(edges[:-1], edges[1:]):
        for xi, wi in zip(x, w):
            r = 0.5 * (a + b) + 0.5 * (b - a) * xi
            level = region.polygon.difference(boundary.buffer(r, quad_segs=256))
            A, F = _ring_moments(cell.intersection(level))
            mass += 0.5 * (b - a) * wi * A
            first += 0.5 * (b - a) * wi * F
    return mass, first


@pytest.mark.slow
def test_distance_moments_L_region_against_layer_cake():
    region = Region.from_vertices(L_SHAPE)
    geoms = voronoi_cells(L_POINTS, region).geometries()
    m, f = boundary_distance_moments(geoms, region)
    for i in (0, 3):                                  # a convex cell and the reflex-corner cell
        mr, fr = _layer_cake(geoms[i], region, r_max=1.5)
        assert abs(m[i] - mr) < 5e-5 * mr
        assert np.allclose(f[i] / m[i], fr / mr, atol=5e-5)
