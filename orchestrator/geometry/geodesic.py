"""Geodesic distances inside a polygonal region, and integrals over geodesic Voronoi cells.

The geodesic distance d_geo(p, q) is the length of the shortest path from p to q that stays inside
the region Q; the geodesic Voronoi cell G_i of p_i holds the points geodesically nearest to p_i.

- Distances. In a polygonal domain the shortest path between two points is a polyline that bends only
  at reflex vertices of the region (exterior corners with an interior angle above pi, and the corners of
  holes). So d_geo(p, q) = |p - q| if the segment is inside Q, otherwise
  min_r [d_geo(p, r) + |r - q|] over reflex vertices r that see q, with d_geo between reflex vertices
  from the visibility graph (Floyd-Warshall, once per region). These distances are exact; no grid
  metric error (an 8-neighbour grid Dijkstra is off by up to 8 %, a 16-neighbour one by up to 2.7 %).
  Visibility: segments from an agent or a reflex vertex to an interior sample point are tested for a
  proper crossing with every boundary edge (numpy); segments between boundary points (agent-to-reflex,
  reflex-to-reflex) with shapely `covers`, which also catches a chord across a hole.
- Exact geodesic cells (segments and hyperbola arcs, closed forms and Gauss-Legendre at the rounding
  level) are geometry.geodesic_cells', from this field's reflex vertices and visibility graph; the
  geodesic controller uses them by default. The grid below is the independent reference, the method
  of `nonconvex.cells: grid` and of agents outside Q.
- Integration over the geodesic cells on the grid: squares of side `resolution` covering Q, each clipped to Q
  exactly (shapely); the weight is the clipped area, the node its centroid. Error: O(resolution^2) for
  smooth phi inside cells plus the cell boundaries crossing squares (measured in
  tests/test_geodesic_field.py against closed forms).
  Exact shortcut (`star_shaped_cells`): when every clipped Euclidean cell is star-shaped from its agent
  (all of it in line of sight), the geodesic cells are the Euclidean cells, so mass, target (= centroid)
  and H_geo (= H) are the exact Euclidean figures; the grid is needed only while some cell is not.
  Otherwise the grid carries only the geodesic-minus-Euclidean difference (see `GeodesicField.evaluate`),
  which vanishes at every node its Euclidean-nearest agent sees: only the other nodes (the shadows
  behind reflex corners, found among the nodes of cells not seen whole) are evaluated, from every
  agent in one pass.
  Measured (square with a central hole, 5 agents, H_geo = 2.222379): resolution 0.2 / 0.1 / 0.05 /
  0.025 give errors 1.4e-4 / 1.1e-5 / 5.8e-6 / 9e-7 with the exact correction (plain grid: 1.5e-3 /
  3.8e-4 / 9.7e-5 / 2.4e-5) in 4 / 14 / 64 / 247 ms.
- A point p outside Q is given d_geo = |p - p'| + d_geo(p', q), p' its nearest point in Q.
"""

from __future__ import annotations

import weakref

import numpy as np
import shapely
from shapely.ops import nearest_points


__all__ = ["GeodesicField", "field_for", "star_shaped_cells", "star_shaped_mask", "star_shaped_edges"]


CROSSING_TEST_PAIRS = 200_000     # (segment, boundary edge) pairs above which segments_inside asks shapely


