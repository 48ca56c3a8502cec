"""The fast non-convex paths against independent computations of the same figures.

D moments: the region cut once into parts (`_zones`) and cells clipped against them, for Voronoi cells
from their bisectors (`cell_distance_moments`) and for any polygons (`boundary_distance_moments`),
against the piece-by-piece computation on each cell's own convex pieces (`direct_distance_moments`)
and against nested quadrature split at D's kinks (more of that in test_nonconvex_moments). Geodesic step: the shadow-node
evaluation against evaluating every node from every agent, and the batched tests against their
one-at-a-time forms."""

import numpy as np
import pytest
import shapely

from hetcov.control.outer import outer_step
from hetcov.density import Uniform
from hetcov.geometry import distance as dist
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.geodesic import field_for, star_shaped_edges, star_shaped_mask
from hetcov.geometry.region import Region

HOLED = Region.from_vertices([(0, 0), (10, 0), (10, 10), (0, 10)], holes=[[(3, 3), (7, 3), (7, 7), (3, 7)]])


def _regions():
    return [Region.from_preset("notch"), Region.from_preset("L-obstacle"), HOLED]


def _scenes(region, rng, count):
    """Point sets inside the region: spread out, and clustered in a corner (thin cells)."""
    out = []
    for k in range(count):
        pts = rng.uniform(0, 10, (60, 2)) if k % 2 else rng.uniform(0, 3, (60, 2))
        out.append(pts[region.contains(pts)][:15])
    return out


@pytest.mark.parametrize("which", [0, 1, 2])
def test_cell_moments_equal_piece_by_piece(which):
    region = _regions()[which]
    rng = np.random.default_rng(20 + which)
    for pts in _scenes(region, rng, 12):
        cells = voronoi_cells(pts, region)
        geoms = cells.geometries()
        m_ref, f_ref = dist.direct_distance_moments(geoms, region)
        scale = m_ref.max()
        for m, f in (dist.cell_distance_moments(cells, region), dist.boundary_distance_moments(geoms, region)):
            assert np.abs(m - m_ref).max() < 1e-12 * scale
            assert np.abs(f - f_ref).max() < 1e-12 * scale * 10


def test_cells_add_up_to_the_region_and_coincident_points_get_nothing():
    region = Region.from_preset("L-obstacle")
    M, F = dist.boundary_distance_moments([region.polygon], region)
    pts = np.array([[1.0, 1.0], [1.0, 1.0], [8.0, 8.0], [5.0, 2.0], [9.0, 1.0]])
    m, f = dist.cell_distance_moments(voronoi_cells(pts, region), region)
    assert m[1] == 0.0 and np.all(f[1] == 0.0)
    assert m.sum() == pytest.approx(M[0], rel=1e-13) and f.sum(0) == pytest.approx(F[0], rel=1e-13)


@pytest.mark.slow
def test_edge_through_the_parabola_with_every_vertex_outside():
    """A sliver whose vertices all lie outside the parabola |q - v| = y of the L-obstacle's reflex
    corner v = (10/3, 10/3) while one edge cuts through it (D = |q - v| < y there): the piece-by-piece
    computation used to return the linear moments of such a piece."""
    region = Region.from_preset("L-obstacle")
    tri = shapely.Polygon([(10 / 3, 1.0674315628167166), (6.237114351449842, 2.7830132547843007),
                           (10 / 3, 1.5727814432593923)])
    v = np.array([10 / 3, 10 / 3])
    ring = np.asarray(tri.exterior.coords)[:-1]
    assert np.all(np.hypot(*(ring - v).T) > ring[:, 1])
    mid = 0.5 * (ring[1] + ring[2])                     # on the edge, inside the parabola
    assert np.hypot(*(mid - v)) < mid[1]
    m, f = dist.boundary_distance_moments([tri], region)
    m_ref, f_ref = _nested_quad_triangle(ring, region)
    assert m[0] == pytest.approx(m_ref, rel=1e-9) and f[0] == pytest.approx(f_ref, rel=1e-9)
    md, fd = dist.direct_distance_moments([tri], region)
    assert md[0] == pytest.approx(m[0], rel=1e-13) and fd[0] == pytest.approx(f[0], rel=1e-13)


def _nested_quad_triangle(ring, region):
    """∫ D and ∫ D q over a convex polygon by nested quadrature: adaptive in x (scipy), in y
    Gauss-Legendre (16 points) between the places where D's nearest feature changes (each located
    by bisection to 1e-13): independent of the closed forms."""
    from scipy.integrate import quad
    poly = shapely.Polygon(ring)
    x0, _, x1, _ = poly.bounds
    gx, gw = np.polynomial.legendre.leggauss(16)
    segs = region.segments

    def feature(x, ys):
        return np.argmin(dist._pair_distance(np.c_[np.full_like(ys, x), ys], segs), axis=1)

    def inner(x):
        cut = poly.intersection(shapely.LineString([(x, -1), (x, 11)]))
        if cut.is_empty or cut.length <= 0:
            return np.zeros(3)
        _, lo, _, hi = cut.bounds
        ys = np.linspace(lo, hi, 400)
        f = feature(x, ys)
        knots = [lo]
        for k in np.flatnonzero(f[1:] != f[:-1]):
            a, b = ys[k], ys[k + 1]
            while b - a > 1e-13:
                m = 0.5 * (a + b)
                a, b = (m, b) if feature(x, np.array([m]))[0] == f[k] else (a, m)
            knots.append(0.5 * (a + b))
        knots.append(hi)
        out = np.zeros(3)
        for a, b in zip(knots[:-1], knots[1:]):
            y = 0.5 * (a + b) + 0.5 * (b - a) * gx
            d = dist.segment_distance(np.c_[np.full_like(y, x), y], segs) * 0.5 * (b - a) * gw
            out += [d.sum(), x * d.sum(), (y * d).sum()]
        return out
    res = [quad(lambda x: inner(x)[k], x0, x1, limit=400, epsabs=1e-14, epsrel=1e-11)[0] for k in range(3)]
    return res[0], np.array(res[1:])


