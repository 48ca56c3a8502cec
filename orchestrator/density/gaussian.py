"""Gaussian mixture sum_k w_k N(mu_k, Sigma_k), exact over polygons (Owen's T and erf edge terms)."""

from __future__ import annotations

import numpy as np
from scipy.special import erfc

from ..geometry import ray_kernel
from ..geometry.arcs import cap_quadrature, quadrature_cap_moments
from ..geometry.moments import Moments, cholesky_factors, gaussian_component_moments, gaussian_mixture_moments
from .base import Density


def gaussian_pdf(q, means, covs):
    """(k, K) values of every component's pdf at the points q (k, 2)."""
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    means = np.asarray(means, dtype=float)
    l00, l10, l11 = cholesky_factors(covs)
    z0 = (q[:, 0, None] - means[None, :, 0]) / l00
    z1 = (q[:, 1, None] - means[None, :, 1] - l10 * z0) / l11
    return np.exp(-0.5 * (z0 * z0 + z1 * z1)) / (2.0 * np.pi * l00 * l11)[None]


REACH_SIGMAS = 8.0      # a component this many standard deviations away sets no length scale
RAY_SHORT = 0.5         # rays shorter than this many standard deviations along them: Gauss-Legendre
RAY_ORDER = 16          # nodes of that rule
_RAY_RULE = np.polynomial.legendre.leggauss(RAY_ORDER)


def gaussian_ray_moments(origins, cos, sin, lengths, weights, means, covs, use_c=True):
    """(m, 3): integral from 0 to R of rho^j phi(o + rho u) d rho, j = 1, 2, 3, for rays from the
    origins o (m, 2) along u = (cos, sin) (m,) of lengths R (m,), phi = sum_k w_k N(mu_k, Sigma_k):
    the radial integrals of polar coordinates about o (rho d rho times 1, rho, rho^2).

    Along a ray the exponent is quadratic in rho. With x = rho - rho0 (rho0 the ray's point nearest
    the mean in the whitened metric, a = |L^-1 u|^2) each G_j = integral of x^j exp(-a x^2 / 2) is an
    erf (erfc on either tail, without cancellation) for j = 0 and exponentials plus lower G for j > 0,
    and the moments are binomial sums of them: to about 1e-15 of peak R^(j+1) where R sqrt(a) is at
    least RAY_SHORT. Shorter rays lose digits that way (the G differ little at the two ends), and
    there the integrand varies little: RAY_ORDER-point Gauss-Legendre (a few exponentials across the
    ray at most, from the tail of the Gaussian; the rule's error is then below 1e-20). The C pass
    (geometry/gaussian_rays.c) computes the same terms."""
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    cos, sin, R = (np.asarray(v, dtype=float).reshape(-1) for v in (cos, sin, lengths))
    means = np.asarray(means, dtype=float)
    l00, l10, l11 = cholesky_factors(covs)
    x, wt = _RAY_RULE
    f = ray_kernel.kernel() if use_c else None
    if f is not None:
        return ray_kernel.ray_moments(f, o, cos, sin, R, np.asarray(weights, dtype=float), means,
                                      np.stack([l00, l10, l11], 1), RAY_SHORT, x, wt)
    z0 = (o[:, 0, None] - means[None, :, 0]) / l00                      # (m, K) whitened origin
    z1 = (o[:, 1, None] - means[None, :, 1] - l10 * z0) / l11
    v0 = np.broadcast_to(cos[:, None] / l00, z0.shape)                  # whitened direction
    v1 = (sin[:, None] - l10 * v0) / l11
    a = v0 * v0 + v1 * v1
    b = z0 * v0 + z1 * v1
    rho0 = -b / a
    cross = z0 * v1 - z1 * v0
    e = cross * cross / a                                               # whitened distance^2 of the line
    k = np.sqrt(0.5 * a)
    RR = np.broadcast_to(R[:, None], a.shape)
    x0, x1 = -rho0, RR - rho0
    y0, y1 = k * x0, k * x1
    E0, E1 = erfc(np.abs(y0)), erfc(np.abs(y1))          # erf(y1) - erf(y0) from the tails' erfc
    g0 = np.where(y0 >= 0, E0 - E1, np.where(y1 <= 0, E1 - E0, 2.0 - E0 - E1)) * (np.sqrt(np.pi) / 2 / k)
    e0, e1 = np.exp(-y0 * y0), np.exp(-y1 * y1)
    g1 = (e0 - e1) / a
    g2 = (x0 * e0 - x1 * e1 + g0) / a
    g3 = (x0 * x0 * e0 - x1 * x1 * e1 + 2.0 * g1) / a
    r = rho0
    J = np.stack([g1 + r * g0, g2 + 2 * r * g1 + r * r * g0,
                  g3 + 3 * r * g2 + 3 * r * r * g1 + r ** 3 * g0]) * np.exp(-0.5 * e)    # (3, m, K)
    short = RR * np.sqrt(a) < RAY_SHORT
    if short.any():
        i, c = np.nonzero(short)
        rho = 0.5 * R[i, None] * (1 + x)                                 # (s, n)
        q0, q1 = z0[i, c, None] + rho * v0[i, c, None], z1[i, c, None] + rho * v1[i, c, None]
        f = np.exp(-0.5 * (q0 * q0 + q1 * q1)) * (0.5 * R[i, None] * wt)
        J[:, i, c] = np.stack([(f * rho).sum(1), (f * rho * rho).sum(1), (f * rho ** 3).sum(1)])
    scale = weights / (2.0 * np.pi * l00 * l11)
    return (J * scale).sum(2).T