def _orient2(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


class GeodesicField:
    """Exact geodesic distances inside a polygonal region and an area-weighted quadrature of it."""

    def __init__(self, region, resolution: float = 0.1):
        if not resolution > 0:
            raise ValueError(f"resolution must be positive, got {resolution!r}")
        self.region = region
        self.resolution = float(resolution)
        self.poly = region.polygon              # oriented (exterior CCW, holes CW) and prepared
        self.edges = region.segments
        reflex = []
        for ring in [self.poly.exterior, *self.poly.interiors]:
            c = np.asarray(ring.coords, float)[:-1]
            e_in = c - np.roll(c, 1, axis=0)
            e_out = np.roll(c, -1, axis=0) - c
            turn = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
            reflex.append(c[turn < -1e-12])          # Q's interior on the left: right turns are reflex
        self.reflex = np.vstack(reflex)
        self._build_quadrature()
        self._build_visibility()

    # -- construction ---------------------------------------------------------------------------
    def _build_quadrature(self):
        h = self.resolution
        x0, y0, x1, y1 = self.poly.bounds
        nx, ny = int(np.ceil((x1 - x0) / h)), int(np.ceil((y1 - y0) / h))
        gx, gy = np.meshgrid(x0 + h * np.arange(nx), y0 + h * np.arange(ny), indexing="xy")
        boxes = shapely.box(gx.ravel(), gy.ravel(), gx.ravel() + h, gy.ravel() + h)
        inside = shapely.contains_properly(self.poly, boxes)
        pieces = boxes.copy()
        edge = ~inside
        pieces[edge] = shapely.intersection(boxes[edge], self.poly)
        area = shapely.area(pieces)
        keep = area > 1e-12 * h * h
        pieces, area = pieces[keep], area[keep]
        cent = shapely.centroid(pieces)
        bad = ~shapely.intersects(self.poly, cent)
        if bad.any():
            cent[bad] = shapely.point_on_surface(pieces[bad])
        self.nodes = shapely.get_coordinates(cent)
        self.weights = area

    def _build_visibility(self):
        k = len(self.reflex)
        self.vis_node_reflex = np.zeros((len(self.nodes), k), dtype=bool)
        for j in range(k):
            self.vis_node_reflex[:, j] = self.visible(self.reflex[j], self.nodes)
        D = np.full((k, k), np.inf)
        np.fill_diagonal(D, 0.0)
        for a in range(k):
            for b in range(a + 1, k):
                seg = shapely.LineString([self.reflex[a], self.reflex[b]])
                if self.poly.covers(seg):
                    D[a, b] = D[b, a] = float(np.linalg.norm(self.reflex[a] - self.reflex[b]))
        for m in range(k):                                   # Floyd-Warshall (k is small)
            D = np.minimum(D, D[:, m, None] + D[None, m, :])
        self.reflex_dist = D

    # -- queries --------------------------------------------------------------------------------
    def visible(self, p, targets):
        """(m,) bool: the segment p -> target properly crosses no boundary edge (target interior)."""
        t = np.asarray(targets, float)
        e = self.edges
        ax, ay, bx, by = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
        px, py = float(p[0]), float(p[1])
        tx, ty = t[:, 0, None], t[:, 1, None]
        o1 = _orient2(px, py, tx, ty, ax, ay)
        o2 = _orient2(px, py, tx, ty, bx, by)
        o3 = _orient2(ax, ay, bx, by, px, py)
        o4 = _orient2(ax, ay, bx, by, tx, ty)
        cross = (o1 * o2 < 0) & (o3 * o4 < 0)
        return ~cross.any(axis=1)

    def project(self, p):
        """The nearest point of Q to p and the distance to it (p itself and 0 inside Q)."""
        q, off = self.project_all(np.asarray(p, float)[None])
        return q[0], float(off[0])

    def project_all(self, points):
        """project() of every row of points (k, 2): (k, 2), (k,)."""
        points = np.asarray(points, float).reshape(-1, 2)
        q, off = points.copy(), np.zeros(len(points))
        outside = ~shapely.intersects_xy(self.poly, points[:, 0], points[:, 1])    # a point Q covers
        for j in np.flatnonzero(outside):
            q[j] = np.asarray(nearest_points(self.poly, shapely.Point(points[j]))[0].coords[0])
            off[j] = float(np.linalg.norm(points[j] - q[j]))
        return q, off

    def distances(self, p, targets=None, nodes=None):
        """Geodesic distance from p to every node (or to `targets`, interior points, or to the nodes
        with indices `nodes`) and the first waypoint of each shortest path (the target itself when it
        is in sight): (m,), (m, 2)."""
        if targets is None:
            x = self.nodes if nodes is None else self.nodes[nodes]
            vis_xr = self.vis_node_reflex if nodes is None else self.vis_node_reflex[nodes]
        else:
            x = np.asarray(targets, float)
            vis_xr = np.stack([self.visible(r, x) for r in self.reflex], axis=1) if len(self.reflex) \
                else np.zeros((len(x), 0), bool)
        p0, off = self.project(p)
        direct = self.visible(p0, x)
        d = np.linalg.norm(x - p0, axis=1)
        hop = x.copy()
        k = len(self.reflex)
        if k and not direct.all():
            rest = ~direct
            lines = shapely.linestrings(np.stack([np.broadcast_to(p0, (k, 2)), self.reflex], axis=1))
            sees = shapely.covers(self.poly, lines)
            d0 = np.where(sees, np.linalg.norm(self.reflex - p0, axis=1), np.inf)
            via = d0[:, None] + self.reflex_dist                    # (first reflex l, reflex j)
            first = np.argmin(via, axis=0)
            d_pr = via[first, np.arange(k)]
            xr = x[rest]
            tail = np.linalg.norm(xr[:, None, :] - self.reflex[None], axis=2)
            tot = np.where(vis_xr[rest], d_pr[None, :] + tail, np.inf)
            j = np.argmin(tot, axis=1)
            d[rest] = tot[np.arange(len(xr)), j]
            hop[rest] = self.reflex[first[j]]
        elif not direct.all():
            d[~direct] = np.inf
        return d + off, hop

    def _distances_inside(self, P, nodes):
        """`distances` from every point of P (n, 2), all inside Q, to the nodes with indices `nodes`,
        in one pass: (n, m), (n, m, 2)."""
        x = self.nodes[nodes]
        e = self.edges
        ax, ay, bx, by = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
        px, py = P[:, 0, None, None], P[:, 1, None, None]
        tx, ty = x[None, :, 0, None], x[None, :, 1, None]
        o1 = _orient2(px, py, tx, ty, ax, ay)
        o2 = _orient2(px, py, tx, ty, bx, by)
        o3 = _orient2(ax, ay, bx, by, px, py)
        o4 = _orient2(ax, ay, bx, by, tx, ty)
        direct = ~((o1 * o2 < 0) & (o3 * o4 < 0)).any(axis=2)                  # (n, m)
        d = np.linalg.norm(x[None] - P[:, None], axis=2)
        hop = np.broadcast_to(x, (len(P),) + x.shape).copy()
        k = len(self.reflex)
        rest = ~direct
        if k and rest.any():
            lines = shapely.linestrings(np.stack([np.repeat(P, k, axis=0), np.tile(self.reflex, (len(P), 1))],
                                                 axis=1))
            sees = shapely.covers(self.poly, lines).reshape(len(P), k)
            d0 = np.where(sees, np.linalg.norm(self.reflex[None] - P[:, None], axis=2), np.inf)   # (n, k)
            via = d0[:, :, None] + self.reflex_dist[None]                   # (n, first reflex l, reflex j)
            first = np.argmin(via, axis=1)                                  # (n, k)
            d_pr = np.take_along_axis(via, first[:, None, :], axis=1)[:, 0]
            tail = np.linalg.norm(x[:, None, :] - self.reflex[None], axis=2)          # (m, k)
            vis = self.vis_node_reflex[nodes]
            a_, j_ = np.nonzero(rest)
            tot = np.where(vis[j_], d_pr[a_] + tail[j_], np.inf)
            best = np.argmin(tot, axis=1)
            d[a_, j_] = tot[np.arange(len(a_)), best]
            hop[a_, j_] = self.reflex[first[a_, best]]
        elif rest.any():
            d[rest] = np.inf
        return d, hop

    def seen_from(self, sources, targets):
        """(m,) bool: the segment sources[k] -> targets[k] properly crosses no boundary edge (the
        test of `visible`, one source per target)."""
        s, t = np.asarray(sources, float), np.asarray(targets, float)
        e = self.edges
        ax, ay, bx, by = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
        px, py, tx, ty = s[:, 0, None], s[:, 1, None], t[:, 0, None], t[:, 1, None]
        o1 = _orient2(px, py, tx, ty, ax, ay)
        o2 = _orient2(px, py, tx, ty, bx, by)
        o3 = _orient2(ax, ay, bx, by, px, py)
        o4 = _orient2(ax, ay, bx, by, tx, ty)
        return ~((o1 * o2 < 0) & (o3 * o4 < 0)).any(axis=1)

    def evaluate(self, points, phi_nodes, exact=None, star=None):
        """Geodesic cells of `points`: labels (N,), mass (n,), H_geo and g (n, 2) = (1/M_i) ∫_{G_i}
        d_geo u_i phi (the mean log map; NaN rows for empty cells).

        With `exact` (the OuterStep of the same points: exact Euclidean cells) the grid only carries
        the difference between the geodesic and the Euclidean figures, which vanishes at every node
        whose Euclidean-nearest agent sees it: H_geo = H + 1/2 ∫ (d_geo,min^2 - d_min^2) phi and the
        same for mass and first moment. The grid error is then confined to the shadow regions behind
        reflex corners instead of every cell boundary. `star` ((n,) bool, `star_shaped_mask` of the
        same cells) spares the line-of-sight test of the nodes in cells seen whole from their agent; their
        labels are then -1 (not evaluated)."""
        P = np.asarray(points, float)
        if exact is not None and len(P) and shapely.intersects_xy(self.poly, P[:, 0], P[:, 1]).all():
            return self._evaluate_shadows(P, phi_nodes, exact, star)
        n, N = len(P), len(self.nodes)
        dist = np.empty((n, N))
        hops = np.empty((n, N, 2))
        for i in range(n):
            dist[i], hops[i] = self.distances(P[i])
        cols = np.arange(N)
        labels = np.argmin(dist, axis=0)
        dmin = dist[labels, cols]
        wphi = self.weights * phi_nodes
        finite = np.isfinite(dmin)
        wphi_f = np.where(finite, wphi, 0.0)
        hop = hops[labels, cols]
        u = hop - P[labels]
        norm = np.linalg.norm(u, axis=1)
        v = np.where(norm[:, None] > 0, u * (np.where(finite, dmin, 0.0)
                                             / np.maximum(norm, 1e-300))[:, None], 0.0)
        mass = np.bincount(labels, wphi_f, minlength=n)
        H = 0.5 * float(np.sum(wphi_f * np.where(finite, dmin, 0.0) ** 2))
        first = np.stack([np.bincount(labels, wphi_f * v[:, 0], minlength=n),
                          np.bincount(labels, wphi_f * v[:, 1], minlength=n)], 1)
        if exact is not None:
            diff = self.nodes[:, None, :] - P[None]
            eu = np.einsum("kij,kij->ki", diff, diff)
            elab = np.argmin(eu, axis=1)
            e2 = eu[cols, elab]
            e_mass = np.bincount(elab, wphi, minlength=n)
            e_first = np.stack([np.bincount(elab, wphi * diff[cols, elab, 0], minlength=n),
                                np.bincount(elab, wphi * diff[cols, elab, 1], minlength=n)], 1)
            M_x = np.asarray(exact.mass, float)
            C_x = np.nan_to_num(np.asarray(exact.centroid, float))
            first = (M_x[:, None] * (C_x - P)) + (first - e_first)
            mass = M_x + (mass - e_mass)
            H = float(exact.H) + H - 0.5 * float(np.sum(wphi * e2))
        with np.errstate(invalid="ignore", divide="ignore"):
            g = first / mass[:, None]
        g[mass <= 1e-300] = np.nan
        return labels, mass, H, g

    def _evaluate_shadows(self, P, phi_nodes, exact, star=None):
        """`evaluate` with the exact Euclidean figures, agents inside Q: a node seen by its
        Euclidean-nearest agent p_i has d_geo(q, p_i) = |q - p_i| <= d_geo(q, p_j), so it adds the same
        to the geodesic and the Euclidean sums; only the other nodes (the shadows) are evaluated."""
        n, N = len(P), len(self.nodes)
        near = np.arange(N)                 # nodes that may lie in a cell not seen whole
        if star is not None:
            star = np.asarray(star, bool)
            if star.all():
                near = near[:0]
            else:
                e, own = exact.cells.edges, exact.cells.owner
                box = np.array([[e[own == i][:, [0, 2]].min(), e[own == i][:, [1, 3]].min(),
                                 e[own == i][:, [0, 2]].max(), e[own == i][:, [1, 3]].max()]
                                for i in np.flatnonzero(~star) if np.any(own == i)]).reshape(-1, 4)
                lo_x, lo_y, hi_x, hi_y = box.T
                x, y = self.nodes[:, 0, None], self.nodes[:, 1, None]
                near = np.flatnonzero(((x >= lo_x) & (x <= hi_x) & (y >= lo_y) & (y <= hi_y)).any(1))
        diff = self.nodes[near][:, None, :] - P[None]
        eu = np.einsum("kij,kij->ki", diff, diff)
        elab = np.argmin(eu, axis=1)
        labels = np.full(N, -1)
        labels[near] = elab
        wphi = self.weights * phi_nodes
        M_x = np.asarray(exact.mass, float)
        C_x = np.nan_to_num(np.asarray(exact.centroid, float))
        mass, first, H = M_x.copy(), M_x[:, None] * (C_x - P), float(exact.H)
        test = np.arange(len(near)) if star is None else np.flatnonzero(~star[elab])
        Sl = test[~self.seen_from(P[elab[test]], self.nodes[near[test]])]     # positions in `near`
        S = near[Sl]
        if len(S):
            dist, hops = self._distances_inside(P, S)
            rows = np.arange(len(S))
            glab = np.argmin(dist, axis=0)
            dmin = dist[glab, rows]
            finite = np.isfinite(dmin)
            dmin = np.where(finite, dmin, 0.0)
            w_s = wphi[S]
            w_f = np.where(finite, w_s, 0.0)
            u = hops[glab, rows] - P[glab]
            norm = np.linalg.norm(u, axis=1)
            v = np.where(norm[:, None] > 0, u * (dmin / np.maximum(norm, 1e-300))[:, None], 0.0)
            e_lab = elab[Sl]
            e_d = diff[Sl, e_lab]
            mass = mass + (np.bincount(glab, w_f, minlength=n) - np.bincount(e_lab, w_s, minlength=n))
            first = first + np.stack(
                [np.bincount(glab, w_f * v[:, c], minlength=n) - np.bincount(e_lab, w_s * e_d[:, c],
                                                                               minlength=n)
                 for c in range(2)], 1)
            H = H + 0.5 * float(np.sum(w_f * dmin ** 2)) - 0.5 * float(np.sum(w_s * eu[Sl, e_lab]))
            labels[S] = glab
        with np.errstate(invalid="ignore", divide="ignore"):
            g = first / mass[:, None]
        g[mass <= 1e-300] = np.nan
        return labels, mass, H, g

    def segments_inside(self, a, bs):
        """(m,) bool: every segment a -> bs[k] lies in Q (boundary included); `segment_inside` for
        many end points in one call. The clear cases are decided by orientation tests against the
        boundary edges (both ends in Q and no edge crossed, or an edge crossed in the interior of both),
        with a margin far above their rounding error; a segment touching the boundary within that
        margin (through a vertex, along an edge) is decided by shapely's `covers`, as are all of them
        for a boundary of many edges."""
        bs = np.asarray(bs, float).reshape(-1, 2)
        a = np.ascontiguousarray(np.broadcast_to(np.asarray(a, float), bs.shape))
        ends = shapely.intersects_xy(self.poly, a[:, 0], a[:, 1]) & \
            shapely.intersects_xy(self.poly, bs[:, 0], bs[:, 1])
        same = np.all(a == bs, axis=1)
        e = self.edges
        if len(e) * len(bs) > CROSSING_TEST_PAIRS:
            return self._covers(a, bs, same)
        ax, ay, bx, by = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
        px, py, qx, qy = a[:, 0, None], a[:, 1, None], bs[:, 0, None], bs[:, 1, None]
        o = (_orient2(px, py, qx, qy, ax, ay), _orient2(px, py, qx, qy, bx, by),
             _orient2(ax, ay, bx, by, px, py), _orient2(ax, ay, bx, by, qx, qy))
        extent = max(float(np.abs(e).max()), float(np.abs(a).max()), float(np.abs(bs).max()), 1e-300)
        tol = 1e-12 * (2.0 * extent) ** 2                  # rounding of an orientation: ~1e-16 of this
        near = (np.abs(o[0]) <= tol) | (np.abs(o[1]) <= tol) | (np.abs(o[2]) <= tol) | (np.abs(o[3]) <= tol)
        crosses = ((o[0] * o[1] < 0) & (o[2] * o[3] < 0) & ~near).any(axis=1)
        out = ends & ~crosses
        unsure = np.flatnonzero(out & near.any(axis=1) & ~same)
        if len(unsure):
            out[unsure] = self._covers(a[unsure], bs[unsure], same[unsure])
        return out

    def _covers(self, a, bs, same):
        geoms = shapely.linestrings(np.stack([a, bs], axis=1))
        if same.any():
            geoms[same] = shapely.points(bs[same])
        return shapely.covers(self.poly, geoms)

    def segment_inside(self, a, b):
        """The segment a -> b lies in Q (boundary included)."""
        return bool(self.poly.covers(shapely.LineString([a, b]))) if np.any(a != b) else \
            bool(self.poly.covers(shapely.Point(a)))


def star_shaped_cells(points, geoms, poly):
    """True when every Euclidean cell V_i (clipped to Q) is seen whole from its generator p_i: every
    fan triangle (p_i, a, b) over V_i's boundary edges lies in Q. Then the geodesic cells equal the
    Euclidean ones (for q in V_i: d_geo(q, p_i) = |q - p_i| <= |q - p_j| <= d_geo(q, p_j)), and every
    geodesic figure is the exact Euclidean one."""
    return bool(star_shaped_mask(points, geoms, poly).all())


def star_shaped_mask(points, geoms, poly):
    """(n,) bool: cell V_i is seen whole from p_i (`star_shaped_cells`, per cell; empty cells are)."""
    tris, owner = [], []
    for i, (p, g) in enumerate(zip(np.asarray(points, float), geoms)):
        if g is None or g.is_empty:
            continue
        for part in getattr(g, "geoms", [g]):
            if part.geom_type != "Polygon":
                continue
            for ring in [part.exterior, *part.interiors]:
                c = np.asarray(ring.coords, float)
                a, b = c[:-1], c[1:]
                area2 = (a[:, 0] - p[0]) * (b[:, 1] - p[1]) - (a[:, 1] - p[1]) * (b[:, 0] - p[0])
                keep = np.abs(area2) > 1e-12
                if keep.any():
                    tri = np.stack([np.broadcast_to(p, a.shape)[keep], a[keep], b[keep],
                                    np.broadcast_to(p, a.shape)[keep]], axis=1)
                    tris.append(shapely.polygons(tri))
                    owner.append(np.full(int(keep.sum()), i))
    mask = np.ones(len(geoms), bool)
    if tris:
        ok = shapely.covers(_grown(poly), np.concatenate(tris))
        mask[np.concatenate(owner)[~ok]] = False
    return mask


def star_shaped_edges(points, cells, poly):
    """`star_shaped_mask` from the cells' boundary edges (geometry.cells.Cells, `points` its
    generators), without building the cell polygons."""
    e, own = cells.edges, cells.owner
    mask = np.ones(cells.n, bool)
    if not len(e):
        return mask
    p = np.asarray(points, float)[own]
    a, b = e[:, :2], e[:, 2:]
    area2 = (a[:, 0] - p[:, 0]) * (b[:, 1] - p[:, 1]) - (a[:, 1] - p[:, 1]) * (b[:, 0] - p[:, 0])
    keep = np.abs(area2) > 1e-12
    if keep.any():
        tris = shapely.polygons(np.stack([p[keep], a[keep], b[keep], p[keep]], axis=1))
        ok = shapely.covers(_grown(poly), tris)
        mask[own[keep][~ok]] = False
    return mask


def _grown(poly):
    grown = _GROWN.get(poly)
    if grown is None:
        grown = _GROWN[poly] = poly.buffer(1e-9)
        shapely.prepare(grown)
    return grown


_GROWN = weakref.WeakKeyDictionary()        # region polygon -> itself grown by 1e-9, prepared
_FIELDS: dict = {}


def field_for(region, resolution):
    """A cached GeodesicField per (region polygon, resolution)."""
    key = (region.polygon.wkb, float(resolution))
    if key not in _FIELDS:
        if len(_FIELDS) > 8:
            _FIELDS.clear()
        _FIELDS[key] = GeodesicField(region, resolution)
    return _FIELDS[key]


