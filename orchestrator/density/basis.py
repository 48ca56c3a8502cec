"""Chapter 4 basis density phi(q) = K(q)^T a + constant.

K_j(q) = exp(-|q - c_j|^2 / (2 sigma^2)) / (2 pi sigma^2), i.e. the pdf of N(c_j, sigma^2 I), so the
moments are the Gaussian closed forms. The constant is a fixed, known offset (not a basis function
and not estimated); it contributes through the uniform (Green) moments.
"""

from __future__ import annotations

import numpy as np

from ..geometry.arcs import cap_moments
from ..geometry.moments import gaussian_component_moments, gaussian_mixture_moments, polygon_moments
from .base import Density
from .gaussian import gaussian_cap_moments, gaussian_component_cap_moments, gaussian_ray_moments
from .uniform import uniform_ray_moments


class Basis(Density):
    def __init__(self, centers, sigma, a, constant=0.0):
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 2)
        self.sigma = float(sigma)
        if not self.sigma > 0:
            raise ValueError("sigma must be positive")
        self.a = np.broadcast_to(np.asarray(a, dtype=float), (len(self.centers),)).copy()
        self.constant = float(constant)
        self._covs = (self.sigma ** 2) * np.broadcast_to(np.eye(2), (len(self.centers), 2, 2))

    @property
    def m(self):
        return len(self.centers)

    def features(self, q):
        q = np.asarray(q, dtype=float).reshape(-1, 2)
        d2 = ((q[:, None, :] - self.centers[None]) ** 2).sum(-1)
        return np.exp(-d2 / (2 * self.sigma ** 2)) / (2 * np.pi * self.sigma ** 2)

    def __call__(self, q):
        return self.features(q) @ self.a + self.constant

    def component_moments(self, cells):
        """(mass (n, m), first (n, m, 2)): int_{V_i} K_j and int_{V_i} K_j q, over Cells or over
        ArcCells (the polygon of chords in closed form plus every arc's cap by Gauss-Legendre)."""
        arcs = getattr(cells, "arcs", None)
        polygons = cells if arcs is None else cells.chord_cells()
        M, L, _ = gaussian_component_moments(polygons, self.centers, self._covs, second=False)
        if arcs is not None and len(arcs):
            cap_mass, cap_first = gaussian_component_cap_moments(arcs, self.centers, self._covs)
            for owners, sign in ((cells.arc_left, 1.0), (cells.arc_right, -1.0)):
                ok = owners >= 0
                np.add.at(M, owners[ok], sign * cap_mass[ok])
                np.add.at(L, owners[ok], sign * cap_first[ok])
        return M, L

    def moments(self, cells):
        out = gaussian_mixture_moments(cells, self.a, self.centers, self._covs)
        if self.constant:
            out = out + polygon_moments(cells).scaled(self.constant)
        return out

    def cap_moments(self, arcs):
        """The Gaussians as GaussianMixture's (Gauss-Legendre on the caps), the constant in closed form."""
        out = gaussian_cap_moments(arcs, self.a, self.centers, self._covs)
        if self.constant:
            out = out + cap_moments(arcs).scaled(self.constant)
        return out

    def ray_moments(self, origins, cos, sin, lengths):
        """The Gaussians as GaussianMixture's (gaussian_ray_moments), the constant in closed form."""
        out = gaussian_ray_moments(origins, cos, sin, lengths, self.a, self.centers, self._covs)
        if self.constant:
            out = out + uniform_ray_moments(lengths, self.constant)
        return out

    def length_scale(self, centers=None, reaches=None):
        return self.sigma if centers is None else np.full(len(centers), self.sigma)

    def scaled(self, c):
        return Basis(self.centers, self.sigma, self.a * c, self.constant * c)

    def __repr__(self):
        return f"Basis(m={self.m}, sigma={self.sigma:g}, constant={self.constant:g})"
