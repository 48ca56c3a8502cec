"""Limited-range Voronoi cells: V_i ∩ Q ∩ B(p_i, r_i), the part of its Voronoi cell an agent with
range r_i covers (Cortés, Martínez and Bullo, "Spatially-distributed coverage optimization and control
with limited-range interactions", ESAIM: COCV 11, 2005, where r_i = r/2 for communication range r).

The cells do not cover the region: what lies outside every agent's disk belongs to nobody (owner -1).
Boundaries are the Voronoi ridges and region edges inside the disks, and arcs of the disks inside the
Voronoi cells (geometry.arcs.ArcCells).
"""

from __future__ import annotations

import numpy as np

from .apollonius import _empty_arcs
from .arcs import ArcCells
from .cells import voronoi_cells, frame_for
from .curves import arc_intervals, arcs_array, clip_arcs

__all__ = ["limited_voronoi_cells"]


def _disk_interval(P, d, c, r):
    """t-range [t0, t1] of P + t d inside the disk |q - c| <= r (empty: t0 >= t1)."""
    w = P - c
    a = (d * d).sum(1)
    b = (w * d).sum(1)
    cc = (w * w).sum(1) - r * r
    disc = b * b - a * cc
    sq = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = np.clip(np.where(disc > 0, (-b - sq) / a, 2.0), 0.0, 1.0)
        t1 = np.clip(np.where(disc > 0, (-b + sq) / a, 2.0), 0.0, 1.0)
    empty = t1 <= t0
    return np.where(empty, 2.0, t0), np.where(empty, 2.0, t1)     # empty: (2, 2), past the segment


def limited_voronoi_cells(points, region, radius) -> ArcCells:
    """V_i ∩ region ∩ disk(p_i, radius_i) for `points` (n, 2), `radius` scalar or (n,) > 0."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    r = np.broadcast_to(np.asarray(radius, dtype=float), (n,)).copy()
    if n and not (np.all(np.isfinite(r)) and np.all(r > 0)):
        raise ValueError("limited_voronoi_cells: radii must be positive")
    vc = voronoi_cells(pts, region)
    if n == 0:
        return _empty_arcs(0, pts, region)
    seg, L, Rt = vc.segments, vc.left, vc.right
    P, d = seg[:, :2], seg[:, 2:] - seg[:, :2]
    l0, l1 = _disk_interval(P, d, pts[L], r[L])
    two = Rt >= 0
    r0, r1 = np.full(len(seg), 2.0), np.full(len(seg), 2.0)
    if two.any():
        r0[two], r1[two] = _disk_interval(P[two], d[two], pts[Rt[two]], r[Rt[two]])
    pieces, left, right = [], [], []

    def add(mask, t0, t1, lo, ro, reverse=False):
        ok = mask & (t1 > t0)
        if not ok.any():
            return
        a = P[ok] + t0[ok, None] * d[ok]
        b = P[ok] + t1[ok, None] * d[ok]
        pieces.append(np.concatenate([b, a], 1) if reverse else np.concatenate([a, b], 1))
        left.append(lo[ok])
        right.append(ro[ok])

    none = np.full(len(seg), -1)
    every = np.ones(len(seg), bool)
    add(two, np.maximum(l0, r0), np.minimum(l1, r1), L, Rt)          # inside both disks
    add(every, l0, np.minimum(l1, r0), L, none)                      # the left's disk only
    add(every, np.maximum(l0, r1), l1, L, none)
    add(two, r0, np.minimum(r1, l0), Rt, none, reverse=True)         # the right's disk only
    add(two, np.maximum(r0, l1), r1, Rt, none, reverse=True)

    # the disks' arcs inside their own Voronoi cells, clipped to the region
    gen = vc.generators
    centre, scale, _, Q, s = frame_for(region, pts)
    g = pts[gen] - centre
    rg = r[gen]
    m = len(gen)
    diff = g[:, None, :] - g[None]                                  # p_i - p_k
    A = (diff ** 2).sum(-1)
    B = 2 * rg[:, None] * diff[..., 0]
    C = 2 * rg[:, None] * diff[..., 1]
    A[np.arange(m), np.arange(m)] = np.nan
    ai, a0, asw = arc_intervals(A, B, C)
    kept, st, sw, _, _ = clip_arcs(region, centre, scale, Q, s, g[ai, 0], g[ai, 1], rg[ai], a0, asw)
    src = ai[kept]
    arcs = arcs_array(g[src, 0], g[src, 1], rg[src], st, sw, centre)
    segs = np.concatenate(pieces) if pieces else np.zeros((0, 4))
    left = np.concatenate(left) if left else np.zeros(0, int)
    right = np.concatenate(right) if right else np.zeros(0, int)
    return ArcCells(n, segs, left, right, arcs, gen[src], np.full(len(src), -1), pts, region)
