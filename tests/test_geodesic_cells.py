"""Exact geodesic cells (geometry.geodesic_cells) against closed forms, the exact pointwise distances,
the grid method at fine resolutions and Monte Carlo."""

import numpy as np
import pytest

from hetcov.control.outer import outer_step
from hetcov.density import GaussianMixture, Uniform, constant_value
from hetcov.density.base import region_cells
from hetcov.geometry import geodesic_cells as G
from hetcov.geometry.geodesic import GeodesicField, field_for, star_shaped_edges
from hetcov.geometry.region import Region

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
HOLE = [(3.0, 3.0), (7.0, 3.0), (7.0, 7.0), (3.0, 7.0)]
HOLED_AGENTS = np.array([[1.0, 1.0], [8.0, 2.0], [2.0, 8.5], [9.0, 9.0], [5.0, 1.5]])
START = np.array([[0.1, 0], [0.2, 0], [0.3, 0], [0, 0.1], [0.1, 0.1], [0.2, 0.1], [0.3, 0.1], [0, 0.2],
                  [0.1, 0.2], [0.2, 0.2], [0.3, 0.2], [0, 0.3], [0.1, 0.3], [0.2, 0.3], [0.3, 0.3]])


def _holed():
    return Region.from_vertices(SQUARE, holes=[HOLE])


def _located(cells, q):
    """Per point: the source whose piece holds it (-1: none, -2: more than one) and w_s + |q - s|."""
    src = np.full(len(q), -1)
    d = np.full(len(q), np.nan)
    for s, t0, t1, L, A, B, C, _ in cells.pieces:
        s = int(s)
        v = q - cells.sources[s]
        th = np.arctan2(v[:, 1], v[:, 0])
        rho = np.hypot(v[:, 0], v[:, 1])
        inside = (np.mod(th - t0, 2 * np.pi) < t1 - t0) & (rho * (A + B * np.cos(th) + C * np.sin(th)) < L)
        src[inside & (src >= 0) & (src != s)] = -2
        src[inside & (src == -1)] = s
        d[inside] = cells.weights[s] + rho[inside]
    return src, d


def _pointwise(region, P, res=0.2, tie=1e-9):
    """Every grid node lies in exactly one subcell, whose distance w_s + |q - s| is the exact geodesic
    distance to the nearest agent and whose owner is that agent (nodes within `tie` of a tie aside)."""
    f = field_for(region, res)
    cells = G.geodesic_cells(f, P, Uniform(), 1.0)
    dist = np.stack([f.distances(p)[0] for p in P])
    order = np.sort(dist, axis=0)
    clear = order[1] - order[0] > tie
    src, d = _located(cells, f.nodes)
    assert np.all(src[clear] >= 0), f.nodes[clear & (src < 0)][:5]
    np.testing.assert_allclose(d[clear], order[0][clear], rtol=0, atol=1e-12)
    assert np.array_equal(cells.owners[src[clear]], np.argmin(dist, axis=0)[clear])
    return cells


@pytest.mark.parametrize("seed", [5, 6])
def test_convex_region_gives_the_exact_euclidean_figures(seed):
    region = Region.from_vertices(SQUARE)
    density = Uniform().normalised(region)
    P = np.random.default_rng(seed).uniform(0.5, 9.5, (12, 2))
    cells = G.geodesic_cells(field_for(region, 0.5), P, density, constant_value(density))
    st = outer_step(P, region, density)
    np.testing.assert_allclose(cells.mass, st.mass, rtol=0, atol=1e-13)
    assert cells.H == pytest.approx(st.H, rel=1e-13)
    np.testing.assert_allclose(cells.g, st.centroid - P, rtol=0, atol=1e-12)