CAP_PANEL = 2.0         # cap panels of this many smallest standard deviations ...
CAP_ORDER = 12          # ... with this many Gauss-Legendre nodes per direction
CAP_REACH = 13.0        # only within this many largest standard deviations of the mean


def _cap_rule(means, covs):
    """(panel length, reach per component, whitened pdf factors) of the caps' Gauss-Legendre rule."""
    ev = np.linalg.eigvalsh(covs)
    h = CAP_PANEL * float(np.sqrt(ev.min()))
    reach = CAP_REACH * np.sqrt(ev.max(axis=1))
    return h, reach, cholesky_factors(covs)


def _kernels(q, means, chol):
    """(k, K) every component's pdf at q times 2 pi det L, through its Cholesky factors L."""
    l00, l10, l11 = chol
    z0 = (q[:, 0, None] - means[:, 0]) / l00
    z1 = (q[:, 1, None] - means[:, 1] - l10 * z0) / l11
    return np.exp(-0.5 * (z0 * z0 + z1 * z1))


def gaussian_cap_moments(arcs, weights, means, covs):
    """Signed moments of sum_k w_k N(mu_k, Sigma_k) over the caps of arcs (geometry.arcs): CAP_ORDER x
    CAP_ORDER Gauss-Legendre nodes on panels of CAP_PANEL times the smallest standard deviation (and
    at most geometry.arcs.MAX_TURN of arc), only within CAP_REACH standard deviations of some mean
    (beyond, a component is below 1e-36 of its weight). Measured error below 1e-12 of the mixture's
    weight (docs/partitions.md; tests/test_partition_geometry.py)."""
    weights = np.asarray(weights, float)
    means = np.asarray(means, float).reshape(-1, 2)
    covs = np.asarray(covs, float).reshape(-1, 2, 2)
    on = weights != 0
    if not on.any() or not len(arcs):
        return Moments.zeros(len(arcs))
    weights, means, covs = weights[on], means[on], covs[on]
    h, reach, chol = _cap_rule(means, covs)
    scale = weights / (2.0 * np.pi * chol[0] * chol[2])
    return quadrature_cap_moments(arcs, lambda q: _kernels(q, means, chol) @ scale, h, CAP_ORDER,
                                  near=(means, reach))


