"""Power diagrams (Laguerre cells) clipped to a region, as oriented boundary segments.

The power cell of p_i with weight w_i is {q : |q - p_i|^2 - w_i <= |q - p_j|^2 - w_j for all j}: an
intersection of half-planes (the radical axes), so a convex polygon, possibly empty, possibly not
containing p_i. Equal weights give the Voronoi cells. With w_i = r_i^2 (sensing radii) this is the
partition of Pimenta, Kumar, Mesquita and Pereira (2008).

Method: the regular triangulation is the lower convex hull of the lifted points (x, y, |p|^2 - w)
(qhull); every edge between two lower facets is a power ridge between their two power vertices (the
point of equal power distance to a facet's three generators). Four far ghost points with the lowest
weight bound every real cell; the ridges are clipped to the region and the region's boundary split and
assigned to the generator of least power distance exactly as for Voronoi cells (geometry.cells), so
convex, non-convex and holed regions are all one case. Generators off the lower hull have empty cells.
"""

from __future__ import annotations

import numpy as np
import shapely
from scipy.spatial import ConvexHull, cKDTree

from .cells import MERGE, Cells, _empty, clip_ridges, frame_for, ridges_of_triangles

__all__ = ["power_cells", "power_vertices"]


def power_vertices(p, w, simp):
    """(T, 2) points of equal power distance to the three generators of every triangle. With equal
    weights these are the circumcentres, computed by the same operations."""
    a = p[simp[:, 0]]
    b = p[simp[:, 1]] - a
    c = p[simp[:, 2]] - a
    d = 2.0 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
    bb = np.einsum("ij,ij->i", b, b) - (w[simp[:, 1]] - w[simp[:, 0]])
    cc = np.einsum("ij,ij->i", c, c) - (w[simp[:, 2]] - w[simp[:, 0]])
    ux = (c[:, 1] * bb - b[:, 1] * cc) / d
    uy = (b[:, 0] * cc - c[:, 0] * bb) / d
    return a + np.stack([ux, uy], axis=1)


def _regular_ridges(local, w, m):
    """Oriented power ridges touching the first m points, from the lower hull of the lifted points.
    Returns (ra, rb, P, r, used) as geometry.cells' ridge functions do."""
    lifted = np.column_stack([local, np.einsum("ij,ij->i", local, local) - w])
    hull = ConvexHull(lifted, qhull_options="Qt")
    lower = hull.equations[:, 2] < 0
    simp, nbr = hull.simplices[lower], hull.neighbors[lower]
    index = np.full(len(hull.simplices), -1)
    index[lower] = np.arange(lower.sum())
    nbr = index[nbr]                                   # -1: an upper facet (the outer hull)
    return ridges_of_triangles(local, m, simp, nbr, power_vertices(local, w, simp))

def _distinct_weighted(pts, w):
    """Indices of the points that can own a cell: of coincident points the one of largest weight
    (ties: the lowest index), ascending."""
    order = np.lexsort((np.arange(len(pts)), -w, pts[:, 1], pts[:, 0]))
    sp = pts[order]
    dup = np.zeros(len(pts), dtype=bool)
    dup[1:] = (sp[1:, 0] == sp[:-1, 0]) & (sp[1:, 1] == sp[:-1, 1])
    return np.sort(order[~dup])


def power_cells(points, weights, region) -> Cells:
    """Power cells of `points` (n, 2) with `weights` (n,) clipped to `region`: Cells whose segments
    bound V_i ∩ Q (empty cells have none)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    w = np.broadcast_to(np.asarray(weights, dtype=float), (n,)).copy()
    if n and not (np.all(np.isfinite(pts)) and np.all(np.isfinite(w))):
        raise ValueError("power_cells: points and weights must be finite")
    if n == 0:
        return _empty(0, pts, region)
    gen = _distinct_weighted(pts, w)
    return _power(n, pts, w, region, gen)


def _power(n, pts, w, region, gen):
    g, wg = pts[gen], w[gen]
    m = len(g)
    centre, scale, ghosts, Q, s = frame_for(region, g)
    w0 = wg.min()
    # ghosts carry the least weight: their cells lie inside their Voronoi cells, which never reach Q
    local = np.concatenate([g - centre, ghosts])
    wl = np.concatenate([wg - w0, np.zeros(len(ghosts))])
    if m == 1:
        return _single(n, pts, region, gen)
    ra, rb, P, r, used = _regular_ridges(local, wl, m)
    real = (ra < m) & (rb < m)
    dab = local[ra[real]] - local[rb[real]]
    close = np.einsum("ij,ij->i", dab, dab) < (MERGE * scale) ** 2
    if close.any():
        # nearly coincident generators: the one of smaller weight (ties: higher index) is dropped
        i, j = ra[real][close], rb[real][close]
        lose = np.where((wl[i] < wl[j]) | ((wl[i] == wl[j]) & (i > j)), i, j)
        keep = np.ones(m, dtype=bool)
        keep[lose] = False
        return _power(n, pts, w, region, gen[keep])
    alive = np.flatnonzero(used[:m])
    top = wl[alive].max()
    lifted_alive = np.column_stack([local[alive], np.sqrt(top - wl[alive])])

    def least_power(midb):
        if len(alive) * len(midb) <= 2000:
            d = ((midb[:, None, :] - local[alive][None]) ** 2).sum(-1) - wl[alive][None]
            return alive[np.argmin(d, axis=1)]
        q = np.column_stack([midb, np.zeros(len(midb))])
        return alive[cKDTree(lifted_alive).query(q)[1]]

    segments, left, right = clip_ridges(region, centre, scale, Q, s, ra[real], rb[real], P[real],
                                        r[real], least_power)
    segments = segments + np.concatenate([centre, centre])
    left = gen[left]
    right = np.where(right >= 0, gen[np.maximum(right, 0)], -1)
    cells = Cells(n, None, None, None, pts, segments, left, right, region, None,
                  (ra, rb, P, r, m) + (gen, centre))
    return cells


def _single(n, pts, region, gen):
    """One generator: the whole region is its cell."""
    seg = region.segments.copy()
    left = np.full(len(seg), gen[0])
    cells = Cells(n, None, None, None, pts, seg, left, np.full(len(seg), -1), region, None, None)
    cells._geoms = [region.polygon if i == gen[0] else shapely.Polygon() for i in range(n)]
    return cells
