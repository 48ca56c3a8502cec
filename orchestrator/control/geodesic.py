"""Geodesic partitions of a polygonal region (beyond the thesis, Chapter 5 / section 2.4.3).

Method
- Distances. In a polygonal domain the shortest path between two points is a polyline that bends only
  at reflex vertices of the region (exterior corners with an interior angle above pi, and the corners of
  holes). So d_geo(p, q) = |p - q| if the segment is inside Q, otherwise
  min_r [d_geo(p, r) + |r - q|] over reflex vertices r that see q, with d_geo between reflex vertices
  from the visibility graph (Floyd-Warshall, once per region). These distances are exact; no grid
  metric error (an 8-neighbour grid Dijkstra is off by up to 8 %, a 16-neighbour one by up to 2.7 %).
  Visibility: segments from an agent or a reflex vertex to an interior sample point are tested for a
  proper crossing with every boundary edge (numpy); segments between boundary points (agent-to-reflex,
  reflex-to-reflex) with shapely `covers`, which also catches a chord across a hole.
- Integration over the geodesic cells (assign every point to the geodesically nearest agent): squares
  of side `resolution` covering Q, each clipped to Q exactly (shapely); the weight is the clipped
  area, the node its centroid. Error: O(resolution^2) for smooth phi inside cells plus the cell
  boundaries crossing squares (measured in tests/test_geodesic_field.py against closed forms).
- Target and steering. The gradient of H_geo = 1/2 sum_i ∫_{G_i} d_geo(q, p_i)^2 phi with respect to p_i
  is -∫_{G_i} d_geo(q, p_i) u_i(q) phi dq, u_i(q) the unit vector of the first leg of the shortest path
  from p_i to q. The target is T_i = p_i + g_i with g_i = (1/M_i) ∫ d_geo u_i phi (the mean of the
  log map): in a convex cell this is exactly the Euclidean centroid, and its fixed points are exactly
  the stationary points of H_geo (centroidal geodesic Voronoi configurations). One distance evaluation
  per agent per outer step, instead of one per candidate point for an argmin of ∫ d_geo(q, x)^2 phi.
  The setpoint is the first of T_i, the projection of T_i onto Q, p_i + 2^-k g_i (k = 1..12) whose
  straight segment from p_i lies inside Q (line of sight), optionally capped at `max_step`; so the
  inner controller's straight-line motion never leaves Q, and the flow p' = k (s - p) is a descent
  direction for H_geo.
- An agent outside Q (possible only with another controller) is given d_geo = |p - p'| + d_geo(p', q),
  p' its nearest point in Q, and the setpoint p'.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.polygon import orient
from shapely.ops import nearest_points

from ..errors import HetcovError
from .base import OuterController, OuterDecision
from .nonconvex import ExcursionMonitor
from .outer import outer_step

__all__ = ["GeodesicField", "GeodesicController", "geodesic_cost", "field_for"]


def _orient2(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


class GeodesicField:
    """Exact geodesic distances inside a polygonal region and an area-weighted quadrature of it."""

    def __init__(self, region, resolution: float = 0.1):
        if not resolution > 0:
            raise HetcovError(f"nonconvex.resolution: must be positive, got {resolution!r}")
        self.region = region
        self.resolution = float(resolution)
        self.poly = orient(region.polygon, 1.0)
        shapely.prepare(self.poly)
        rings = [self.poly.exterior, *self.poly.interiors]
        segs, reflex = [], []
        for ring in rings:
            c = np.asarray(ring.coords, float)[:-1]
            segs.append(np.hstack([c, np.roll(c, -1, axis=0)]))
            e_in = c - np.roll(c, 1, axis=0)
            e_out = np.roll(c, -1, axis=0) - c
            turn = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
            reflex.append(c[turn < -1e-12])          # Q's interior on the left: right turns are reflex
        self.edges = np.vstack(segs)
        self.reflex = np.vstack(reflex) if reflex else np.zeros((0, 2))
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

    def _project(self, p):
        pt = shapely.Point(p)
        if self.poly.covers(pt):
            return np.asarray(p, float), 0.0
        q = np.asarray(nearest_points(self.poly, pt)[0].coords[0])
        return q, float(np.linalg.norm(np.asarray(p) - q))

    def distances(self, p, targets=None):
        """Geodesic distance from p to every node (or to `targets`, interior points) and the first
        waypoint of each shortest path (the target itself when it is in sight): (m,), (m, 2)."""
        x = self.nodes if targets is None else np.asarray(targets, float)
        vis_xr = self.vis_node_reflex if targets is None else np.stack(
            [self.visible(r, x) for r in self.reflex], axis=1) if len(self.reflex) else \
            np.zeros((len(x), 0), bool)
        p0, off = self._project(p)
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

    def evaluate(self, points, phi_nodes):
        """Geodesic cells of `points` over the quadrature: labels (N,), mass (n,), H_geo, and
        g (n, 2) = (1/M_i) ∫_{G_i} d_geo u_i phi (the mean log map; NaN rows for empty cells)."""
        P = np.asarray(points, float)
        n = len(P)
        dist = np.empty((n, len(self.nodes)))
        hops = np.empty((n, len(self.nodes), 2))
        for i in range(n):
            dist[i], hops[i] = self.distances(P[i])
        labels = np.argmin(dist, axis=0)
        dmin = dist[labels, np.arange(len(labels))]
        wphi = self.weights * phi_nodes
        finite = np.isfinite(dmin)
        mass = np.bincount(labels[finite], wphi[finite], minlength=n)
        H = 0.5 * float(np.sum((wphi * dmin**2)[finite]))
        hop = hops[labels, np.arange(len(labels))]
        u = hop - P[labels]
        norm = np.linalg.norm(u, axis=1)
        v = np.where(norm[:, None] > 0, u * (dmin / np.maximum(norm, 1e-300))[:, None], 0.0)
        v[~finite] = 0.0
        gx = np.bincount(labels, wphi * v[:, 0], minlength=n)
        gy = np.bincount(labels, wphi * v[:, 1], minlength=n)
        with np.errstate(invalid="ignore", divide="ignore"):
            g = np.stack([gx, gy], 1) / mass[:, None]
        g[mass <= 0] = np.nan
        return labels, mass, H, g

    def segment_inside(self, a, b):
        return bool(self.poly.covers(shapely.LineString([a, b]))) if np.any(a != b) else \
            bool(self.poly.covers(shapely.Point(a)))

    def steer(self, p, g, max_step=None):
        """Feasible setpoint towards p + g (see the module docstring)."""
        p0, off = self._project(p)
        if off > 0 or not np.all(np.isfinite(g)):
            return p0
        if max_step is not None:
            L = float(np.linalg.norm(g))
            if L > max_step:
                g = g * (max_step / L)
        target = p0 + g
        if self.segment_inside(p0, target):
            return target
        proj, _ = self._project(target)
        if self.segment_inside(p0, proj):
            return proj
        for k in range(1, 13):
            s = p0 + g * 0.5**k
            if self.segment_inside(p0, s):
                return s
        return p0


_FIELDS: dict = {}


def field_for(region, resolution):
    """A cached GeodesicField per (region polygon, resolution)."""
    key = (region.polygon.wkb, float(resolution))
    if key not in _FIELDS:
        if len(_FIELDS) > 8:
            _FIELDS.clear()
        _FIELDS[key] = GeodesicField(region, resolution)
    return _FIELDS[key]


def geodesic_cost(points, region, density, resolution=0.05):
    """1/2 sum_i ∫_{G_i} d_geo(q, p_i)^2 phi over the geodesic cells of `points` (any method's)."""
    f = field_for(region, resolution)
    _, _, H, _ = f.evaluate(np.asarray(points, float)[:, :2], np.asarray(density(f.nodes), float))
    return H


class GeodesicController(OuterController):
    """Geodesic Voronoi cells, setpoints along line-of-sight steps of the geodesic gradient flow.

    H / H_centroid in the decision are the Euclidean figures of the same positions (comparable with
    every other method); extras['cost_geodesic'] is H_geo at the agents' positions."""

    def __init__(self, region, density, resolution=0.1, max_step=None):
        self.region, self.density = region, density
        self.field = field_for(region, resolution)
        self.phi_nodes = np.asarray(density(self.field.nodes), float)
        self.max_step = max_step
        self.monitor = ExcursionMonitor(region)
        self.cost_geodesic = None
        self.cost_geodesic_initial = None

    def step(self, t, poses, alive):
        poses = np.asarray(poses, float)
        n = len(poses)
        alive = np.ones(n, bool) if alive is None else np.asarray(alive, bool)
        pts = poses[:, :2]
        idx = np.flatnonzero(alive)
        _, mass, H_geo, g = self.field.evaluate(pts[idx], self.phi_nodes)
        out = outer_step(pts[idx], self.region, self.density)
        setpoints, masses, centroids = pts.copy(), np.zeros(n), pts.copy()
        for a, i in enumerate(idx):
            if np.all(np.isfinite(g[a])):
                centroids[i] = pts[i] + g[a]
                setpoints[i] = self.field.steer(pts[i], g[a], self.max_step)
            else:
                setpoints[i] = self.field.steer(pts[i], np.zeros(2), self.max_step)
        masses[idx] = mass
        self.cost_geodesic = H_geo
        if self.cost_geodesic_initial is None:
            self.cost_geodesic_initial = H_geo
        extras = {"cost_geodesic": H_geo, **self.monitor.extras()}
        return OuterDecision(setpoints=setpoints, masses=masses, centroids=centroids,
                             H=float(out.H), H_centroid=float(out.H_centroid), cells=None,
                             extras=extras)

    def observe(self, t, h, poses, alive):
        self.monitor.observe(t, h, poses, alive)

    def summary(self):
        return {**self.monitor.summary(), "cost_geodesic_initial": self.cost_geodesic_initial,
                "cost_geodesic_final": self.cost_geodesic}
