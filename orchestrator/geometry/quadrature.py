"""High-order triangle quadrature over cells: the general fallback for arbitrary densities.

Every cell is fanned into signed triangles (fan point, A, B), one per boundary edge, with the fan
point at the mean of the cell's edge starting points; the signed sum is exact for any closed
boundary, so non-convex, multi-part and holed cells need no special case. Each triangle gets a
collapsed (Duffy) Gauss-Legendre rule of `order` x `order` points, exact for polynomials of degree
2*order - 2 in each direction; `refine` splits every triangle into 4**refine before that (for
integrands with kinks, e.g. the boundary distance D(q)).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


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
    for _ in range(levels):
        o, a, b = tri[:, 0], tri[:, 1], tri[:, 2]
        oa, ab, bo = 0.5 * (o + a), 0.5 * (a + b), 0.5 * (b + o)
        tri = np.concatenate([np.stack(t, axis=1) for t in
                              ((o, oa, bo), (oa, a, ab), (bo, ab, b), (ab, bo, oa))])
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
    from .moments import Moments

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
