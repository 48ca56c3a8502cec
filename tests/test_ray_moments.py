"""Radial integrals of the densities along rays (Density.ray_moments: the closed forms the exact
geodesic cells integrate with) against adaptive quadrature of the densities themselves."""

import numpy as np
import pytest
from scipy.integrate import quad

from hetcov.density import GaussianMixture, Uniform
from hetcov.density.base import QuadratureDensity, Sum
from hetcov.density.basis import Basis
from hetcov.density.gaussian import RAY_SHORT, gaussian_ray_moments
from hetcov.geometry import ray_kernel


def _quadrature(density, o, u, R):
    """(3,) int_0^R rho^j phi(o + rho u) d rho, j = 1, 2, 3, by scipy's adaptive quadrature."""
    def f(r, j):
        return r ** j * float(density((o + r * u)[None])[0])
    return np.array([quad(f, 0.0, R, args=(j,), epsabs=0.0, epsrel=1e-13, limit=500)[0] for j in (1, 2, 3)])


def _random_mixture(rng, K):
    A = rng.normal(size=(K, 2, 2)) * rng.choice([0.05, 0.3, 1.0, 3.0], (K, 1, 1))
    covs = A @ np.swapaxes(A, 1, 2) + 1e-3 * np.eye(2)
    return GaussianMixture(rng.uniform(0.1, 2.0, K), rng.uniform(-5, 15, (K, 2)), covs)


@pytest.mark.parametrize("use_c", [True, False], ids=["C", "numpy"])
def test_gaussian_rays_equal_adaptive_quadrature(use_c):
    """Random anisotropic mixtures, rays from 1e-4 to 16 long in every direction, from the peak to
    the far tails: within 1e-13 of the peak density times R^(j+1) (the size of the integral)."""
    if use_c:
        assert ray_kernel.kernel() is not None, ray_kernel.unavailable()
    rng = np.random.default_rng(1)
    worst, lengths = 0.0, []
    for _ in range(200):
        density = _random_mixture(rng, int(rng.integers(1, 4)))
        o, th, R = rng.uniform(0, 10, 2), rng.uniform(0, 2 * np.pi), 10 ** rng.uniform(-4, 1.2)
        u = np.array([np.cos(th), np.sin(th)])
        got = gaussian_ray_moments(o[None], [u[0]], [u[1]], [R], density.weights, density.means,
                                   density.covs, use_c=use_c)[0]
        ref = _quadrature(density, o, u, R)
        peak = float(np.sum(density.weights / (2 * np.pi * np.sqrt(np.linalg.det(density.covs)))))
        worst = max(worst, float((np.abs(got - ref) / (peak * R ** np.arange(2, 5))).max()))
        lengths.append(R / np.sqrt(np.linalg.eigvalsh(density.covs).max()))
    assert worst < 1e-13
    lengths = np.array(lengths)
    assert (lengths < RAY_SHORT).sum() > 20 and (lengths > 4 * RAY_SHORT).sum() > 20   # both branches


def test_the_c_pass_computes_what_numpy_computes():
    rng = np.random.default_rng(2)
    density = _random_mixture(rng, 16)
    m = 4000
    o, th, R = rng.uniform(0, 10, (m, 2)), rng.uniform(0, 2 * np.pi, m), 10 ** rng.uniform(-3, 1.2, m)
    args = (o, np.cos(th), np.sin(th), R, density.weights, density.means, density.covs)
    c, py = gaussian_ray_moments(*args, use_c=True), gaussian_ray_moments(*args, use_c=False)
    peak = float(np.sum(density.weights / (2 * np.pi * np.sqrt(np.linalg.det(density.covs)))))
    assert (np.abs(c - py) / (peak * R[:, None] ** np.arange(2, 5))).max() < 1e-14


def test_every_density_with_a_closed_form_along_rays_and_the_others_none():
    rng = np.random.default_rng(3)
    mixture = _random_mixture(rng, 3)
    basis = Basis(rng.uniform(0, 10, (5, 2)), 1.3, rng.uniform(0, 2, 5), constant=0.2)
    cases = [Uniform(0.7), mixture, basis, Sum([mixture, Uniform(0.1)], [2.0, 3.0]), 0.5 * basis]
    o, th, R = rng.uniform(0, 10, (6, 2)), rng.uniform(0, 2 * np.pi, 6), rng.uniform(0.01, 8, 6)
    for density in cases:
        got = density.ray_moments(o, np.cos(th), np.sin(th), R)
        for i in range(6):
            ref = _quadrature(density, o[i], np.array([np.cos(th[i]), np.sin(th[i])]), R[i])
            np.testing.assert_allclose(got[i], ref, rtol=1e-10, err_msg=repr(density))
    other = QuadratureDensity(lambda q: 1.0 + q[:, 0])
    assert other.ray_moments(o, np.cos(th), np.sin(th), R) is None
    assert Sum([mixture, other]).ray_moments(o, np.cos(th), np.sin(th), R) is None


def test_length_scales_overall_and_near_places():
    covs = [np.eye(2) * 4.0, [[1.0, 0.3], [0.3, 0.25]]]
    mixture = GaussianMixture([1.0, 1.0], [[0, 0], [1, 1]], covs)
    assert mixture.length_scale() == pytest.approx(np.sqrt(np.linalg.eigvalsh(covs[1]).min()), rel=1e-15)
    assert Uniform(2.0).length_scale() == np.inf
    assert Basis([[0, 0]], 0.7, [1.0]).length_scale() == 0.7
    assert Sum([mixture, Uniform()]).length_scale() == mixture.length_scale()
    assert QuadratureDensity(lambda q: q[:, 0]).length_scale() is None
    assert Sum([mixture, QuadratureDensity(lambda q: q[:, 0])]).length_scale() is None
    # near places: only components within the reach plus 8 of their largest standard deviations
    sigma_small = np.sqrt(np.linalg.eigvalsh(covs[1]).min())
    far = 1 + 8 * np.sqrt(np.linalg.eigvalsh(covs[1]).max()) + 0.5         # from the second mean
    local = mixture.length_scale(np.array([[1.0, 1.0], [1.0 + far, 1.0], [100.0, 100.0]]), [0.1, 0.4, 1.0])
    np.testing.assert_allclose(local, [sigma_small, 2.0, np.inf])
    assert (Sum([mixture, Uniform()]).length_scale(np.zeros((2, 2)), [1.0, 1.0]) == sigma_small).all()
