"""Moments on non-convex cells: exact density moments on an L-shaped region against a split into
rectangles, and the quadrature of D (distance to the boundary) against independent references."""

import numpy as np
import pytest
import shapely

from hetcov.scenario.schema import Density
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.distance import boundary_distance_moments, segment_distance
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
    assert m[0] == pytest.approx(2 / 3, rel=1e-14) and m.sum() == pytest.approx(10 / 3, rel=1e-14)
    assert f[0, 0] == pytest.approx(5 / 12, rel=1e-14) and f[0, 1] == pytest.approx(2 / 3, rel=1e-14)
    assert f.sum(0) == pytest.approx([20 / 3, 10 / 3], rel=1e-14)      # whole: ∫D q = (2, 1) ∫D


def test_thin_strip_cell_of_the_thesis_start():
    """At t = 0 in ch5_nonconvex_heuristic agent 11 at (0.3, 0.2) gets the strip [0.25, 10] x
    [0.15, 0.25], where D = y up to the 45-degree kink x + y = 10 and 10 - x after it. A quadrature
    that never samples the kink gets 0.195 for ∫D; the exact value is 9.75 (0.25^2 - 0.15^2) / 2 -
    (0.25^3 - 0.15^3) / 6 = 0.1929583..., and the heuristic's setpoint is the exact centroid."""
    from pathlib import Path

    from hetcov.control.heuristic import HeuristicController
    from hetcov.scenario import load_scenario
    sc = load_scenario(Path(__file__).resolve().parents[1] / "configs/thesis/ch5_nonconvex_heuristic.yaml")
    ctrl = HeuristicController.from_scenario(sc)
    dec = ctrl.step(0.0, sc.initial_poses, np.ones(15, bool))
    strip = dec.cells.geometries()[10]
    assert strip.symmetric_difference(shapely.box(0.25, 0.15, 10, 0.25)).area < 1e-12
    m, f = boundary_distance_moments([strip], sc.region)
    # closed forms: inner integrals over x are polynomials in y (degree <= 4), so Gauss-Legendre
    # with 3 points in y is exact
    yg, wg = np.polynomial.legendre.leggauss(3)
    y, w = 0.2 + 0.05 * yg, 0.05 * wg
    mass = np.sum(w * (y * (9.75 - y) + y * y / 2))
    fx = np.sum(w * (y * ((10 - y) ** 2 - 0.0625) / 2 + (500 - 1000 / 3) - (5 * (10 - y) ** 2 - (10 - y) ** 3 / 3)))
    fy = np.sum(w * y * (y * (9.75 - y) + y * y / 2))
    assert mass == pytest.approx(9.75 * (0.25 ** 2 - 0.15 ** 2) / 2 - (0.25 ** 3 - 0.15 ** 3) / 6, rel=1e-15)
    assert m[0] == pytest.approx(mass, rel=1e-13) and abs(m[0] - 0.195) > 2e-3
    assert f[0] == pytest.approx([fx, fy], rel=1e-13)
    w_h = ctrl.weight(0.0)
    area = 9.75 * 0.1
    phi = 1.0 / sc.region.area
    centroid = (phi * area * np.array([(0.25 + 10) / 2, 0.2]) + w_h * np.array([fx, fy])) / (phi * area + w_h * mass)
    assert dec.setpoints[10] == pytest.approx(centroid, abs=1e-12)


def _nested_quad(cell_box, D, kinks):
    """∫∫ D and ∫∫ D q over a box by nested adaptive Gauss-Kronrod (scipy), the inner integral split
    at the kinks of D (given as functions of x returning y values): an independent reference."""
    from scipy.integrate import quad
    x0, y0, x1, y1 = cell_box
    def inner(x, g):
        pts = sorted(y for k in kinks for y in np.atleast_1d(k(x)) if y0 < y < y1)
        return quad(lambda y: D(x, y) * g(x, y), y0, y1, points=pts or None, limit=200,
                    epsabs=1e-14, epsrel=1e-13)[0]
    out = []
    for g in (lambda x, y: 1.0, lambda x, y: x, lambda x, y: y):
        out.append(quad(lambda x: inner(x, g), x0, x1, limit=200, epsabs=1e-13, epsrel=1e-12)[0])
    return out[0], np.array(out[1:])


@pytest.mark.slow
@pytest.mark.parametrize("box, corner", [((1.0, 1.0, 1.9, 1.9), True), ((0.2, 1.2, 1.7, 1.95), True),
                                         ((2.1, 0.3, 3.0, 1.8), False)])