@pytest.mark.parametrize("region", [Region.from_preset("notch"), _holed()], ids=["notch", "holed"])
def test_the_uniform_closed_forms_equal_the_quadrature(region):
    """Triangles, the sec^3 integral and the rho closed forms against Gauss-Legendre in theta and rho."""
    density = Uniform().normalised(region)
    P = np.random.default_rng(4).uniform(0, 10, (40, 2))
    P = P[region.contains(P)][:12]
    f = field_for(region, 0.5)
    a = G.geodesic_cells(f, P, density, constant_value(density))
    b = G.geodesic_cells(f, P, density, None)
    np.testing.assert_allclose(a.mass, b.mass, rtol=0, atol=1e-13)
    assert a.H == pytest.approx(b.H, rel=1e-12)
    np.testing.assert_allclose(a.g, b.g, rtol=0, atol=1e-11)


def test_convex_region_under_a_gaussian_mixture():
    region = Region.from_vertices(SQUARE)
    density = GaussianMixture([0.6, 0.4], [[3.0, 4.0], [7.0, 6.5]],
                              [np.eye(2) * 4.0, [[6.0, 1.0], [1.0, 3.0]]])
    P = np.random.default_rng(7).uniform(0.5, 9.5, (10, 2))
    cells = G.geodesic_cells(field_for(region, 0.5), P, density, constant_value(density))
    st = outer_step(P, region, density)
    np.testing.assert_allclose(cells.mass, st.mass, rtol=1e-11, atol=0)
    assert cells.H == pytest.approx(st.H, rel=1e-11)
    np.testing.assert_allclose(cells.g, st.centroid - P, rtol=0, atol=1e-10)


@pytest.mark.parametrize("sigma", [1.0, 0.25, 0.05])
def test_convex_region_under_narrow_gaussians(sigma):
    """Gaussians narrow against the cells: the radial integrals in closed form and the pieces split to
    the density's length scale keep the exact Euclidean figures (Owen's T) where a fixed rule in theta
    and rho was off by 3e-4 (sigma 0.15) to 1e-1 (sigma 0.05)."""
    region = Region.from_vertices(SQUARE)
    rng = np.random.default_rng(11)
    density = GaussianMixture([1.0, 0.5], rng.uniform(1, 9, (2, 2)), sigma=sigma)
    P = rng.uniform(0.5, 9.5, (10, 2))
    cells = G.geodesic_cells(field_for(region, 0.5), P, density)
    st = outer_step(P, region, density)
    total = st.mass.sum()
    np.testing.assert_allclose(cells.mass, st.mass, rtol=0, atol=1e-11 * total)
    assert cells.H == pytest.approx(st.H, rel=1e-11)
    heavy = st.mass > 1e-6 * total
    np.testing.assert_allclose(cells.g[heavy], (st.centroid - P)[heavy], rtol=0, atol=1e-9)


@pytest.mark.parametrize("preset", ["notch", "L-obstacle"])
def test_the_radial_closed_forms_equal_fine_quadrature_in_rho(preset):
    """The geodesic cells under an anisotropic mixture with the radial integrals in closed form
    (ray_moments) against Gauss-Legendre in rho at 200 nodes and 40 in theta."""
    region = Region.from_preset(preset)
    density = GaussianMixture([0.6, 0.4, 0.3], [[2.5, 2.5], [7.5, 7.0], [5.0, 1.0]],
                              [np.eye(2) * 2.5, [[1.4, 0.5], [0.5, 0.6]], np.eye(2) * 0.3])
    P = np.random.default_rng(4).uniform(0, 10, (60, 2))
    P = P[region.contains(P)][:9]
    f = field_for(region, 0.5)
    closed = G.geodesic_cells(f, P, density)
    fine = G.geodesic_cells(f, P, density, rho_order=200, theta_order=40)
    total = fine.mass.sum()
    np.testing.assert_allclose(closed.mass, fine.mass, rtol=0, atol=1e-12 * total)
    assert closed.H == pytest.approx(fine.H, rel=1e-12)
    np.testing.assert_allclose(closed.g, fine.g, rtol=0, atol=1e-10)
    assert total == pytest.approx(density.moments(region_cells(region)).mass[0], rel=1e-12)


