"""Multiplicatively weighted Voronoi cells for agents of different speeds, clipped to a region.

The cell of agent i with speed v_i is {q : |q - p_i| / v_i <= |q - p_j| / v_j for all j}: the points
it reaches first, moving straight at its speed (Okabe, Boots, Sugihara and Chiu, "Spatial
Tessellations", 2nd ed., 2000, section 3.1.1; the thesis' Appendix A.1 with alpha_i = 1 / v_i). The
boundary between a slower agent s and a faster agent f is the Apollonius circle
|q - p_s| = lambda |q - p_f|, lambda = v_s / v_f < 1, centre (p_s - lambda^2 p_f) / (1 - lambda^2),
radius lambda |p_s - p_f| / (1 - lambda^2), with the slower agent's cell inside; agents of equal speed
are separated by their bisector line. Cells need not be convex nor connected, and a fast agent's cell
can have holes (the cells of slower agents inside it).

Method: every pair's circle or line is cut by every other agent's condition |q - p_k|^2 / v_k^2 >=
|q - p_i|^2 / v_i^2 (geometry.curves: exact end points, midpoint tests), the pieces are clipped to the
region, and the region's boundary is split where they cross it and each piece assigned to the agent
that reaches its midpoint first. The work is O(n^3) in the number of agents (meant for teams up to a
few hundred). Speed ratios within 1e-8 of 1 count as equal (the circle would be more than 1e7 times
the agents' distance; the bisector line is then within 1e-8 of that distance of it).

Coincident agents: the fastest (then the lowest index) keeps the cell; equal-speed agents closer than
geometry.cells.MERGE times the scene keep only the lower index, as Voronoi cells do.
"""

from __future__ import annotations

import numpy as np

from .arcs import ArcCells
from .cells import MERGE, clip_ridges, frame_for
from .curves import arc_intervals, arcs_array, clip_arcs, line_intervals

__all__ = ["speed_cells", "EQUAL_SPEEDS"]

EQUAL_SPEEDS = 1e-8         # speed ratios within this of 1 count as equal


def _empty_arcs(n, pts, region):
    z4, zi = np.zeros((0, 4)), np.zeros(0, dtype=int)
    return ArcCells(n, z4, zi, zi, np.zeros((0, 8)), zi, zi, pts, region)


def _owners(pts, v):
    """Agents that can own a cell: of coincident agents the fastest (ties: lowest index)."""
    order = np.lexsort((np.arange(len(pts)), -v, pts[:, 1], pts[:, 0]))
    sp = pts[order]
    dup = np.zeros(len(pts), dtype=bool)
    dup[1:] = (sp[1:, 0] == sp[:-1, 0]) & (sp[1:, 1] == sp[:-1, 1])
    return np.sort(order[~dup])


