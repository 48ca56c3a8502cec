import numpy as np
import pytest
from scipy.special import ndtr

from hetcov.density import GaussianMixture, QuadratureDensity, Uniform, region_cells
from hetcov.geometry import quadrature
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.moments import _tdiff, gaussian_component_moments, polygon_moments
from hetcov.geometry.region import Region


def rect(x0, y0, x1, y1):
    return Region.from_vertices([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def gauss_rect(mu, s, x0, x1, y0, y1):
    """mass, first moment of N(mu, s^2 I) over a rectangle: erf products."""
    def one(m, a, b):
        za, zb = (a - m) / s, (b - m) / s
        P = ndtr(-za) - ndtr(-zb) if za > 0 else ndtr(zb) - ndtr(za)
        E = m * P + s * (np.exp(-za ** 2 / 2) - np.exp(-zb ** 2 / 2)) / np.sqrt(2 * np.pi)
        return P, E
    px, ex = one(mu[0], x0, x1)
    py, ey = one(mu[1], y0, y1)
    return px * py, np.array([ex * py, px * ey])


def test_uniform_rectangle_closed_form():
    r = rect(1, 2, 4, 7)
    m = polygon_moments(region_cells(r))
    assert m.mass[0] == pytest.approx(15.0, rel=1e-15)
    np.testing.assert_allclose(m.centroid[0], [2.5, 4.5], rtol=1e-15)
    # second moments about origin: int x^2 = (4^3-1)/3 * 5
    np.testing.assert_allclose(m.second[0], [[(64 - 1) / 3 * 5, 15 * 2.5 * 4.5],
                                             [15 * 2.5 * 4.5, (343 - 8) / 3 * 3]], rtol=1e-14)


def test_uniform_triangle_closed_form():
    r = Region.from_vertices([[1, 1], [5, 2], [2, 6]])
    m = polygon_moments(region_cells(r))
    assert m.mass[0] == pytest.approx(0.5 * abs(4 * 5 - 1 * 1), rel=1e-15)
    np.testing.assert_allclose(m.centroid[0], [8 / 3, 3.0], rtol=1e-15)


@pytest.mark.parametrize("mu, s", [((3, 4), 1.0), ((-2, 5), 0.7), ((5, 5), 3.0), ((12, -3), 1.0)])
def test_gaussian_rectangle_erf_products(mu, s):
    r = rect(0, 0, 10, 10)
    M, L, S = gaussian_component_moments(region_cells(r), np.array([mu]), s * s * np.eye(2)[None])
    m_ref, l_ref = gauss_rect(mu, s, 0, 10, 0, 10)
    assert M[0, 0] == pytest.approx(m_ref, rel=1e-12)
    np.testing.assert_allclose(L[0, 0] / M[0, 0], l_ref / m_ref, rtol=0, atol=1e-11)


def test_gaussian_far_tail_rectangle_relative_accuracy():
    # cells 7 sigma from the mean (mass ~1e-12): the centroid must still be accurate
    for x0, y0, x1, y1 in [(7, 0, 8, 1), (7, -1, 9, 2), (4.5, 4.5, 5.5, 6), (0, 7, 1, 7.5)]:
        r = rect(x0, y0, x1, y1)
        M, L, _ = gaussian_component_moments(region_cells(r), np.zeros((1, 2)), np.eye(2)[None])
        m_ref, l_ref = gauss_rect((0, 0), 1.0, x0, x1, y0, y1)
        assert M[0, 0] == pytest.approx(m_ref, rel=1e-9, abs=0)
        np.testing.assert_allclose(L[0, 0] / M[0, 0], l_ref / m_ref, rtol=0, atol=1e-9)


def test_tdiff_matches_owens_t_and_is_accurate_in_the_tail():
    from scipy.special import owens_t
    rng = np.random.default_rng(1)
    h = rng.uniform(1e-3, 4, 2000)
    sa = rng.uniform(-6, 6, 2000)
    sb = sa + rng.uniform(0, 4, 2000)
    np.testing.assert_allclose(_tdiff(h, sa, sb), owens_t(h, sb / h) - owens_t(h, sa / h), atol=1e-15)
    # far tail (h = 6.5, s from 6.5 to 7): Owen's T differences cancel, the quadrature does not
    h, a, b = np.array([6.5]), np.array([6.5]), np.array([7.0])
    from scipy.integrate import quad
    ref = quad(lambda s: 6.5 * np.exp(-(6.5 ** 2 + s * s) / 2) / (6.5 ** 2 + s * s), 6.5, 7.0,
               epsabs=0, epsrel=1e-13)[0] / (2 * np.pi)
    assert _tdiff(h, a, b)[0] == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("name", ["square", "notch", "L-obstacle"])
def test_gaussian_full_cov_cells_against_quadrature(name):
    region = Region.from_preset(name)
    rng = np.random.default_rng(2)
    p = rng.uniform(0, 10, (12, 2))
    cells = voronoi_cells(p, region)
    G = GaussianMixture([1.0, 2.0], [[3, 4], [7, 6]], covs=[[[1, 0.3], [0.3, 0.5]], [[2, -0.4], [-0.4, 1]]])
    m = G.moments(cells)
    q = quadrature.integrate(G, cells, order=24, refine=2)
    np.testing.assert_allclose(m.mass, q.mass, atol=1e-13)
    np.testing.assert_allclose(m.first, q.first, atol=1e-12)
    np.testing.assert_allclose(m.second, q.second, atol=1e-11)
    ok = q.mass > 1e-9
    err = np.abs(m.centroid[ok] - q.centroid[ok]).max()
    assert err < 1e-9 * region.diameter


def test_gaussian_edge_through_mean_and_mean_on_vertex():
    r = rect(0, 0, 10, 10)
    for mu in ([0.0, 0.0], [0.0, 5.0], [5.0, 5.0]):
        M, L, _ = gaussian_component_moments(region_cells(r), np.array([mu]), np.eye(2)[None])
        m_ref, l_ref = gauss_rect(mu, 1.0, 0, 10, 0, 10)
        assert M[0, 0] == pytest.approx(m_ref, rel=1e-13)
        np.testing.assert_allclose(L[0, 0], l_ref, atol=1e-13)


def test_monte_carlo_loose_bound():
    from scipy.spatial import cKDTree
    region = Region.from_preset("L-obstacle")
    rng = np.random.default_rng(3)
    p = rng.uniform(0, 10, (5, 2))
    cells = voronoi_cells(p, region)
    G = GaussianMixture([1.0], [[6, 6]], covs=[[[4, 1], [1, 3]]])
    m = G.moments(cells)
    x = rng.multivariate_normal([6, 6], [[4, 1], [1, 3]], 200000)
    x = x[region.contains(x)]
    lab = cKDTree(p).query(x)[1]
    frac = np.bincount(lab, minlength=5) / 200000
    cent = np.stack([np.bincount(lab, x[:, i], minlength=5) for i in range(2)], 1) / np.maximum(
        np.bincount(lab, minlength=5), 1)[:, None]
    assert np.abs(frac - m.mass).max() < 5e-3
    ok = m.mass > 0.02
    assert np.abs(cent[ok] - m.centroid[ok]).max() < 0.05


def test_quadrature_density_matches_exact_polynomial():
    rng = np.random.default_rng(4)
    cells = voronoi_cells(rng.uniform(0, 10, (10, 2)), Region.from_preset("notch"))
    poly = QuadratureDensity(lambda q: 1.0 + 0.0 * q[:, 0], order=4)
    np.testing.assert_allclose(poly.moments(cells).second, Uniform().moments(cells).second, atol=1e-11)


@pytest.mark.parametrize("mean", [[5.0, 5.0], [5.0, 3.0], [0.0, 4.0], [10.0, 10.0], [-3.0, 4.0], [2.5, 2.5]])
def test_gaussian_mean_on_ridges_vertices_boundary_outside(mean):
    # grid points: (5, 5) is a Voronoi vertex, (5, 3) on a ridge, (0, 4) on the region boundary on a
    # ridge, (10, 10) a corner, (-3, 4) outside, (2.5, 2.5) a generator
    g = np.stack(np.meshgrid([2.5, 7.5], [2.5, 7.5]), -1).reshape(-1, 2)
    g = np.vstack([g, [[2.5, 5.5]]])
    region = Region.from_preset("square")
    cells = voronoi_cells(g, region)
    G = GaussianMixture([1.0], [mean], covs=[[[1.5, 0.4], [0.4, 1.0]]])
    m = G.moments(cells)
    q = quadrature.integrate(G, cells, order=24, refine=2)
    np.testing.assert_allclose(m.mass, q.mass, atol=1e-12)
    np.testing.assert_allclose(m.first, q.first, atol=1e-11)
    assert m.mass.sum() == pytest.approx(G.total(region), abs=1e-13)


def test_gauss_legendre_line_integrals_against_adaptive_quadrature():
    """Short segments take a Gauss-Legendre rule (8, 12 or 16 nodes), the others Owen's T: both line
    integrals against scipy's adaptive quadrature, relative to the value, in every rule. (Where
    both |s| and h are large or h is tiny, Owen's T differences lose up to 1e-8 relative; the rules
    keep full precision there.)"""
    from scipy.integrate import quad

    from hetcov.geometry.moments import _LINE_RULES, _line_integrals
    rng = np.random.default_rng(4)
    k = 20000
    h = 10 ** rng.uniform(-2, 1.1, k)
    ell = h * 10 ** rng.uniform(-3, 0.3, k)
    sa = rng.uniform(-10, 10, k)
    sb = sa + ell
    alpha = 0.5 * ell * np.maximum(np.abs(sa), np.abs(sb))
    tau = ell / h
    taken = np.zeros(k, dtype=bool)
    picks = []
    for _, _, tau_max, alpha_max in _LINE_RULES:
        rule = (tau <= tau_max) & (alpha <= alpha_max) & ~taken
        taken |= rule
        picks.append(rng.choice(np.flatnonzero(rule), 60, replace=False))
    picks = np.concatenate(picks)
    tdiff, i0 = _line_integrals(h[picks], sa[picks], sb[picks])
    for j, i in enumerate(picks):
        H, A, B = h[i], sa[i], sb[i]
        t_ref = quad(lambda s: H * np.exp(-0.5 * (H * H + s * s)) / (H * H + s * s), A, B,
                     epsabs=0, epsrel=2e-14)[0] / (2 * np.pi)
        i_ref = quad(lambda s: np.exp(-0.5 * (H * H + s * s)), A, B, epsabs=0, epsrel=2e-14)[0] / (2 * np.pi)
        assert tdiff[j] == pytest.approx(t_ref, rel=1e-12, abs=1e-300)
        assert i0[j] == pytest.approx(i_ref, rel=1e-12, abs=1e-300)


@pytest.mark.slow
def test_mixture_on_many_small_cells_against_quadrature():
    """Many cells (most segments by Gauss-Legendre): centroids against refined quadrature."""
    region = Region.from_preset("square")
    rng = np.random.default_rng(8)
    G = GaussianMixture(rng.uniform(0.5, 1.5, 6), rng.uniform(1, 9, (6, 2)), sigma=rng.uniform(0.6, 2, 6))
    cells = voronoi_cells(rng.uniform(0, 10, (250, 2)), region)
    m = G.moments(cells)
    q = quadrature.integrate(G, cells, order=14, refine=1)
    np.testing.assert_allclose(m.mass, q.mass, rtol=1e-11, atol=1e-16)
    ok = q.mass > 1e-12 * q.mass.sum()
    assert np.abs(m.centroid[ok] - q.centroid[ok]).max() < 1e-11 * region.diameter
    comp_mass, comp_first, _ = G.component_moments(cells)
    np.testing.assert_allclose(comp_mass @ G.weights, m.mass, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(np.einsum("nkd,k->nd", comp_first, G.weights), m.first, rtol=1e-12,
                               atol=1e-18)
