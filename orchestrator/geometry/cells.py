"""Exact bounded Voronoi cells clipped to a region, as oriented boundary segments.

Method: Delaunay triangulation (qhull) of the distinct generators plus four far "ghost" points, whose
cells provably never reach Q, so every generator's Voronoi cell is bounded. Each Voronoi ridge
(circumcentre to circumcentre) is split where it crosses the boundary of Q and the pieces whose
midpoint lies in the interior of Q are kept. The boundary of Q is split at the same crossings and
every piece goes to the generator nearest to its midpoint. Together these are the boundaries of
V_i ∩ Q for every i, for convex, non-convex and holed regions alike, with multi-part cells where Q
makes them.

Each ridge piece is stored once (`segments`, with `left`/`right` owners, `right = -1` on the region
boundary); `edges`/`owner` list every cell's boundary with the cell interior on the left.

Coincident points: of points with identical coordinates only the lowest index gets the cell; the
others get an empty cell (mass 0; the outer controller holds them in place). Points that qhull
drops as numerically coplanar (closer than ~1e-13 of the scene size to another point) likewise
get an empty cell. Points outside Q are fine; their cell may be empty.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.spatial import Delaunay, cKDTree

_EPS = 1e-12


@dataclass
class Cells:
    n: int
    edges: np.ndarray               # (E, 4) [x0, y0, x1, y1], cell interior on the left
    owner: np.ndarray               # (E,)
    neighbours: np.ndarray          # (P, 2), i < j
    points: np.ndarray = None       # (n, 2) generators
    segments: np.ndarray = None     # (S, 4) each boundary piece once, `left` cell on its left
    left: np.ndarray = None         # (S,)
    right: np.ndarray = None        # (S,)  -1: the region's boundary
    region: object = None
    _vor: tuple = field(default=None, repr=False)    # (vertex coords (V, 2), owner (V,)) unclipped
    _geoms: list = field(default=None, repr=False)

    def geometries(self):
        """shapely geometry of every cell (Polygon / MultiPolygon / empty), built on first use."""
        if self._geoms is None:
            coords, own = self._vor
            geoms = np.array([shapely.Polygon()] * self.n, dtype=object)
            if len(own):
                mp = shapely.multipoints(coords, indices=own)
                ids = np.unique(own)
                hulls = shapely.convex_hull(mp)
                geoms[ids] = shapely.intersection(hulls, self.region.polygon)
            self._geoms = list(geoms)
        return self._geoms


def _empty(n, pts, region):
    z4 = np.zeros((0, 4))
    zi = np.zeros(0, dtype=int)
    return Cells(n, z4, zi, np.zeros((0, 2), dtype=int), pts, z4, zi, zi, region,
                 (np.zeros((0, 2)), zi))


def _circumcentres(p, simp):
    a = p[simp[:, 0]]
    b = p[simp[:, 1]] - a
    c = p[simp[:, 2]] - a
    d = 2.0 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
    bb = np.einsum("ij,ij->i", b, b)
    cc = np.einsum("ij,ij->i", c, c)
    ux = (c[:, 1] * bb - b[:, 1] * cc) / d
    uy = (b[:, 0] * cc - c[:, 0] * bb) / d
    return a + np.stack([ux, uy], axis=1)


def _split(starts, vec, ids, params, count):
    """Pieces of `count` parametrised segments split at (ids, params); returns piece id, t0, t1."""
    all_ids = np.concatenate([np.arange(count), np.arange(count), ids])
    all_t = np.concatenate([np.zeros(count), np.ones(count), params])
    order = np.lexsort((all_t, all_ids))
    all_ids, all_t = all_ids[order], all_t[order]
    same = all_ids[:-1] == all_ids[1:]
    return all_ids[:-1][same], all_t[:-1][same], all_t[1:][same]


def voronoi_cells(points, region) -> Cells:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or (pts.size and pts.shape[1] != 2):
        pts = pts.reshape(-1, 2)
    n = len(pts)
    if n and not np.all(np.isfinite(pts)):
        raise ValueError("voronoi_cells: points must be finite")
    if n == 0:
        return _empty(0, pts, region)
    _, first = np.unique(pts, axis=0, return_index=True)
    gen = np.sort(first)                          # agent ids that own a cell
    g = pts[gen]
    m = len(g)

    xmin, ymin, xmax, ymax = region.bounds
    lo = np.minimum(g.min(axis=0), (xmin, ymin))
    hi = np.maximum(g.max(axis=0), (xmax, ymax))
    centre = 0.5 * (lo + hi)
    scale = max(float(np.hypot(*(hi - lo))), 1e-300)
    R = 3.0 * scale
    ghosts = np.array([[R, 0.0], [0.0, R], [-R, 0.0], [0.0, -R]])
    local = np.vstack([g - centre, ghosts])
    tri = Delaunay(local)
    simp, nbr = tri.simplices, tri.neighbors
    used = np.zeros(m + 4, dtype=bool)
    used[simp.ravel()] = True
    cc = _circumcentres(local, simp)

    # Voronoi ridges: one per interior Delaunay edge between two real generators
    t_idx = np.arange(len(simp))
    ra, rb, v0, v1 = [], [], [], []
    for k in range(3):
        nb = nbr[:, k]
        sel = nb > t_idx
        ra.append(simp[sel, (k + 1) % 3]); rb.append(simp[sel, (k + 2) % 3])
        v0.append(t_idx[sel]); v1.append(nb[sel])
    ra, rb, v0, v1 = map(np.concatenate, (ra, rb, v0, v1))
    # unclipped Voronoi polygons (hull of each generator's ridge ends), for geometries()
    vo = np.concatenate([ra, rb])
    vv = np.concatenate([v0, v0])
    vw = np.concatenate([v1, v1])
    sel = vo < m
    vo, vv, vw = vo[sel], vv[sel], vw[sel]
    vo2 = np.concatenate([vo, vo])
    order = np.argsort(vo2, kind="stable")
    vor = (cc[np.concatenate([vv, vw])][order] + centre, gen[vo2[order]])
    real = (ra < m) & (rb < m)
    ra, rb, v0, v1 = ra[real], rb[real], v0[real], v1[real]
    P = cc[v0]
    r = cc[v1] - P
    # orient: generator `ra` on the left of P -> P + r
    d_ab = local[ra] - local[rb]
    flip = (r[:, 0] * d_ab[:, 1] - r[:, 1] * d_ab[:, 0]) < 0
    ra, rb = np.where(flip, rb, ra), np.where(flip, ra, rb)

    # intersections ridge x region boundary
    bs = region.segments - np.concatenate([centre, centre])
    Q = bs[:, :2]
    s = bs[:, 2:] - Q
    S, B = len(P), len(Q)
    denom = r[:, None, 0] * s[None, :, 1] - r[:, None, 1] * s[None, :, 0]
    w = Q[None, :, :] - P[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * s[None, :, 1] - w[..., 1] * s[None, :, 0]) / denom
        u = (w[..., 0] * r[:, None, 1] - w[..., 1] * r[:, None, 0]) / denom
    hit = (np.abs(denom) > 0) & (t >= -_EPS) & (t <= 1 + _EPS) & (u >= -_EPS) & (u <= 1 + _EPS)
    hs, hb = np.nonzero(hit)
    ht, hu = np.clip(t[hs, hb], 0, 1), np.clip(u[hs, hb], 0, 1)

    tol = _EPS * scale
    # ridge pieces inside Q
    pid, t0, t1 = _split(P, r, hs, ht, S)
    rlen = np.hypot(r[:, 0], r[:, 1])
    keep = (t1 - t0) * rlen[pid] > tol
    pid, t0, t1 = pid[keep], t0[keep], t1[keep]
    mid = P[pid] + (0.5 * (t0 + t1))[:, None] * r[pid] + centre
    inside = region.contains_strict(mid)
    pid, t0, t1 = pid[inside], t0[inside], t1[inside]
    seg_r = np.hstack([P[pid] + t0[:, None] * r[pid], P[pid] + t1[:, None] * r[pid]])
    left_r, right_r = ra[pid], rb[pid]

    # region boundary pieces, each owned by the generator nearest to its midpoint
    bid, u0, u1 = _split(Q, s, hb, hu, B)
    slen = np.hypot(s[:, 0], s[:, 1])
    keep = (u1 - u0) * slen[bid] > tol
    bid, u0, u1 = bid[keep], u0[keep], u1[keep]
    seg_b = np.hstack([Q[bid] + u0[:, None] * s[bid], Q[bid] + u1[:, None] * s[bid]])
    midb = 0.5 * (seg_b[:, :2] + seg_b[:, 2:])
    alive = np.flatnonzero(used[:m])
    if len(alive) * len(midb) <= 40000:
        d2 = ((midb[:, None, :] - local[alive][None]) ** 2).sum(-1)
        own_b = alive[np.argmin(d2, axis=1)]
    else:
        own_b = alive[cKDTree(local[alive]).query(midb)[1]]

    segments = np.vstack([seg_r, seg_b]) + np.concatenate([centre, centre])
    left = gen[np.concatenate([left_r, own_b])]
    right = np.concatenate([gen[right_r], np.full(len(own_b), -1)])
    inner = right >= 0
    edges = np.vstack([segments, segments[inner][:, [2, 3, 0, 1]]])
    owner = np.concatenate([left, right[inner]])
    pairs = np.sort(np.stack([left[inner], right[inner]], axis=1), axis=1)
    neighbours = np.unique(pairs, axis=0) if len(pairs) else np.zeros((0, 2), dtype=int)
    return Cells(n, edges, owner, neighbours.astype(int), pts, segments, left, right, region, vor)