def speed_cells(points, speeds, region) -> ArcCells:
    """Cells of `points` (n, 2) moving at `speeds` (n,) > 0, clipped to `region` (ArcCells)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    v = np.broadcast_to(np.asarray(speeds, dtype=float), (n,)).copy()
    if n and not (np.all(np.isfinite(pts)) and np.all(np.isfinite(v)) and np.all(v > 0)):
        raise ValueError("speed_cells: points must be finite and speeds positive")
    if n == 0:
        return _empty_arcs(0, pts, region)
    gen = _owners(pts, v)
    centre, scale, _, Q, s = frame_for(region, pts[gen])
    # equal-speed agents closer than MERGE * scale: the higher index has no cell
    g = pts[gen] - centre
    d2 = ((g[:, None] - g[None]) ** 2).sum(-1)
    same = np.abs(v[gen][:, None] / v[gen][None] - 1) <= EQUAL_SPEEDS
    close = np.triu(same & (d2 < (MERGE * scale) ** 2), 1)
    if close.any():
        gen = gen[~close.any(axis=0)]
        g = pts[gen] - centre
    return _cells(n, pts, region, gen, g, v[gen], centre, scale, Q, s)


def _cells(n, pts, region, gen, g, w, centre, scale, Q, s):
    m = len(g)
    inv2 = 1.0 / (w * w)

    def first_to_reach(probe):
        t2 = ((probe[:, None, :] - g[None]) ** 2).sum(-1) * inv2[None]
        return np.argmin(t2, axis=1)

    if m == 1:
        seg, left, right = clip_ridges(region, centre, scale, Q, s, np.zeros(0, int), np.zeros(0, int),
                                       np.zeros((0, 2)), np.zeros((0, 2)), first_to_reach)
        return _assemble(n, pts, region, gen, centre, seg, left, right, np.zeros((0, 8)),
                         np.zeros(0, int), np.zeros(0, int))
    i, j = np.triu_indices(m, 1)
    ratio = w[i] / w[j]
    line = np.abs(ratio - 1) <= EQUAL_SPEEDS
    ks = np.arange(m)

    # ---- circles: the slower agent s inside, the faster f outside --------------------------------
    ci, cj = i[~line], j[~line]
    slow = np.where(w[ci] < w[cj], ci, cj)
    fast = np.where(w[ci] < w[cj], cj, ci)
    lam = w[slow] / w[fast]
    l2 = lam * lam
    ps, pf = g[slow], g[fast]
    cen = (ps - l2[:, None] * pf) / (1 - l2)[:, None]
    rho = lam * np.hypot(*(ps - pf).T) / (1 - l2)
    dk = cen[:, None, :] - g[None]                                     # (K, m, 2)
    ds = cen - ps
    A = (np.einsum("kmi,kmi->km", dk, dk) + rho[:, None] ** 2) * inv2[None] \
        - ((ds * ds).sum(1) + rho ** 2)[:, None] * inv2[slow][:, None]
    G = 2 * rho[:, None, None] * (dk * inv2[None, :, None] - (ds * inv2[slow][:, None])[:, None, :])
    own = (ks[None] == slow[:, None]) | (ks[None] == fast[:, None])
    A = np.where(own, np.nan, A)
    ai, a0, asw = arc_intervals(A, G[..., 0], G[..., 1])
    kept, st, sw, hb, hu = clip_arcs(region, centre, scale, Q, s, cen[ai, 0], cen[ai, 1], rho[ai], a0, asw)
    src = ai[kept]
    arcs = arcs_array(cen[src, 0], cen[src, 1], rho[src], st, sw, centre)
    arc_left, arc_right = slow[src], fast[src]

    # ---- lines: equal speeds, the bisector with i on its left -------------------------------------
    li, lj = i[line], j[line]
    M = 0.5 * (g[li] + g[lj])
    dij = g[li] - g[lj]
    d = np.stack([dij[:, 1], -dij[:, 0]], axis=1) / np.hypot(dij[:, 0], dij[:, 1])[:, None]
    lo, hi = _box_range(M, d, Q, scale)
    hitbox = hi > lo
    li, lj, M, d, lo, hi = li[hitbox], lj[hitbox], M[hitbox], d[hitbox], lo[hitbox], hi[hitbox]
    mk = M[:, None, :] - g[None]                                       # (K, m, 2)
    mi = M - g[li]
    vi2 = inv2[li]
    qa = inv2[None] - vi2[:, None]
    qb = 2 * (np.einsum("ki,kmi->km", d, mk) * inv2[None] - ((d * mi).sum(1) * vi2)[:, None])
    qc = np.einsum("kmi,kmi->km", mk, mk) * inv2[None] - ((mi * mi).sum(1) * vi2)[:, None]
    own = (ks[None] == li[:, None]) | (ks[None] == lj[:, None])
    qa = np.where(own, np.nan, qa)
    pi_, t0, t1 = line_intervals(qa, qb, qc, lo, hi)
    P = M[pi_] + t0[:, None] * d[pi_]
    r = (t1 - t0)[:, None] * d[pi_]
    seg, left, right = clip_ridges(region, centre, scale, Q, s, li[pi_], lj[pi_], P, r, first_to_reach,
                                   extra=(hb, hu))
    return _assemble(n, pts, region, gen, centre, seg, left, right, arcs, arc_left, arc_right)


def _box_range(M, d, Q, scale):
    """Parameter range [lo, hi] of the lines M + t d (unit d) inside the box around the region
    (local frame), widened by 1e-6 of the scene."""
    pad = 1e-6 * scale
    bmin = Q.min(axis=0) - pad
    bmax = Q.max(axis=0) + pad
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (bmin[None] - M) / d
        tb = (bmax[None] - M) / d
    t_lo = np.where(d == 0, np.where((M >= bmin) & (M <= bmax), -np.inf, np.inf), np.minimum(ta, tb))
    t_hi = np.where(d == 0, np.where((M >= bmin) & (M <= bmax), np.inf, -np.inf), np.maximum(ta, tb))
    return t_lo.max(axis=1), t_hi.min(axis=1)


def _assemble(n, pts, region, gen, centre, seg, left, right, arcs, arc_left, arc_right):
    seg = seg + np.concatenate([centre, centre])
    left = gen[left]
    right = np.where(right >= 0, gen[np.maximum(right, 0)], -1)
    return ArcCells(n, seg, left, right, arcs, gen[arc_left], gen[arc_right], pts, region)