def test_distance_moments_at_a_reflex_corner_against_nested_quadrature(box, corner):
    """Near the L's reflex corner v = (2, 2) D = min(x, y, |q - v|, ...): kinks on the bisector y = x
    and on the parabolas |q - v| = y and |q - v| = x (focus v): the exact parabolic pieces."""
    region = Region.from_vertices(L_SHAPE)
    v = np.array([2.0, 2.0])
    D = lambda x, y: float(segment_distance(np.array([[x, y]]), region.segments)[0])
    kinks = [lambda x: x, lambda x: ((x - 2) ** 2 + 4) / 4, lambda x: 4 - x,
             lambda x: 2 + np.array([-1, 1]) * 2 * np.sqrt(max(x - 1, 0.0)), lambda x: 6 - x,
             lambda x: np.array([2.0]), lambda x: x - 2 + 0 * x]
    m, f = boundary_distance_moments([shapely.box(*box)], region)
    mr, fr = _nested_quad(box, D, kinks)
    assert m[0] == pytest.approx(mr, rel=1e-9)               # the reference's own accuracy
    assert f[0] == pytest.approx(fr, rel=1e-9)
    g = np.stack(np.meshgrid(np.linspace(box[0], box[2], 40), np.linspace(box[1], box[3], 40)), -1)
    g = g.reshape(-1, 2)
    nearest_corner = np.abs(np.hypot(*(g - v).T) - segment_distance(g, region.segments)) < 1e-12
    assert nearest_corner.any() == corner                     # the corner's parabolic pieces are in


def test_distance_moments_add_up_over_any_partition():
    """Cells of random points partition the region, so their D moments sum to the region's:
    the square's in closed form (layer cake: ∫ (10 - 2r)^2 dr = 1000/6), the others against the
    region itself as one cell."""
    rng = np.random.default_rng(4)
    square = Region.from_preset("square")
    pts = rng.uniform(0, 10, (12, 2))
    m, f = boundary_distance_moments(voronoi_cells(pts, square).geometries(), square)
    assert m.sum() == pytest.approx(1000 / 6, rel=1e-13) and f.sum(0) == pytest.approx([5000 / 6] * 2, rel=1e-13)
    for region in (Region.from_preset("notch"), Region.from_preset("L-obstacle"),
                   Region.from_vertices([(0, 0), (10, 0), (10, 10), (0, 10)], holes=[[(3, 3), (7, 3), (7, 7), (3, 7)]])):
        pts = rng.uniform(0, 10, (30, 2))
        pts = pts[region.contains(pts)][:15]
        m, f = boundary_distance_moments(voronoi_cells(pts, region).geometries(), region)
        M, F = boundary_distance_moments([region.polygon], region)
        assert m.sum() == pytest.approx(M[0], rel=1e-12) and f.sum(0) == pytest.approx(F[0], rel=1e-12)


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


def _layer_cake(cell, region, r_max, panels=48, order=8, quad_segs=1024):
    """∫_C D and ∫_C D q = ∫_0^rmax [∫_{C ∩ {D >= r}} (1, q)] dr with {D >= r} from shapely buffers
    (their arcs are polygons: the area error falls as quad_segs^-2)."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0, r_max, panels + 1)
    boundary = region.polygon.boundary
    mass, first = 0.0, np.zeros(2)
    for a, b in zip(edges[:-1], edges[1:]):
        for xi, wi in zip(x, w):
            r = 0.5 * (a + b) + 0.5 * (b - a) * xi
            level = region.polygon.difference(boundary.buffer(r, quad_segs=quad_segs))
            A, F = _ring_moments(cell.intersection(level))
            mass += 0.5 * (b - a) * wi * A
            first += 0.5 * (b - a) * wi * F
    return mass, first


@pytest.mark.slow
def test_distance_moments_L_region_against_layer_cake():
    region = Region.from_vertices(L_SHAPE)
    geoms = voronoi_cells(L_POINTS, region).geometries()
    m, f = boundary_distance_moments(geoms, region)
    for i in (1, 3):                                  # a convex cell and the reflex-corner cell
        mr, fr = _layer_cake(geoms[i], region, r_max=1.5, quad_segs=1024 if i == 1 else 2048)
        assert abs(m[i] - mr) < 2e-8 * mr
        assert np.allclose(f[i], fr, rtol=2e-8)
