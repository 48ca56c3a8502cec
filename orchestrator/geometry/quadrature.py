"""Triangle quadrature over cells: the kernel every non-closed-form integral in hetcov uses.

Two rules share one 1-to-4 triangle split (`split4`, corners and edge midpoints):

- `integrate`, the general fallback for arbitrary densities: every cell is fanned into signed
  triangles (fan point, A, B), one per boundary edge, with the fan point at the mean of the cell's
  edge starting points; the signed sum is exact for any closed boundary, so non-convex, multi-part and
  holed cells need no special case. Each triangle gets a collapsed (Duffy) Gauss-Legendre rule of
  `order` x `order` points, exact for polynomials of degree 2*order - 2 in each direction; `refine`
  splits every triangle into 4**refine before that (for integrands with kinks).
- `adaptive_triangle_moments`, for integrands that are smooth except along curves (the distance to the
  boundary): cells are triangulated (`triangulate_cells`, shapely constrained Delaunay, which handles
  non-convex, holed and multi-part cells), and each triangle is integrated with Radon's 7-point rule
  (degree 5) under adaptive 1-to-4 refinement.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import shapely

from .moments import Moments

__all__ = ["triangle_rule", "fan_triangles", "integrate", "split4", "triangulate_cells",
           "adaptive_triangle_moments"]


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


# ---- triangulated cells and the adaptive 7-point rule ---------------------------------------------

# Radon's 7-point rule, exact for polynomials of degree 5 (barycentric coordinates, weights sum to 1).
_S15 = math.sqrt(15.0)
_A1, _B1 = (6 - _S15) / 21, (9 + 2 * _S15) / 21
_A2, _B2 = (6 + _S15) / 21, (9 - 2 * _S15) / 21
_W1, _W2 = (155 - _S15) / 1200, (155 + _S15) / 1200
_BARY = np.array([[1 / 3, 1 / 3, 1 / 3],
                  [_A1, _A1, _B1], [_A1, _B1, _A1], [_B1, _A1, _A1],
                  [_A2, _A2, _B2], [_A2, _B2, _A2], [_B2, _A2, _A2]])
_WEIGHTS = np.array([9 / 40, _W1, _W1, _W1, _W2, _W2, _W2])


def triangulate_cells(geoms):
    """Triangles (T, 3, 2) and owner (T,) of a list of shapely (Multi)Polygons; empty cells give none."""
    tris, owner = [], []
    for i, g in enumerate(geoms):
        if g is None or g.is_empty or g.area <= 0.0:
            continue
        parts = [g] if g.geom_type == "Polygon" else [p for p in getattr(g, "geoms", [])
                                                       if p.geom_type == "Polygon"]
        for p in parts:
            if p.area <= 0.0:
                continue
            tc = shapely.constrained_delaunay_triangles(p)
            coords = shapely.get_coordinates(shapely.get_exterior_ring(
                np.asarray(shapely.get_parts(tc)))).reshape(-1, 4, 2)[:, :3]
            tris.append(coords)
            owner.append(np.full(len(coords), i))
    if not tris:
        return np.zeros((0, 3, 2)), np.zeros(0, dtype=int)
    return np.concatenate(tris), np.concatenate(owner)


def _radon7(tris, f):
    """The 7-point rule for [∫f, ∫f x, ∫f y] over each triangle: (T, 3), and the areas (T,)."""
    nodes = np.einsum("kj,tjd->tkd", _BARY, tris)                    # (T, 7, 2)
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    vals = np.asarray(f(nodes.reshape(-1, 2)), float).reshape(nodes.shape[:2])
    wv = vals * _WEIGHTS * area[:, None]
    return np.stack([wv.sum(1), (wv * nodes[..., 0]).sum(1), (wv * nodes[..., 1]).sum(1)], 1), area


def adaptive_triangle_moments(tris, owner, n, f, scale=1.0, tol=1e-10, max_level=8):
    """Adaptive quadrature of f over triangles grouped by owner: mass (n,), first (n, 2).

    A triangle is accepted when |rule - sum of the rule over its 4 children| <= tol * scale * area,
    or at max_level; the children's sum is what is kept."""
    mass, first = np.zeros(n), np.zeros((n, 2))
    if len(tris) == 0:
        return mass, first
    parent, _ = _radon7(tris, f)
    for level in range(max_level + 1):
        kids = split4(tris)
        # the middle child as (ab, bc, ca): the rule is symmetric, the order only changes rounding,
        # and this order keeps the heuristic's D moments bit-identical to earlier versions
        kids[:, 3] = kids[:, 3][:, [2, 0, 1]]
        T = len(tris)
        kid_vals, kid_area = _radon7(kids.reshape(-1, 3, 2), f)
        kid_vals = kid_vals.reshape(T, 4, 3)
        summed = kid_vals.sum(1)
        area = kid_area.reshape(T, 4).sum(1)
        err = np.abs(summed[:, 0] - parent[:, 0])
        done = (err <= tol * scale * np.maximum(area, 1e-300)) | (level == max_level)
        np.add.at(mass, owner[done], summed[done, 0])
        np.add.at(first, owner[done], summed[done, 1:])
        keep = ~done
        if not keep.any():
            break
        tris = kids[keep].reshape(-1, 3, 2)
        parent = kid_vals[keep].reshape(-1, 3)
        owner = np.repeat(owner[keep], 4)
    return mass, first
