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

Coincident points: of points closer than MERGE (1e-8) times the scene size to each other only the
lowest index gets the cell; the others get an empty cell (mass 0; the outer controller holds them
in place). Points outside Q are fine; their cell may be empty.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.spatial import Delaunay, Voronoi, cKDTree

_EPS = 1e-12
MERGE = 1e-8            # generators closer than this (relative to the scene) count as one


class _Derived:
    """A Cells attribute computed from the segments on first use unless given (None: not yet)."""

    def __init__(self, name, compute):
        self.slot, self.compute = "_" + name, compute

    def __get__(self, cells, owner=None):
        if cells is None:
            return self
        value = cells.__dict__.get(self.slot)
        if value is None:
            value = cells.__dict__[self.slot] = self.compute(cells)
        return value

    def __set__(self, cells, value):
        cells.__dict__[self.slot] = value


def _edges_and_owner(cells):
    inner = cells.right >= 0
    cells.owner = np.concatenate([cells.left, cells.right[inner]])
    return np.concatenate([cells.segments, cells.segments[inner][:, [2, 3, 0, 1]]])


def _owner(cells):
    cells.edges                                  # sets the owner too
    return cells.__dict__["_owner"]


def _neighbours(cells):
    inner = cells.right >= 0
    lr = np.sort(np.stack([cells.left[inner], cells.right[inner]], axis=1), axis=1)
    if not len(lr):
        return np.zeros((0, 2), dtype=int)
    n = cells.n
    code = np.unique(lr[:, 0] * n + lr[:, 1])
    return np.stack([code // n, code % n], axis=1)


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
    generators: np.ndarray = None   # agent ids whose Voronoi cells these are (qhull-kept, distinct);
                                    # None for Cells that are not a Voronoi partition of `points`
    _vor: tuple = field(default=None, repr=False)    # unclipped ridges, for geometries()
    _geoms: list = field(default=None, repr=False)

    def geometries(self):
        """shapely geometry of every cell (Polygon / MultiPolygon / empty), built on first use:
        the unclipped Voronoi polygon (hull of its ridge ends) intersected with the region."""
        if self._geoms is None:
            geoms = np.array([shapely.Polygon()] * self.n, dtype=object)
            if self._vor is not None and self.region is not None:
                ra, rb, P, r, m, gen, centre = self._vor
                vo = np.concatenate([ra, rb, ra, rb])
                vc = np.concatenate([P, P, P + r, P + r])
                keep = vo < m
                vo, vc = vo[keep], vc[keep]
                order = np.argsort(vo, kind="stable")
                own = gen[vo[order]]
                if len(own):
                    ids, idx = np.unique(own, return_inverse=True)
                    hulls = shapely.convex_hull(shapely.multipoints(vc[order] + centre, indices=idx))
                    geoms[ids] = shapely.intersection(hulls, self.region.polygon)
                elif len(gen) == 1:                      # one generator: the whole region
                    geoms[gen[0]] = self.region.polygon
            elif self.n == 1 and self.region is not None and len(self.segments):
                geoms[0] = self.region.polygon            # the whole region as one cell
            self._geoms = list(geoms)
        return self._geoms


# edges, owner and neighbours passed as None are derived from segments, left, right when first read
Cells.edges = _Derived("edges", _edges_and_owner)
Cells.owner = _Derived("owner", _owner)
Cells.neighbours = _Derived("neighbours", _neighbours)


def _empty(n, pts, region):
    z4 = np.zeros((0, 4))
    zi = np.zeros(0, dtype=int)
    return Cells(n, z4, zi, np.zeros((0, 2), dtype=int), pts, z4, zi, zi, region, zi, None)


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


def _split(ids, params, count):
    """Pieces of `count` parametrised segments split at (ids, params); returns piece id, t0, t1."""
    all_ids = np.concatenate([np.arange(count), np.arange(count), ids])
    all_t = np.concatenate([np.zeros(count), np.ones(count), params])
    order = np.lexsort((all_t, all_ids))
    all_ids, all_t = all_ids[order], all_t[order]
    same = all_ids[:-1] == all_ids[1:]
    return all_ids[:-1][same], all_t[:-1][same], all_t[1:][same]


def _distinct(pts):
    """Indices of the first occurrence of every distinct point, ascending."""
    if len(pts) == 1:
        return np.zeros(1, dtype=int)
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    sp = pts[order]
    dup = np.zeros(len(pts), dtype=bool)
    dup[1:] = (sp[1:, 0] == sp[:-1, 0]) & (sp[1:, 1] == sp[:-1, 1])
    if not dup.any():
        return np.arange(len(pts))
    return np.sort(order[~dup])


VORONOI_MAX = 600       # below this many generators qhull's own Voronoi output is faster
# scipy's default for 2-d is "Qbb Qc Qz Q12"; Qbb (rescaling the lifted coordinate) costs a fifth of
# the time and is not needed: the points are centred and scaled by _frame, the ghosts at 3x the scene
QHULL_DELAUNAY = "Qc Qz Q12"


def _ridges(local, m):
    if len(local) <= VORONOI_MAX:
        return _ridges_voronoi(local, m)
    return _ridges_delaunay(local, m)


def _orient(ra, rb, P, r, local):
    d_ab = local[ra] - local[rb]
    flip = (r[:, 0] * d_ab[:, 1] - r[:, 1] * d_ab[:, 0]) < 0
    return np.where(flip, rb, ra), np.where(flip, ra, rb), P, r


def _ridges_voronoi(local, m):
    vor = Voronoi(local)
    rp = vor.ridge_points
    rv = np.asarray(vor.ridge_vertices)
    sel = ((rp[:, 0] < m) | (rp[:, 1] < m)) & (rv.min(axis=1) >= 0)
    rp, rv = rp[sel], rv[sel]
    used = np.zeros(len(local), dtype=bool)
    used[vor.ridge_points.ravel()] = True
    P = vor.vertices[rv[:, 0]]
    r = vor.vertices[rv[:, 1]] - P
    return _orient(rp[:, 0], rp[:, 1], P, r, local) + (used,)


def _ridges_delaunay(local, m):
    """Delaunay of `local`; oriented Voronoi ridges touching the first m points.

    Returns (ra, rb, P, r, used): ridge from P to P + r with point ra on its left and rb on its
    right (ra < m or rb < m); `used` marks the points qhull kept."""
    tri = Delaunay(local, qhull_options=QHULL_DELAUNAY)
    return ridges_of_triangles(local, m, tri.simplices, tri.neighbors, _circumcentres(local, tri.simplices))


def ridges_of_triangles(local, m, simp, nbr, dual):
    """Oriented ridges touching the first m points of a triangulation: triangles `simp`, their
    neighbours `nbr` (-1: none) and each triangle's dual vertex `dual` (circumcentre, or power
    vertex for weighted points). Returns (ra, rb, P, r, used) as _ridges_delaunay does."""
    used = np.zeros(len(local), dtype=bool)
    used[simp.ravel()] = True
    t_idx = np.tile(np.arange(len(simp)), 3)
    nb = nbr.T.ravel()
    a = simp[:, [1, 2, 0]].T.ravel()
    b = simp[:, [2, 0, 1]].T.ravel()
    sel = (nb > t_idx) & ((a < m) | (b < m))
    ra, rb, v0, v1 = a[sel], b[sel], t_idx[sel], nb[sel]
    P = dual[v0]
    return _orient(ra, rb, P, dual[v1] - P, local) + (used,)


def _finish(n, pts, region, gen, centre, segments, left, right, vor, used):
    segments = segments + np.concatenate([centre, centre])
    left = gen[left]
    right = np.where(right >= 0, gen[np.maximum(right, 0)], -1)
    return Cells(n, None, None, None, pts, segments, left, right, region, gen[used[:len(gen)]],
                 vor + (gen, centre))


def voronoi_cells(points, region) -> Cells:
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or (pts.size and pts.shape[1] != 2):
        pts = pts.reshape(-1, 2)
    n = len(pts)
    if n and not np.all(np.isfinite(pts)):
        raise ValueError("voronoi_cells: points must be finite")
    if n == 0:
        return _empty(0, pts, region)
    gen = _distinct(pts)                          # agent ids that own a cell
    g = pts[gen]
    return _clipped(n, pts, region, gen, g)


def _frame(region, lo, hi):
    """Local frame: centre, scale, ghost points (whose cells never reach Q) and Q's boundary."""
    centre = 0.5 * (np.asarray(lo, dtype=float) + hi)
    scale = max(float(np.hypot(*(np.asarray(hi) - lo))), 1e-300)
    R = 3.0 * scale
    ghosts = np.array([[R, 0.0], [0.0, R], [-R, 0.0], [0.0, -R]])
    Q = region.segments[:, :2] - centre
    s = region.segments[:, 2:] - region.segments[:, :2]
    return centre, scale, ghosts, Q, s


def _region_frame(region):
    fr = getattr(region, "_cells_frame", None)
    if fr is None:
        xmin, ymin, xmax, ymax = region.bounds
        fr = _frame(region, (xmin, ymin), (xmax, ymax))
        region._cells_frame = fr
    return fr


def frame_for(region, g):
    """The local frame of generators g in `region` (the region's cached one when g lies in its box)."""
    xmin, ymin, xmax, ymax = region.bounds
    gx0, gy0 = g.min(axis=0)
    gx1, gy1 = g.max(axis=0)
    if gx0 >= xmin and gy0 >= ymin and gx1 <= xmax and gy1 <= ymax:
        return _region_frame(region)                    # the common case, cached
    lo = np.minimum((gx0, gy0), (xmin, ymin))
    hi = np.maximum((gx1, gy1), (xmax, ymax))
    return _frame(region, lo, hi)


def _clipped(n, pts, region, gen, g):
    m = len(g)
    centre, scale, ghosts, Q, s = frame_for(region, g)
    local = np.concatenate([g - centre, ghosts])
    ra, rb, P, r, used = _ridges(local, m)
    real = (ra < m) & (rb < m)
    # generators closer than MERGE * scale (always Delaunay neighbours) make qhull's bisectors
    # unreliable: the higher index is dropped (empty cell) and the diagram recomputed
    dab = local[ra[real]] - local[rb[real]]
    close = np.einsum("ij,ij->i", dab, dab) < (MERGE * scale) ** 2
    if close.any():
        drop = np.zeros(m, dtype=bool)
        drop[np.maximum(ra[real][close], rb[real][close])] = True
        keep = ~drop
        return _clipped(n, pts, region, gen[keep], g[keep])
    vor = (ra, rb, P, r, m)
    alive = np.flatnonzero(used[:m])

    def nearest(midb):
        if len(alive) * len(midb) <= 2000:
            d2 = ((midb[:, None, :] - local[alive][None]) ** 2).sum(-1)
            return alive[np.argmin(d2, axis=1)]
        return alive[cKDTree(local[alive]).query(midb)[1]]

    segments, left, right = clip_ridges(region, centre, scale, Q, s, ra[real], rb[real], P[real],
                                        r[real], nearest)
    return _finish(n, pts, region, gen, centre, segments, left, right, vor, used)


def clip_ridges(region, centre, scale, Q, s, ra, rb, P, r, owner, extra=None):
    """Ridges P + t r (t in [0, 1], `ra` on the left, `rb` on the right) clipped to the region, and
    the region's boundary split where they cross it (and at `extra` = (segment index, u) crossings
    of other curves), each boundary piece going to `owner(probe points (k, 2), local frame)`.
    Returns (segments (S, 4) in the local frame, left, right)."""
    # intersections ridge x region boundary
    S, B = len(P), len(Q)
    denom = r[:, None, 0] * s[None, :, 1] - r[:, None, 1] * s[None, :, 0]
    w = Q[None, :, :] - P[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * s[None, :, 1] - w[..., 1] * s[None, :, 0]) / denom
        u = (w[..., 0] * r[:, None, 1] - w[..., 1] * r[:, None, 0]) / denom
    lo_, hi_ = -_EPS, 1 + _EPS
    hit = (t >= lo_) & (t <= hi_) & (u >= lo_) & (u <= hi_)      # NaN/inf (parallel) fail
    hs, hb = np.nonzero(hit)
    ht, hu = np.clip(t[hs, hb], 0, 1), np.clip(u[hs, hb], 0, 1)

    tol = _EPS * scale
    # ridge pieces inside Q
    pid, t0, t1 = _split(hs, ht, S)
    rlen = np.hypot(r[:, 0], r[:, 1])
    keep = (t1 - t0) * rlen[pid] > tol
    pid, t0, t1 = pid[keep], t0[keep], t1[keep]
    rp, Pp = r[pid], P[pid]
    mid = Pp + (0.5 * (t0 + t1))[:, None] * rp + centre
    inside = region.contains_strict(mid)
    pid, t0, t1, rp, Pp = pid[inside], t0[inside], t1[inside], rp[inside], Pp[inside]
    seg_r = np.concatenate([Pp + t0[:, None] * rp, Pp + t1[:, None] * rp], axis=1)

    # region boundary pieces, each owned by the generator nearest to its midpoint
    if extra is not None:
        hb, hu = np.concatenate([hb, extra[0]]), np.concatenate([hu, extra[1]])
    bid, u0, u1 = _split(hb, hu, B)
    slen = np.hypot(s[:, 0], s[:, 1])
    keep = (u1 - u0) * slen[bid] > tol
    bid, u0, u1 = bid[keep], u0[keep], u1[keep]
    sb_, Qb = s[bid], Q[bid]
    seg_b = np.concatenate([Qb + u0[:, None] * sb_, Qb + u1[:, None] * sb_], axis=1)
    # probe just inside Q off the piece's midpoint: a piece lying on a ridge (a ridge collinear
    # with a boundary edge) then goes to the generator on the region's side
    inward = np.stack([-sb_[:, 1], sb_[:, 0]], axis=1) / slen[bid][:, None]
    midb = Qb + (0.5 * (u0 + u1))[:, None] * sb_ + (1e-9 * scale) * inward
    own_b = owner(midb)

    segments = np.concatenate([seg_r, seg_b])
    left = np.concatenate([ra[pid], own_b])
    right = np.concatenate([rb[pid], np.full(len(own_b), -1)])
    return segments, left, right
