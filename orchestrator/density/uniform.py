"""Uniform density (constant value), exact by Green's theorem."""

from __future__ import annotations

import numpy as np

from ..geometry.arcs import cap_moments
from ..geometry.moments import polygon_moments
from .base import Density, Sum


class Uniform(Density):
    def __init__(self, value=1.0):
        self.value = float(value)

    def __call__(self, q):
        return np.full(len(np.asarray(q).reshape(-1, 2)), self.value)

    def moments(self, cells):
        return polygon_moments(cells).scaled(self.value)

    def cap_moments(self, arcs):
        """Closed forms (geometry.arcs.cap_moments)."""
        return cap_moments(arcs).scaled(self.value)

    def ray_moments(self, origins, cos, sin, lengths):
        return uniform_ray_moments(lengths, self.value)

    def length_scale(self, centers=None, reaches=None):
        return np.inf if centers is None else np.full(len(centers), np.inf)

    def scaled(self, c):
        return Uniform(self.value * c)

    def __repr__(self):
        return f"Uniform({self.value:g})"


def uniform_ray_moments(lengths, value):
    """(m, 3): value R^(j+1) / (j+1), the radial integrals of a constant along rays of lengths R."""
    R = np.asarray(lengths, dtype=float).reshape(-1, 1)
    return value * R ** np.arange(2, 5) / np.arange(2, 5)


def constant_value(density):
    """The value of a uniform density (a Uniform, or a Sum of them), else None."""
    if isinstance(density, Uniform):
        return density.value
    if isinstance(density, Sum):
        total = 0.0
        for c, part in zip(density.coefs, density.parts):
            v = constant_value(part)
            if v is None:
                return None
            total += c * v
        return total
    return None
