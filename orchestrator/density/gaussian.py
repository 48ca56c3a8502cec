"""Gaussian mixture sum_k w_k N(mu_k, Sigma_k), exact over polygons (Owen's T and erf edge terms)."""

from __future__ import annotations

import numpy as np

from ..geometry.arcs import cap_quadrature, quadrature_cap_moments
from ..geometry.moments import Moments, gaussian_component_moments, gaussian_mixture_moments
from .base import Density


def gaussian_pdf(q, means, covs):
    """(k, K) values of every component's pdf at the points q (k, 2)."""
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    means, covs = np.asarray(means, dtype=float), np.asarray(covs, dtype=float)
    l00 = np.sqrt(covs[:, 0, 0])                       # the Cholesky factor [[l00, 0], [l10, l11]]
    l10 = covs[:, 1, 0] / l00
    l11 = np.sqrt(covs[:, 1, 1] - l10 * l10)
    z0 = (q[:, 0, None] - means[None, :, 0]) / l00
    z1 = (q[:, 1, None] - means[None, :, 1] - l10 * z0) / l11
    return np.exp(-0.5 * (z0 * z0 + z1 * z1)) / (2.0 * np.pi * l00 * l11)[None]


CAP_PANEL = 2.0         # cap panels of this many smallest standard deviations ...
CAP_ORDER = 12          # ... with this many Gauss-Legendre nodes per direction
CAP_REACH = 13.0        # only within this many largest standard deviations of the mean


def _cap_rule(means, covs):
    """(panel length, reach per component, whitened pdf factors) of the caps' Gauss-Legendre rule."""
    ev = np.linalg.eigvalsh(covs)
    h = CAP_PANEL * float(np.sqrt(ev.min()))
    reach = CAP_REACH * np.sqrt(ev.max(axis=1))
    l00 = np.sqrt(covs[:, 0, 0])
    l10 = covs[:, 1, 0] / l00
    l11 = np.sqrt(covs[:, 1, 1] - l10 * l10)
    return h, reach, (l00, l10, l11)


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

    def cap_moments(self, arcs):
        """Every component by Gauss-Legendre on the caps (gaussian_cap_moments)."""
        return gaussian_cap_moments(arcs, self.weights, self.means, self.covs)

    def scaled(self, c):
        return GaussianMixture(self.weights * c, self.means, self.covs)

    def __repr__(self):
        return f"GaussianMixture(K={len(self.weights)})"
