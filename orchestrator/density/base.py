"""Density interface and the generic combinators (sums, scaling, arbitrary callables)."""

from __future__ import annotations

import numpy as np

from ..geometry.arcs import quadrature_cap_moments, scatter_caps
from ..geometry.cells import Cells
from ..geometry.moments import Moments
from ..geometry import quadrature

CAP_ORDER = 16          # Gauss-Legendre nodes per direction on a cap for densities without their own rule


def cell_moments(density, cells) -> Moments:
    """Moments of `density` over Cells, or over ArcCells: the polygon of chords by the density's
    own (exact) rule plus every arc's cap (geometry.arcs)."""
    arcs = getattr(cells, "arcs", None)
    if arcs is None:
        return density.moments(cells)
    mom = density.moments(cells.chord_cells())
    if len(arcs):
        mom = mom + scatter_caps(cells, density.cap_moments(arcs))
    return mom


def region_cells(region) -> Cells:
    """The whole region as one cell (for totals and normalisation)."""
    seg = region.segments
    zero = np.zeros(len(seg), dtype=int)
    return Cells(1, seg.copy(), zero, np.zeros((0, 2), dtype=int),
                 np.asarray(region.polygon.representative_point().coords), seg, zero,
                 np.full(len(seg), -1), region, np.zeros(1, dtype=int), None)


class Density:
    """Importance per unit area. Subclasses give __call__ and moments()."""

    def __call__(self, q):
        raise NotImplementedError

    def moments(self, cells) -> Moments:
        raise NotImplementedError

    def cap_moments(self, arcs) -> Moments:
        """Signed moments over the caps of circular arcs (geometry.arcs); here by one panel of
        CAP_ORDER x CAP_ORDER Gauss-Legendre nodes per cap, for smooth densities."""
        return quadrature_cap_moments(arcs, self, np.inf, CAP_ORDER)

    def ray_moments(self, origins, cos, sin, lengths):
        """(m, 3): integral from 0 to R of rho^j phi(o + rho u) d rho (j = 1, 2, 3) along rays from the
        origins (m, 2) in the directions (cos, sin) of lengths R, in closed form; None where this
        density has none (the caller integrates numerically)."""
        return None

    def length_scale(self, centers=None, reaches=None):
        """The shortest distance over which this density changes by a good part of itself (a
        Gaussian's smallest standard deviation), for quadrature rules to resolve; inf for a constant,
        None where unknown. With `centers` (p, 2) and `reaches` (p,): (p,) such scales within each
        disc (where a part too far away to matter may be left out)."""
        return None

    def total(self, region) -> float:
        return float(self.moments(region_cells(region)).mass[0])

    def scaled(self, c) -> "Density":
        return Sum([self], [c])

    def normalised(self, region) -> "Density":
        """Scaled so that its integral over the region is 1."""
        tot = self.total(region)
        if not tot > 0:
            raise ValueError(f"density has no mass over the region (integral {tot:g})")
        return self.scaled(1.0 / tot)

    def __add__(self, other):
        return Sum([self, other], [1.0, 1.0])

    def __mul__(self, c):
        return self.scaled(float(c))

    __rmul__ = __mul__


class Sum(Density):
    """sum_i c_i * parts_i; moments add linearly (e.g. phi + d exp(-c t) D(q))."""

    def __init__(self, parts, coefs=None):
        self.parts = list(parts)
        self.coefs = [1.0] * len(self.parts) if coefs is None else [float(c) for c in coefs]

    def __call__(self, q):
        q = np.asarray(q, dtype=float).reshape(-1, 2)
        out = np.zeros(len(q))
        for c, p in zip(self.coefs, self.parts):
            if c:
                out += c * p(q)
        return out

    def moments(self, cells):
        out = Moments.zeros(cells.n)
        for c, p in zip(self.coefs, self.parts):
            if c:
                out = out + p.moments(cells).scaled(c)
        return out

    def cap_moments(self, arcs):
        out = Moments.zeros(len(arcs))
        for c, p in zip(self.coefs, self.parts):
            if c:
                out = out + p.cap_moments(arcs).scaled(c)
        return out

    def ray_moments(self, origins, cos, sin, lengths):
        out = None
        for c, p in zip(self.coefs, self.parts):
            if c:
                m = p.ray_moments(origins, cos, sin, lengths)
                if m is None:
                    return None
                out = c * m if out is None else out + c * m
        return out if out is not None else np.zeros((len(np.reshape(lengths, -1)), 3))

    def length_scale(self, centers=None, reaches=None):
        scales = [p.length_scale(centers, reaches) for c, p in zip(self.coefs, self.parts) if c]
        if any(v is None for v in scales):
            return None
        if centers is None:
            return min(scales, default=np.inf)
        return np.min([np.full(len(centers), np.inf), *scales], axis=0)

    def scaled(self, c):
        return Sum(self.parts, [c * k for k in self.coefs])

    def __repr__(self):
        return " + ".join(f"{c:g}*{p!r}" for c, p in zip(self.coefs, self.parts))


class QuadratureDensity(Density):
    """An arbitrary callable func(q (k, 2)) -> (k,), integrated by high-order triangle quadrature."""

    def __init__(self, func, order=8, refine=0):
        self.func, self.order, self.refine = func, order, refine

    def __call__(self, q):
        return np.asarray(self.func(np.asarray(q, dtype=float).reshape(-1, 2)), dtype=float)

    def moments(self, cells):
        return quadrature.integrate(self.func, cells, self.order, self.refine)
