"""Uniform density (constant value), exact by Green's theorem."""

from __future__ import annotations

import numpy as np

from ..geometry.arcs import cap_moments
from ..geometry.moments import polygon_moments
from .base import Density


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

    def scaled(self, c):
        return Uniform(self.value * c)

    def __repr__(self):
        return f"Uniform({self.value:g})"