def test_holed_square_against_the_grid_and_its_own_higher_orders():
    """H_geo = 2.2223789617 (the figure 2.222379 measured earlier by the corrected grid); the grid at
    0.05 and 0.025 approaches it as h^2, and doubling the quadrature orders changes nothing."""
    region = _holed()
    density = Uniform().normalised(region)
    f = field_for(region, 0.5)
    cells = G.geodesic_cells(f, HOLED_AGENTS, density, constant_value(density))
    assert cells.H == pytest.approx(2.2223789617, abs=5e-11)
    assert cells.mass.sum() == pytest.approx(1.0, abs=1e-14)
    finer = G.geodesic_cells(f, HOLED_AGENTS, density, constant_value(density), theta_order=40,
                             ellipse=8.0)
    assert abs(finer.H - cells.H) < 1e-13
    np.testing.assert_allclose(finer.mass, cells.mass, rtol=0, atol=1e-14)
    np.testing.assert_allclose(finer.g, cells.g, rtol=0, atol=1e-13)
    errs = []
    st = outer_step(HOLED_AGENTS, region, density)
    for res in (0.05, 0.025):
        grid = field_for(region, res)
        _, m, H, g = grid.evaluate(HOLED_AGENTS, density(grid.nodes), exact=st)
        errs.append(abs(H - cells.H))
    assert errs[1] < 0.5 * errs[0] and errs[1] < 2e-6
    _pointwise(region, HOLED_AGENTS)


def test_holed_square_against_monte_carlo():
    region = _holed()
    density = Uniform().normalised(region)
    f = GeodesicField(region, 1.0)
    rng = np.random.default_rng(11)
    q = rng.uniform(0, 10, (120_000, 2))
    q = q[region.contains(q)]
    dist = np.stack([f.distances(p, q)[0] for p in HOLED_AGENTS])
    lab = np.argmin(dist, axis=0)
    N = len(q)
    cells = G.geodesic_cells(f, HOLED_AGENTS, density, constant_value(density))
    frac = np.bincount(lab, minlength=5) / N
    sigma = np.sqrt(frac * (1 - frac) / N)
    assert np.all(np.abs(cells.mass - frac) < 5 * sigma)
    vals = 0.5 * dist[lab, np.arange(N)] ** 2
    assert abs(cells.H - vals.mean()) < 5 * vals.std() / np.sqrt(N)


@pytest.mark.parametrize("preset", ["notch", "L-obstacle"])
def test_presets_pointwise_and_mass(preset):
    region = Region.from_preset(preset)
    rng = np.random.default_rng(3)
    for P in (START + 0.01, rng.uniform(0, 10, (60, 2))):
        P = P[region.contains(P)][:15]
        cells = _pointwise(region, P)
        total = region.area
        assert cells.mass.sum() == pytest.approx(total, rel=1e-13)


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["notch", "L-obstacle"])
def test_presets_the_grid_converges_to_the_exact_cells(preset):
    """The grid's cut cells converge irregularly (labels of the squares the boundaries cross), but
    halving 0.05 to 0.025 at least halves its distance to the exact cells (4-6x measured)."""
    region = Region.from_preset(preset)
    density = Uniform().normalised(region)
    P = np.random.default_rng(1).uniform(0, 10, (40, 2))
    P = P[region.contains(P)][:15]
    cells = G.geodesic_cells(field_for(region, 0.1), P, density, constant_value(density))
    st = outer_step(P, region, density)
    assert not star_shaped_edges(P, st.cells, region.polygon).all()
    errs = []
    for res in (0.05, 0.025):
        grid = field_for(region, res)
        _, m, H, g = grid.evaluate(P, density(grid.nodes), exact=st)
        errs.append((np.abs(m - cells.mass).max(), abs(H - cells.H)))
    assert errs[1][0] < errs[0][0] / 2 and errs[1][1] < errs[0][1] / 2
    assert errs[1][0] < 3e-5 and errs[1][1] < 3e-6