def _evaluate_every_node(field, P, phi_nodes, exact):
    """GeodesicField.evaluate with the Euclidean figures, every node from every agent (the former
    implementation): the reference of the shadow-node evaluation."""
    n, N = len(P), len(field.nodes)
    d = np.empty((n, N))
    hops = np.empty((n, N, 2))
    for i in range(n):
        d[i], hops[i] = field.distances(P[i])
    cols = np.arange(N)
    lab = np.argmin(d, axis=0)
    dmin = d[lab, cols]
    wphi = field.weights * phi_nodes
    fin = np.isfinite(dmin)
    w_f = np.where(fin, wphi, 0.0)
    u = hops[lab, cols] - P[lab]
    norm = np.linalg.norm(u, axis=1)
    v = np.where(norm[:, None] > 0, u * (np.where(fin, dmin, 0.0) / np.maximum(norm, 1e-300))[:, None], 0.0)
    diff = field.nodes[:, None, :] - P[None]
    eu = np.einsum("kij,kij->ki", diff, diff)
    el = np.argmin(eu, axis=1)
    mass = np.asarray(exact.mass) + np.bincount(lab, w_f, minlength=n) - np.bincount(el, wphi, minlength=n)
    first = np.asarray(exact.mass)[:, None] * (np.nan_to_num(exact.centroid) - P) + np.stack(
        [np.bincount(lab, w_f * v[:, c], minlength=n) - np.bincount(el, wphi * diff[cols, el, c], minlength=n)
         for c in range(2)], 1)
    H = float(exact.H) + 0.5 * np.sum(w_f * np.where(fin, dmin, 0.0) ** 2) - 0.5 * np.sum(wphi * eu[cols, el])
    return mass, first, H


@pytest.mark.parametrize("preset", ["notch", "L-obstacle"])
def test_shadow_evaluation_equals_every_node(preset):
    region = Region.from_preset(preset)
    density = Uniform().normalised(region)
    field = field_for(region, 0.2)
    phi = np.asarray(density(field.nodes), float)
    rng = np.random.default_rng(3)
    scenes = _scenes(region, rng, 6) + [np.array([[0.1, 0.0], [0.2, 0.1], [0.3, 0.3], [0.0, 0.2], [9.0, 9.5]])]
    for P in scenes:
        st = outer_step(P, region, density)
        star = star_shaped_edges(P, st.cells, region.polygon)
        assert np.array_equal(star, star_shaped_mask(P, st.cells.geometries(), region.polygon))
        m_ref, f_ref, H_ref = _evaluate_every_node(field, P, phi, st)
        for s in (None, star):
            _, m, H, g = field.evaluate(P, phi, exact=st, star=s)
            assert np.abs(m - m_ref).max() < 1e-12
            assert H == pytest.approx(H_ref, rel=1e-12)
            ok = m_ref > 1e-12
            assert np.abs(g[ok] - f_ref[ok] / m_ref[ok, None]).max() < 1e-10


def test_batched_segment_tests_equal_one_at_a_time():
    region = Region.from_preset("L-obstacle")
    field = field_for(region, 0.2)
    rng = np.random.default_rng(5)
    a = np.array([1.0, 1.0])
    bs = np.vstack([rng.uniform(-1, 11, (200, 2)), a[None], [[1.0, 4.0]], [[10 / 3, 10 / 3]]])
    got = field.segments_inside(a, bs)
    assert np.array_equal(got, [field.segment_inside(a, b) for b in bs])
    assert got[-3] and got.any() and not got.all()


@pytest.mark.parametrize("law", [0, 1, 2])
def test_unicycle_paths_stay_in_the_disc_about_their_setpoint(law):
    """The premise of skipping a unicycle's path prediction (`_in_own_disc`): under every law,
    limits included, the RK4 path never gets farther from the held setpoint than it started, and the
    row-by-row integration equals the array one to rounding."""
    from hetcov.control.geodesic import _unicycle_rk4, _unicycle_rk4_rows
    rng = np.random.default_rng(40 + law)
    B = 40
    x = np.c_[rng.uniform(0, 10, (B, 2)), rng.uniform(-7, 7, B), np.zeros((B, 2))]
    sp = rng.uniform(0, 10, (B, 2))
    g = {"gamma": rng.uniform(0.5, 5, B), "k3": rng.uniform(0.2, 3, B), "h": rng.uniform(0, 2, B),
         "v_max": np.where(rng.random(B) < 0.5, rng.uniform(0.1, 1, B), 0.0),
         "omega_max": np.where(rng.random(B) < 0.5, rng.uniform(0.5, 4, B), 0.0)}
    pos = _unicycle_rk4(x, sp, g, law, 0.01, 300, 1e-9)
    rho0 = np.hypot(*(x[:, :2] - sp).T)
    rho = np.hypot(pos[..., 0] - sp[:, 0], pos[..., 1] - sp[:, 1])
    assert np.all(rho <= rho0 * (1 + 1e-6) + 1e-12)
    rows = _unicycle_rk4_rows(x[:5], sp[:5], {k: v[:5] for k, v in g.items()}, law, 0.01, 300, 1e-9)
    assert np.abs(rows - pos[:, :5]).max() < 1e-9
