"""Triangle quadrature over cells: the general fallback for densities without closed-form moments.

`integrate`: every cell is fanned into signed triangles (fan point, A, B), one per boundary edge, with
the fan point at the mean of the cell's edge starting points; the signed sum is exact for any closed
boundary, so non-convex, multi-part and holed cells need no special case. Each triangle gets a
collapsed (Duffy) Gauss-Legendre rule of `order` x `order` points, exact for polynomials of degree
2*order - 2 in each direction; `refine` splits every triangle into 4**refine first (`split4`, at the
edge midpoints), for integrands with kinks. (The distance to the boundary, whose kinks are known, is
integrated exactly instead: geometry.distance.)
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .moments import Moments

__all__ = ["triangle_rule", "fan_triangles", "integrate", "split4"]


def split4(tris):
    """(T, 3, 2) -> (T, 4, 3, 2): each triangle (a, b, c) split at its edge midpoints into
    (a, ab, ca), (ab, b, bc), (ca, bc, c) and the middle one (bc, ca, ab), whose vertex i lies opposite
    the parent's vertex i. Every child has the parent's orientation."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
    return np.stack([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                     np.stack([ca, bc, c], 1), np.stack([bc, ca, ab], 1)], 1)


# ---- fan triangles and the collapsed Gauss-Legendre rule ------------------------------------------

@lru_cache(maxsize=None)
def triangle_rule(order=8):
    """Points (Q, 2) in the unit triangle {x, y >= 0, x + y <= 1} and weights summing to 1/2."""
    g, w = np.polynomial.legendre.leggauss(order)
    g = 0.5 * (g + 1.0)
    w = 0.5 * w
    a, b = np.meshgrid(g, g, indexing="ij")
    wa, wb = np.meshgrid(w, w, indexing="ij")
    x = a.ravel()
    y = ((1.0 - a) * b).ravel()
    wt = (wa * wb * (1.0 - a)).ravel()
    return np.stack([x, y], axis=1), wt


def _refine(tri, levels):
    """Split every triangle `levels` times; the children of one split are listed child by child
    (all first children, then all second ones, ...)."""
    for _ in range(levels):
        tri = split4(tri).transpose(1, 0, 2, 3).reshape(-1, 3, 2)
    return tri


def fan_triangles(cells):
    """(E, 3, 2) signed triangles (fan point, A, B) and their owners (E,)."""
    e = cells.edges
    own = cells.owner
    cnt = np.bincount(own, minlength=cells.n)
    cx = np.bincount(own, e[:, 0], minlength=cells.n) / np.maximum(cnt, 1)
    cy = np.bincount(own, e[:, 1], minlength=cells.n) / np.maximum(cnt, 1)
    o = np.stack([cx[own], cy[own]], axis=1)
    return np.stack([o, e[:, :2], e[:, 2:]], axis=1), own


def integrate(func, cells, order=8, refine=0):
    """Moments of an arbitrary density func(q (k, 2)) -> (k,) over every cell."""
    tri, own = fan_triangles(cells)
    if refine:
        T = len(tri)
        tri = _refine(tri, refine)
        own = np.tile(own, 4 ** refine) if T else own
    if len(tri) == 0:
        return Moments.zeros(cells.n)
    pts, wts = triangle_rule(order)
    o = tri[:, 0]
    a = tri[:, 1] - o
    b = tri[:, 2] - o
    det = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]            # signed
    q = o[:, None, :] + pts[None, :, 0, None] * a[:, None, :] + pts[None, :, 1, None] * b[:, None, :]
    f = np.asarray(func(q.reshape(-1, 2)), dtype=float).reshape(len(tri), len(wts))
    wf = f * wts[None] * det[:, None]                    # (T, Q)
    n = cells.n
    m = np.bincount(own, wf.sum(1), minlength=n)
    fx = np.einsum("tq,tqi->ti", wf, q)
    fxx = np.einsum("tq,tqi,tqj->tij", wf, q, q)
    first = np.stack([np.bincount(own, fx[:, i], minlength=n) for i in range(2)], axis=1)
    second = np.stack([np.stack([np.bincount(own, fxx[:, i, j], minlength=n) for j in range(2)], -1)
                       for i in range(2)], axis=1)
    return Moments(m, first, second)
