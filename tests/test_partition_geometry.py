"""Power, speed-weighted (Apollonius) and limited-range cells: areas against an independent fine-grid
labelling, exact arc moments against polygonal refinements of the arcs, equal weights against the
Voronoi cells, Gaussian caps against refined quadrature."""

import numpy as np
import pytest
import shapely

from hetcov.density import GaussianMixture, Uniform, cell_moments
from hetcov.geometry.apollonius import speed_cells
from hetcov.geometry.arcs import arc_points, cap_integrals, cap_moments, cell_outlines, \
    quadrature_cap_moments, SERIES_BELOW
from hetcov.geometry.cells import Cells, voronoi_cells
from hetcov.geometry.limited import limited_voronoi_cells
from hetcov.geometry.moments import polygon_moments
from hetcov.geometry.power import power_cells
from hetcov.geometry.region import Region

GRID = 800
HOLED = Region.from_vertices([[0, 0], [10, 0], [10, 10], [0, 10]],
                             holes=[[[3, 3], [5, 3], [5, 6], [3, 6]], [[6.5, 6.5], [8.5, 7], [7, 8.5]]])
REGIONS = {"square": Region.from_preset("square"), "L-obstacle": Region.from_preset("L-obstacle"),
           "holed": HOLED}


def team(region, n=15, seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(0, 10, (8 * n, 2))
    return pts[region.contains(pts)][:n]


def grid_labels(region, score):
    """Pixel centres of a GRID x GRID raster of the bounding box inside the region, and the label
    of each (argmin of score (k, n)); returns the pixel area too."""
    x0, y0, x1, y1 = region.bounds
    hx, hy = (x1 - x0) / GRID, (y1 - y0) / GRID
    X, Y = np.meshgrid(x0 + hx * (np.arange(GRID) + 0.5), y0 + hy * (np.arange(GRID) + 0.5))
    q = np.column_stack([X.ravel(), Y.ravel()])
    q = q[region.contains_strict(q)]
    labels = np.concatenate([np.argmin(score(q[a:a + 200_000]), axis=1) for a in range(0, len(q), 200_000)])
    return labels, hx * hy


@pytest.mark.parametrize("name", list(REGIONS))
def test_power_cell_areas_against_a_fine_grid(name):
    region = REGIONS[name]
    p = team(region)
    w = np.random.default_rng(1).uniform(0, 4, len(p))
    m = polygon_moments(power_cells(p, w, region)).mass
    labels, px = grid_labels(region, lambda q: ((q[:, None] - p[None]) ** 2).sum(-1) - w[None])
    grid = np.bincount(labels, minlength=len(p)) * px
    assert abs(m.sum() - region.area) < 1e-12 * region.area
    assert np.abs(grid - m).max() < 1e-3 * region.area


@pytest.mark.parametrize("name", list(REGIONS))
def test_speed_cell_areas_against_a_fine_grid(name):
    region = REGIONS[name]
    p = team(region)
    v = np.where(np.arange(len(p)) % 3 == 0, 1.0, np.where(np.arange(len(p)) % 3 == 1, 0.5, 1 / 3))
    cells = speed_cells(p, v, region)
    assert len(cells.arcs)
    m = cell_moments(Uniform(1.0), cells).mass
    labels, px = grid_labels(region, lambda q: ((q[:, None] - p[None]) ** 2).sum(-1) / v[None] ** 2)
    grid = np.bincount(labels, minlength=len(p)) * px
    assert abs(m.sum() - region.area) < 1e-11 * region.area
    assert np.abs(grid - m).max() < 1e-3 * region.area


def refined(cells, max_angle):
    """The same cells with every arc replaced by a polyline of its exact circle."""
    lines = arc_points(cells.arcs, max_angle)
    seg = [cells.segments] + [np.concatenate([pl[:-1], pl[1:]], 1) for pl in lines]
    left = [cells.left] + [np.full(len(pl) - 1, o) for pl, o in zip(lines, cells.arc_left)]
    right = [cells.right] + [np.full(len(pl) - 1, o) for pl, o in zip(lines, cells.arc_right)]
    return Cells(cells.n, None, None, None, cells.points, np.concatenate(seg), np.concatenate(left),
                 np.concatenate(right), cells.region, None, None)


@pytest.mark.parametrize("name", list(REGIONS))
def test_exact_arc_moments_against_polygonal_refinements(name):
    region = REGIONS[name]
    p = team(region, 12, seed=2)
    v = np.where(np.arange(len(p)) % 2 == 0, 1.0, 0.4)
    cells = speed_cells(p, v, region)
    exact = cell_moments(Uniform(1.0), cells)
    # the polygon of an arc of angle a with step h misses r^2 (h^2 / 12) a / 2 of each cap: the
    # difference of two refinements extrapolates to the exact value (Richardson, h^2 error)
    h = 2e-3
    coarse, fine = polygon_moments(refined(cells, 2 * h)), polygon_moments(refined(cells, h))
    extra = [(4 * f - c) / 3 for f, c in ((fine.mass, coarse.mass), (fine.first, coarse.first),
                                         (fine.second, coarse.second))]
    scale = region.area
    assert np.abs(exact.mass - extra[0]).max() < 1e-9 * scale
    assert np.abs(exact.first - extra[1]).max() < 1e-9 * scale * region.diameter
    assert np.abs(exact.second - extra[2]).max() < 1e-9 * scale * region.diameter ** 2
    assert np.abs(exact.mass - fine.mass).max() < 1e-5 * scale     # and the plain refinement is close


def arc(c, r, th0, sweep):
    return np.array([c[0] + r * np.cos(th0), c[1] + r * np.sin(th0), c[0] + r * np.cos(th0 + sweep),
                     c[1] + r * np.sin(th0 + sweep), c[0], c[1], r, sweep])


def test_cap_closed_forms_against_quadrature_in_every_regime():
    sweeps = [1e-5, 1e-3, 0.05, 2 * SERIES_BELOW - 1e-9, 2 * SERIES_BELOW + 1e-9, 1.0, 3.0, 3.3, 6.0,
              2 * np.pi, -0.7]
    arcs = np.array([arc((1.0, -2.0), 2.5, 0.4 + 0.3 * k, s) for k, s in enumerate(sweeps)])
    cm = cap_moments(arcs)
    qm = quadrature_cap_moments(arcs, lambda q: np.ones(len(q)), 0.1, 14)
    size = np.abs(cm.mass)
    assert np.all(np.abs(cm.mass - qm.mass) <= 1e-11 * size)
    assert np.all(np.abs(cm.first - qm.first).max(1) <= 1e-11 * size * 5)
    assert np.all(np.abs(cm.second - qm.second).max((1, 2)) <= 1e-11 * size * 25)
    # the full circle is the disk; a negative sweep is the same cap with the opposite sign
    assert cm.mass[sweeps.index(2 * np.pi)] == pytest.approx(np.pi * 2.5 ** 2, rel=1e-15)
    assert cm.mass[-1] == pytest.approx(-cap_moments(arc((1.0, -2.0), 2.5, 0.4, 0.7)[None]).mass[0], rel=1e-14)


def test_cap_series_and_closed_forms_agree_near_the_switch(monkeypatch):
    from hetcov.geometry import arcs
    b = SERIES_BELOW * np.array([0.8, 0.9, 0.999999, 1.2, 1.5])
    series = cap_integrals(b)
    monkeypatch.setattr(arcs, "SERIES_BELOW", 0.0)          # closed forms everywhere
    closed = cap_integrals(b)
    monkeypatch.setattr(arcs, "SERIES_BELOW", 10.0)         # the series everywhere
    far = cap_integrals(b)
    for k, (s, c) in enumerate(zip(series, closed)):
        # where both are used the closed form loses ~ eps / beta^(2 k) of its size to cancellation
        assert np.all(np.abs(s - c) <= 1e-12 * np.abs(c)), k
        assert np.all(np.abs(far[k][b >= SERIES_BELOW] - c[b >= SERIES_BELOW]) <= 1e-12 * np.abs(c[b >= SERIES_BELOW]))


def test_thin_cap_of_a_huge_circle_keeps_relative_accuracy():
    rho, beta = 1e7, 3e-7                               # chord 6 units long, sagitta 4.5e-7
    a = arc((0.0, 0.0), rho, -beta, 2 * beta)
    m = cap_moments(a[None]).mass[0]
    chord = 2 * rho * np.sin(beta)
    sagitta = 2 * rho * np.sin(0.5 * beta) ** 2
    assert m == pytest.approx(2 / 3 * chord * sagitta, rel=1e-12)       # the parabola's area, O(beta^2)
    assert m == pytest.approx(rho ** 2 * (2 / 3 * beta ** 3 - 2 / 15 * beta ** 5), rel=1e-14)


def test_equal_weights_and_speeds_give_the_voronoi_cells():
    for region in REGIONS.values():
        p = team(region, 20, seed=4)
        ref = polygon_moments(voronoi_cells(p, region))
        for cells in (power_cells(p, np.full(len(p), 2.5), region), speed_cells(p, np.full(len(p), 0.7), region)):
            got = cell_moments(Uniform(1.0), cells)
            assert np.abs(got.mass - ref.mass).max() < 1e-12 * region.area
            assert np.abs(got.centroid - ref.centroid).max() < 1e-12 * region.diameter


def test_power_diagram_of_many_agents_and_empty_cells():
    region = REGIONS["square"]
    rng = np.random.default_rng(5)
    p = rng.uniform(0, 10, (800, 2))                   # past the size where qhull's Voronoi is used
    w = rng.uniform(0, 0.05, 800)
    w[:3] = -50.0                                      # far below the others: cells vanish
    m = polygon_moments(power_cells(p, w, region)).mass
    assert abs(m.sum() - 100) < 1e-10
    assert np.all(m[:3] == 0)


def test_a_slow_agent_inside_a_fast_ones_cell_gets_a_disk():
    region = REGIONS["square"]
    p = np.array([[5.0, 5.0], [3.0, 5.0]])
    v = np.array([0.5, 1.0])
    cells = speed_cells(p, v, region)
    lam = 0.5
    rho = lam * 2.0 / (1 - lam ** 2)
    m = cell_moments(Uniform(1.0), cells)
    assert m.mass[0] == pytest.approx(np.pi * rho ** 2, rel=1e-14)
    assert m.mass[1] == pytest.approx(100 - np.pi * rho ** 2, rel=1e-14)
    centre = (p[0] - lam ** 2 * p[1]) / (1 - lam ** 2)
    assert np.allclose(m.centroid[0], centre, atol=1e-13)


def test_an_arc_crossing_a_hole_and_the_region_boundary():
    region = HOLED
    p = np.array([[2.0, 4.5], [1.0, 1.0], [9.0, 2.0], [6.0, 5.0]])
    v = np.array([0.3, 1.0, 1.0, 1.0])
    cells = speed_cells(p, v, region)
    m = cell_moments(Uniform(1.0), cells).mass
    score = lambda q: ((q[:, None] - p[None]) ** 2).sum(-1) / v[None] ** 2      # noqa: E731
    labels, px = grid_labels(region, score)
    assert np.abs(np.bincount(labels, minlength=4) * px - m).max() < 1e-3 * region.area
    assert abs(m.sum() - region.area) < 1e-11 * region.area


def test_gaussian_moments_over_arc_cells_against_refined_quadrature():
    region = REGIONS["holed"]
    p = team(region, 10, seed=6)
    v = np.where(np.arange(len(p)) % 2 == 0, 1.0, 0.45)
    cells = speed_cells(p, v, region)
    dens = GaussianMixture([1.0, 0.5], np.array([[2.0, 7.0], [7.5, 3.0]]),
                           np.array([[[1.2, 0.3], [0.3, 0.8]], [[0.5, 0.0], [0.0, 0.5]]]))
    got = cell_moments(dens, cells)
    polygon = dens.moments(cells.chord_cells())
    from hetcov.geometry.arcs import scatter_caps
    ref = polygon + scatter_caps(cells, quadrature_cap_moments(cells.arcs, dens, 0.1, 16))
    assert np.abs(got.mass - ref.mass).max() < 1e-13
    assert np.abs(got.first - ref.first).max() < 1e-12
    assert np.abs(got.second - ref.second).max() < 1e-11
    assert abs(got.mass.sum() - dens.total(region)) < 1e-13


@pytest.mark.parametrize("name", list(REGIONS))
def test_limited_range_cells(name):
    region = REGIONS[name]
    p = team(region, 12, seed=7)
    r = np.random.default_rng(8).uniform(0.8, 2.5, len(p))
    cells = limited_voronoi_cells(p, region, r)
    m = cell_moments(Uniform(1.0), cells)
    geoms = voronoi_cells(p, region).geometries()
    exact = [shapely.intersection(g, shapely.Point(c).buffer(ri, 4096)).area for g, c, ri in zip(geoms, p, r)]
    assert np.abs(m.mass - exact).max() < 1e-5                 # the buffer polygon's own error
    assert np.all(m.mass <= polygon_moments(voronoi_cells(p, region)).mass + 1e-12)
    far = limited_voronoi_cells(p, region, 1e3)
    assert np.abs(cell_moments(Uniform(1.0), far).mass - polygon_moments(voronoi_cells(p, region)).mass).max() < 1e-12


def test_cell_outlines_give_every_piece_once_with_arcs_sampled_from_their_circles():
    region = REGIONS["square"]
    p = team(region, 8, seed=9)
    v = np.where(np.arange(8) < 4, 1.0, 0.5)
    cells = speed_cells(p, v, region)
    lines, left, right = cell_outlines(cells, max_angle=0.01)
    assert len(lines) == len(cells.segments) + len(cells.arcs) == len(left) == len(right)
    for pl, a in zip(lines[len(cells.segments):], cells.arcs):
        assert np.allclose(np.hypot(*(pl - a[4:6]).T), a[6], rtol=1e-12)
        assert np.allclose(pl[0], a[:2]) and np.allclose(pl[-1], a[2:4])
    plain, _, _ = cell_outlines(voronoi_cells(p, region))
    assert all(len(pl) == 2 for pl in plain)


@pytest.mark.parametrize("sigma", [0.3, 1.0, 3.0])
def test_gaussian_caps_meet_the_stated_error_bound(sigma):
    from hetcov.density.gaussian import gaussian_cap_moments, gaussian_pdf
    rng = np.random.default_rng(int(10 * sigma))
    cov = sigma ** 2 * np.array([[1.0, 0.3], [0.3, 0.5]])
    size = 4 * min(1.0, sigma)                    # caps up to 4 sigma (4 units for wide Gaussians)
    arcs = np.array([arc(rng.uniform(-2, 2, 2), rng.uniform(0.05, size), rng.uniform(0, 6.3), rng.uniform(0.01, 6.28))
                     for _ in range(30)])
    got = gaussian_cap_moments(arcs, [1.0], np.zeros((1, 2)), cov[None])
    lo = float(np.sqrt(np.linalg.eigvalsh(cov).min()))
    ref = quadrature_cap_moments(arcs, lambda q: gaussian_pdf(q, np.zeros((1, 2)), cov[None])[:, 0], 0.75 * lo, 16,
                                 near=(np.zeros((1, 2)), [15 * sigma]))
    assert np.abs(got.mass - ref.mass).max() < 1e-12
    assert np.abs(got.first - ref.first).max() < 1e-12 * 5
    assert np.abs(got.second - ref.second).max() < 1e-12 * 25