def test_hard_positions_keep_mass_and_distances():
    """Agents in shadows, 1e-9 from a reflex corner, two 1e-10 apart, one on an edge, one on a vertex."""
    region = Region.from_preset("L-obstacle")
    r = np.array([10 / 3, 5.0])
    P = np.array([[1.0, 1.0], [2.8, 9.0], [9.0, 9.0], r + [1e-9, 1e-9], [6.0, 2.0], [6.0, 2.0 + 1e-10],
                  [10.0, 5.0], [10.0, 0.0], [3.0, 6.0], [2.5, 9.5]])
    assert region.contains(P).all()
    cells = _pointwise(region, P, tie=1e-7)
    assert cells.mass.sum() == pytest.approx(region.area, rel=1e-13)
    assert cells.mass[5] == 0.0 and np.isnan(cells.g[5]).all()             # the later twin: no cell
    holed = _holed()
    Q = np.array([[3.0, 1.0], [3.0 - 1e-9, 2.0], [5.0, 9.0], [8.5, 5.0], [0.0, 5.0], [10.0, 10.0]])
    cells = _pointwise(holed, Q, tie=1e-7)
    assert cells.mass.sum() == pytest.approx(holed.area, rel=1e-13)


@pytest.mark.parametrize("preset", ["notch", "L-obstacle"])
def test_the_c_pass_and_numpy_agree(preset):
    if G.kernel() is None:
        pytest.skip("no C compiler on this machine: numpy is the only path")
    region = Region.from_preset(preset)
    density = Uniform().normalised(region)
    rng = np.random.default_rng(9)
    f = field_for(region, 0.1)
    for _ in range(5):
        P = rng.uniform(0, 10, (40, 2))
        P = P[region.contains(P)][:15]
        a = G.geodesic_cells(f, P, density, constant_value(density), use_c=True)
        b = G.geodesic_cells(f, P, density, constant_value(density), use_c=False)
        np.testing.assert_allclose(a.mass, b.mass, rtol=0, atol=1e-14)
        assert a.H == pytest.approx(b.H, abs=1e-13)
        np.testing.assert_allclose(a.g, b.g, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_random_teams_keep_the_mass_of_the_region():
    """Random teams of 1 to 24 on four regions (two with holes), every fourth with agents 1e-9 from
    reflex corners: the subcells tile Q (sum of masses = |Q| to 1e-11; 1e-14 typical), and the C pass
    gives numpy's figures."""
    regions = [Region.from_preset("notch"), Region.from_preset("L-obstacle"), _holed(),
               Region.from_vertices(SQUARE, holes=[[(2, 2), (4, 2), (4, 4), (2, 4)], [(6, 5), (8, 5), (7, 8)]])]
    rng = np.random.default_rng(0)
    for region in regions:
        f = field_for(region, 0.5)
        for trial in range(60):
            n = int(rng.integers(1, 25))
            P = rng.uniform(0, 10, (3 * n, 2))
            P = P[region.contains(P)][:n]
            if trial % 4 == 0:
                k = min(len(P), 2)
                P[:k] = f.reflex[rng.integers(0, len(f.reflex), k)] + rng.normal(0, 1e-9, (k, 2))
                P = P[region.contains(P)]
            if not len(P):
                continue
            cells = G.geodesic_cells(f, P, Uniform(), 1.0)
            assert cells.mass.sum() == pytest.approx(region.area, rel=1e-11), (trial, P)
            if G.kernel() is not None:
                ref = G.geodesic_cells(f, P, Uniform(), 1.0, use_c=False)
                np.testing.assert_allclose(cells.mass, ref.mass, rtol=0, atol=1e-12)


def test_the_controller_uses_the_exact_cells_and_the_grid_on_request():
    from hetcov.control.geodesic import GeodesicController
    from hetcov.scenario.schema import Nonconvex
    assert Nonconvex.parse({"partition": "geodesic"}).cells == "exact"
    with pytest.raises(ValueError, match="cells"):
        Nonconvex.parse({"cells": "bogus"})
    region = Region.from_preset("notch")
    density = Uniform().normalised(region)
    P = np.zeros((15, 3))
    P[:, :2] = START + 0.05
    st = outer_step(P[:, :2], region, density)
    assert not star_shaped_edges(P[:, :2], st.cells, region.polygon).all()
    exact = GeodesicController(region, density).step(0.0, P, None)
    cells = G.geodesic_cells(field_for(region, 0.1), P[:, :2], density, constant_value(density))
    np.testing.assert_array_equal(exact.masses, cells.mass)
    assert exact.extras["cost_geodesic"] == cells.H and exact.extras["geodesic_exact"] == 1.0
    grid = GeodesicController(region, density, cells="grid").step(0.0, P, None)
    f = field_for(region, 0.1)
    _, mass, H, _ = f.evaluate(P[:, :2], density(f.nodes), exact=st,
                               star=star_shaped_edges(P[:, :2], st.cells, region.polygon))
    np.testing.assert_array_equal(grid.masses, mass)
    assert grid.extras["cost_geodesic"] == H and grid.extras["geodesic_exact"] == 0.0


def test_agent_to_corner_sight_equals_segments_inside():
    regions = [Region.from_preset("notch"), Region.from_preset("L-obstacle"), _holed()]
    rng = np.random.default_rng(0)
    for region in regions:
        f = field_for(region, 0.5)
        fr = G._frame(f)
        P = np.vstack([rng.uniform(0, 10, (2000, 2)), f.reflex + 1e-9, START, [[10 / 3, 8.0], [5.0, 0.0]]])
        P = P[region.contains(P)]
        k = len(fr.reflex)
        ref = f.segments_inside(np.repeat(P, k, axis=0), np.tile(fr.reflex, (len(P), 1))).reshape(len(P), k)
        assert np.array_equal(G._see_reflex(f, fr, P), ref)


@pytest.mark.parametrize("nearest", [1, 24])
def test_large_teams_tie_the_nearest_first_and_certify_by_the_mass(monkeypatch, nearest):
    """80 agents: ties with the nearest sources only, certified by the total mass, give the figures of
    all ties; with one neighbour the subcells overlap, the total shows it and all ties are used."""
    region = Region.from_preset("L-obstacle")
    P = np.random.default_rng(12).uniform(0, 10, (200, 2))
    P = P[region.contains(P)][:80]
    f = field_for(region, 0.5)
    monkeypatch.setattr(G, "NEAREST", 10_000)
    full = G.geodesic_cells(f, P, Uniform(), 1.0)
    monkeypatch.setattr(G, "NEAREST", nearest)
    calls = []
    real = G._integrate
    monkeypatch.setattr(G, "_integrate", lambda *a: calls.append(a[-1].all()) or real(*a))
    fast = G.geodesic_cells(f, P, Uniform(), 1.0)
    assert calls == ([False, True] if nearest == 1 else [False])
    np.testing.assert_allclose(fast.mass, full.mass, rtol=0, atol=1e-12)
    assert fast.H == pytest.approx(full.H, rel=1e-12)
    np.testing.assert_allclose(fast.g, full.g, rtol=0, atol=1e-11)


def test_exact_outlines_lie_on_the_bisector_and_go_around_the_notch():
    from hetcov.viz.outlines import exact_geodesic_outlines, outlines_for
    square = Region.from_preset("square")
    lines = exact_geodesic_outlines(square, 0.5)(np.array([[2.5, 5.0], [7.5, 4.0]]), np.ones(2, bool))
    pts = np.concatenate(lines)
    dist = np.abs(5 * (pts[:, 0] - 5) - (pts[:, 1] - 4.5)) / np.hypot(5, 1)
    assert dist.max() < 1e-12                                   # exactly on the bisector
    assert pts[:, 1].min() == pytest.approx(0, abs=1e-12) and pts[:, 1].max() == pytest.approx(10, abs=1e-12)
    notch = Region.from_preset("notch")
    P = np.array([[1.5, 8.0], [8.5, 8.0]])
    lines = exact_geodesic_outlines(notch, 0.5)(P, np.ones(2, bool))
    pts = np.concatenate(lines)
    assert len(lines) >= 2 and pts[:, 1].max() <= 5.0 + 1e-9     # a hyperbola arc under the notch floor
    f = field_for(notch, 0.5)
    d0, d1 = f.distances(P[0], pts)[0], f.distances(P[1], pts)[0]
    np.testing.assert_allclose(d0, d1, rtol=0, atol=1e-9)        # every point ties the two agents
    assert outlines_for({"nonconvex": {"partition": "geodesic"}}, notch).__qualname__.startswith(
        "exact_geodesic_outlines")