def gaussian_component_cap_moments(arcs, means, covs):
    """(mass (A, K), first (A, K, 2)): every component's signed moments over every arc's cap, by the
    rule of gaussian_cap_moments."""
    means = np.asarray(means, float).reshape(-1, 2)
    covs = np.asarray(covs, float).reshape(-1, 2, 2)
    A, K = len(arcs), len(means)
    mass, first = np.zeros((A, K)), np.zeros((A, K, 2))
    if not A or not K:
        return mass, first
    h, reach, chol = _cap_rule(means, covs)
    x, w, idx = cap_quadrature(arcs, h, CAP_ORDER, near=(means, reach))
    if not len(w):
        return mass, first
    f = _kernels(x, means, chol) * (w[:, None] / (2.0 * np.pi * chol[0] * chol[2]))     # (N, K)
    np.add.at(mass, idx, f)
    np.add.at(first, idx, f[:, :, None] * x[:, None, :])
    return mass, first


class GaussianMixture(Density):
    """weights (K,), means (K, 2), covs (K, 2, 2); `sigma` (scalar or (K,)) gives sigma^2 I."""

    def __init__(self, weights, means, covs=None, sigma=None):
        self.means = np.asarray(means, dtype=float).reshape(-1, 2)
        K = len(self.means)
        self.weights = np.broadcast_to(np.asarray(weights, dtype=float), (K,)).copy()
        if covs is None:
            if sigma is None:
                raise ValueError("GaussianMixture needs covs or sigma")
            s = np.broadcast_to(np.asarray(sigma, dtype=float), (K,))
            if np.any(~(s > 0)):
                raise ValueError("sigma must be positive")
            covs = (s ** 2)[:, None, None] * np.eye(2)[None]
        self.covs = np.asarray(covs, dtype=float).reshape(K, 2, 2)
        if not np.allclose(self.covs, np.swapaxes(self.covs, 1, 2), rtol=1e-12, atol=0):
            raise ValueError("covariance must be symmetric")
        ev = np.linalg.eigvalsh(self.covs) if K else np.ones((0, 2))
        if np.any(~(ev > 0)):
            raise ValueError("covariance must be positive definite")

    def __call__(self, q):
        return gaussian_pdf(q, self.means, self.covs) @ self.weights

    def component_moments(self, cells, second=False):
        return gaussian_component_moments(cells, self.means, self.covs, second=second)

    def moments(self, cells):
        return gaussian_mixture_moments(cells, self.weights, self.means, self.covs)

    def ray_moments(self, origins, cos, sin, lengths):
        """(m, 3) radial integrals along rays (gaussian_ray_moments)."""
        return gaussian_ray_moments(origins, cos, sin, lengths, self.weights, self.means, self.covs)

    def length_scale(self, centers=None, reaches=None):
        """The smallest standard deviation; within discs, of the components whose mean is within
        the disc's reach plus REACH_SIGMAS of their largest standard deviation (the others add below
        exp(-REACH_SIGMAS^2 / 2) of their peak there)."""
        ev = np.sqrt(np.linalg.eigvalsh(self.covs)) if len(self.covs) else np.ones((0, 2))
        if centers is None:
            return float(ev[:, 0].min()) if len(ev) else np.inf
        d = np.hypot(*(np.asarray(centers, float)[:, None] - self.means[None]).transpose(2, 0, 1))
        near = d <= np.asarray(reaches, float)[:, None] + REACH_SIGMAS * ev[None, :, 1]
        return np.where(near, ev[None, :, 0], np.inf).min(axis=1, initial=np.inf)

    def cap_moments(self, arcs):
        """Every component by Gauss-Legendre on the caps (gaussian_cap_moments)."""
        return gaussian_cap_moments(arcs, self.weights, self.means, self.covs)

    def scaled(self, c):
        return GaussianMixture(self.weights * c, self.means, self.covs)

    def __repr__(self):
        return f"GaussianMixture(K={len(self.weights)})"
