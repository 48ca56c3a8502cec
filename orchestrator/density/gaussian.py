"""Gaussian mixture sum_k w_k N(mu_k, Sigma_k), exact over polygons (Owen's T and erf edge terms)."""

from __future__ import annotations

import numpy as np

from ..geometry.arcs import quadrature_cap_moments
from ..geometry.moments import gaussian_component_moments, gaussian_mixture_moments
from .base import Density


def gaussian_pdf(q, means, covs):
    """(k, K) values of every component's pdf at the points q (k, 2)."""
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    L = np.linalg.cholesky(covs)
    Linv = np.linalg.inv(L)
    z = np.einsum("kij,qkj->qki", Linv, q[:, None, :] - means[None])
    det = L[:, 0, 0] * L[:, 1, 1]
    return np.exp(-0.5 * np.einsum("qki,qki->qk", z, z)) / (2.0 * np.pi * det)[None]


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
        """Gauss-Legendre on every cap with panels no longer than the smallest standard deviation
        (geometry.arcs.cap_quadrature; error below 1e-13 of the mass, docs/numerics.md)."""
        if not len(self.weights):
            return quadrature_cap_moments(arcs, lambda q: np.zeros(len(q)), np.inf, 1)
        h = float(np.sqrt(np.linalg.eigvalsh(self.covs).min()))
        return quadrature_cap_moments(arcs, self, h)

    def scaled(self, c):
        return GaussianMixture(self.weights * c, self.means, self.covs)

    def __repr__(self):
        return f"GaussianMixture(K={len(self.weights)})"
