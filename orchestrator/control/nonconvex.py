"""Non-convex regions (thesis Chapter 5): the density heuristic and the excursion metrics.

Heuristic (thesis eq. 5.6, SPEC section 6): the centroids that the agents steer to are computed with

    phi'(q, t) = phi(q) + d exp(-c tau) D(q),     D(q) = distance from q to the boundary of Q,

tau = the time in seconds or the outer-iteration count (`clock`), d = 2, c = 0.5 (Table 5.1). The cost
figures H and H_centroid stay under the true phi, over the region only. phi is the normalised density
(integral 1 over Q), so d is in units of 1/area per unit length. The thesis' own code adds d exp(-c k) D
in grid pixels (spacing 0.1) to a per-node density that sums to 1 over the nodes; in the units used here
that is d_here = 1000 d_thesis. With d = 2 here the D term already outweighs a uniform phi by about two
orders of magnitude at t = 0, which is the regime the heuristic needs.

Moments of the D term: D is piecewise smooth (exactly linear where one boundary edge is nearest, a
distance-to-a-point cone near reflex corners, and continuous but kinked across the medial axis). The
cells are triangulated (shapely constrained Delaunay, works for non-convex, holed and multi-part cells)
and each triangle is integrated with a 7-point degree-5 rule under adaptive 1-to-4 refinement: a triangle
is accepted when the rule and the sum over its four children agree to `tol` relative to its area times
the region's diameter, or at `max_level`. Triangles on the medial axis are the only ones that refine
deeply; their error falls as (size)^2, i.e. 4x per level (tests/test_nonconvex_moments.py).
Measured on 15 random cells of the notch against level 9: max_level 3 / 4 / 5 give a centroid error of
7e-5 / 1e-5 / 8e-7 (region units) in 9 / 17 / 33 ms. The default 4 is far inside the inner loop's
convergence tolerance (1e-3), and the D term's weight decays anyway; the cost figures never use it.
(geometry's QuadratureDensity with uniform refinement stalls near 6e-5 at 120 ms on the same cells,
because its fan triangles straddle the kinks at every level.)
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from ..errors import HetcovError
from .base import OuterController, OuterDecision, scatter_alive
from .outer import outer_step

__all__ = ["ExcursionMonitor", "HeuristicController", "heuristic_weight",
           "boundary_distance_moments", "triangulate_cells", "triangle_moments",
           "segment_distance", "region_edges", "final_geodesic_cost"]

# Radon's 7-point rule, exact for polynomials of degree 5 (barycentric coordinates, weights sum to 1).
_S15 = math.sqrt(15.0)
_A1, _B1 = (6 - _S15) / 21, (9 + 2 * _S15) / 21
_A2, _B2 = (6 + _S15) / 21, (9 - 2 * _S15) / 21
_W1, _W2 = (155 - _S15) / 1200, (155 + _S15) / 1200
_BARY = np.array([[1 / 3, 1 / 3, 1 / 3],
                  [_A1, _A1, _B1], [_A1, _B1, _A1], [_B1, _A1, _A1],
                  [_A2, _A2, _B2], [_A2, _B2, _A2], [_B2, _A2, _A2]])
_WEIGHTS = np.array([9 / 40, _W1, _W1, _W1, _W2, _W2, _W2])


class ExcursionMonitor:
    """How long and how far each agent was outside the region, and how often it entered a hole.

    observe() after every communication step with the poses at the END of the step (the owning
    controller also observes the initial poses once, with h = 0, so the series lines up with
    agents.csv): an agent outside at that sample is counted outside for the whole step h
    (right-endpoint rule). A hole entry is a step whose
    straight swept segment meets the interior of one of the region's holes while the agent was not in that
    hole at the previous sample. Usable with any controller (the master attaches one to the plain
    Euclidean controller; the non-convex controllers own one)."""

    def __init__(self, region, eps: float = 1e-9):
        self.region = region
        self.eps = eps
        self._holes = [shapely.Polygon(r) for r in region.polygon.interiors]
        for hole in self._holes:
            shapely.prepare(hole)
        self.time_outside = None
        self.max_excursion = None
        self.hole_entries = None
        self._prev = None
        self._in_hole = None
        self._history = []
        self._t = []
        self.last_distance = None
        self.last_positions = self.last_alive = None

    def _init(self, n):
        self.time_outside = np.zeros(n)
        self.max_excursion = np.zeros(n)
        self.hole_entries = np.zeros(n, dtype=int)
        self._in_hole = np.zeros((len(self._holes), n), dtype=bool)

    def observe(self, t, h, poses, alive=None):
        pts = np.asarray(poses, float)[:, :2]
        n = len(pts)
        if self.time_outside is None:
            self._init(n)
        alive = np.ones(n, bool) if alive is None else np.asarray(alive, bool)
        dist = np.asarray(self.region.distance_outside(pts), float)
        dist = np.where(alive, dist, 0.0)
        out = dist > self.eps
        self.time_outside += np.where(out, float(h), 0.0)
        self.max_excursion = np.maximum(self.max_excursion, dist)
        if self._holes:
            prev = pts if self._prev is None else self._prev
            same = np.all(prev == pts, axis=1)
            segs = shapely.linestrings(np.stack([prev, pts], axis=1))
            segs = np.where(same, shapely.points(pts), segs)
            for k, hole in enumerate(self._holes):
                inside_now = shapely.relate_pattern(hole, shapely.points(pts), "T********")
                crossed = shapely.relate_pattern(hole, segs, "T********")
                entered = crossed & ~self._in_hole[k] & alive
                self.hole_entries += entered
                self._in_hole[k] = inside_now
        self._prev = pts.copy()
        self._t.append(float(t))
        self.last_positions, self.last_alive = pts.copy(), alive.copy()
        self.last_distance = dist
        self._history.append(dist)

    def extras(self) -> dict:
        if self.time_outside is None:
            return {"time_outside": 0.0, "max_excursion": 0.0}
        return {"time_outside": float(self.time_outside.sum()),
                "max_excursion": float(self.max_excursion.max(initial=0.0))}

    def timeseries(self) -> dict:
        """{'t': (K,), 'outside_distance': (K, n)}, one row per observed communication step."""
        if not self._history:
            return {"t": np.zeros(0), "outside_distance": np.zeros((0, 0))}
        return {"t": np.array(self._t), "outside_distance": np.array(self._history)}

    def summary(self) -> dict:
        if self.time_outside is None:
            return {"time_outside": 0.0, "max_excursion": 0.0, "hole_entries": 0,
                    "time_outside_per_agent": [], "max_excursion_per_agent": [],
                    "hole_entries_per_agent": []}
        return {"time_outside": float(self.time_outside.sum()),
                "max_excursion": float(self.max_excursion.max(initial=0.0)),
                "hole_entries": int(self.hole_entries.sum()),
                "time_outside_per_agent": self.time_outside.tolist(),
                "max_excursion_per_agent": self.max_excursion.tolist(),
                "hole_entries_per_agent": self.hole_entries.tolist()}


def heuristic_weight(tau, d=2.0, c=0.5):
    """d exp(-c tau): the weight of D in phi'."""
    return float(d) * math.exp(-float(c) * float(tau))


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


def _rule(tris, f):
    """Degree-5 rule for [∫f, ∫f x, ∫f y] over each triangle: (T, 3)."""
    nodes = np.einsum("kj,tjd->tkd", _BARY, tris)                    # (T, 7, 2)
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    vals = np.asarray(f(nodes.reshape(-1, 2)), float).reshape(nodes.shape[:2])
    wv = vals * _WEIGHTS * area[:, None]
    return np.stack([wv.sum(1), (wv * nodes[..., 0]).sum(1), (wv * nodes[..., 1]).sum(1)], 1), area


def _split4(tris):
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
    return np.stack([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1),
                     np.stack([ca, bc, c], 1), np.stack([ab, bc, ca], 1)], 1)   # (T, 4, 3, 2)


def triangle_moments(tris, owner, n, f, scale=1.0, tol=1e-10, max_level=8):
    """Adaptive quadrature of f over triangles grouped by owner: mass (n,), first (n, 2).

    A triangle is accepted when |rule - sum of the rule over its 4 children| <= tol * scale * area,
    or at max_level; the children's sum is what is kept."""
    mass, first = np.zeros(n), np.zeros((n, 2))
    if len(tris) == 0:
        return mass, first
    parent, _ = _rule(tris, f)
    for level in range(max_level + 1):
        kids = _split4(tris)
        T = len(tris)
        kid_vals, kid_area = _rule(kids.reshape(-1, 3, 2), f)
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


def region_edges(region):
    """(E, 4) [x0, y0, x1, y1]: every boundary segment of the region (exterior and holes)."""
    rings = [region.polygon.exterior, *region.polygon.interiors]
    segs = []
    for ring in rings:
        c = np.asarray(ring.coords, float)
        segs.append(np.hstack([c[:-1], c[1:]]))
    return np.vstack(segs)


def segment_distance(points, edges):
    """min over edges of the Euclidean distance from each point to the segment: (k,). numpy, exact."""
    q = np.asarray(points, float)
    ax, ay = edges[:, 0], edges[:, 1]
    bx, by = edges[:, 2] - ax, edges[:, 3] - ay
    inv = 1.0 / np.maximum(bx * bx + by * by, 1e-300)
    best = np.empty(len(q))
    for start in range(0, len(q), 32768):
        px = q[start:start + 32768, 0, None] - ax
        py = q[start:start + 32768, 1, None] - ay
        s = np.clip((px * bx + py * by) * inv, 0.0, 1.0)
        px -= s * bx
        py -= s * by
        best[start:start + 32768] = np.sqrt((px * px + py * py).min(1))
    return best


def boundary_distance_moments(geoms, region, tol=1e-10, max_level=4):
    """∫_{V_i} D and ∫_{V_i} D q for every cell. D is evaluated by `segment_distance` over the region's
    edges (the same exact quantity as Region.boundary_distance, vectorised in numpy for speed)."""
    tris, owner = triangulate_cells(geoms)
    edges = region_edges(region)
    return triangle_moments(tris, owner, len(geoms), lambda q: segment_distance(q, edges),
                            scale=region.diameter, tol=tol, max_level=max_level)


class MonitoredController(OuterController):
    """Shared part of the non-convex controllers: excursion monitoring and the Euclidean outer step
    of the live agents. Subclasses set `region`, `density`, `monitor` and `cost_resolution`."""

    def _begin(self, t, poses, alive):
        poses = np.asarray(poses, float)
        alive = np.ones(len(poses), bool) if alive is None else np.asarray(alive, bool)
        idx = np.flatnonzero(alive)
        if self.monitor.last_positions is None:
            self.monitor.observe(t, 0.0, poses, alive)     # the initial sample (t = 0 row)
        return poses, alive, idx, outer_step(poses[idx, :2], self.region, self.density)

    def observe(self, t, h, poses, alive):
        self.monitor.observe(t, h, poses, alive)

    def summary(self):
        return {**self.monitor.summary(),
                "cost_geodesic_final": final_geodesic_cost(self.monitor, self.region, self.density,
                                                           self.cost_resolution)}

    def artifacts(self):
        return {"excursions.npz": self.monitor.timeseries()}


class HeuristicController(MonitoredController):
    """Euclidean cells clipped to Q, setpoints = centroids under phi' = phi + d exp(-c tau) D.

    d = 0 is plain clipping (plain Lloyd on the clipped cells), with the same excursion metrics."""

    def __init__(self, region, density, d=2.0, c=0.5, clock="seconds", tol=1e-10, max_level=4,
                 cost_resolution=0.05):
        if clock not in ("seconds", "iterations"):
            raise HetcovError(f"nonconvex.heuristic.clock: expected 'seconds' or 'iterations', got {clock!r}")
        if d < 0 or c < 0:
            raise HetcovError("nonconvex.heuristic: d and c must be non-negative")
        self.region, self.density = region, density
        self.d, self.c, self.clock = float(d), float(c), clock
        self.tol, self.max_level = tol, max_level
        self.monitor = ExcursionMonitor(region)
        self.iteration = 0
        self.cost_resolution = cost_resolution

    @classmethod
    def from_scenario(cls, scenario):
        """`nonconvex.heuristic` null or false (or d = 0): plain clipping with the excursion metrics."""
        heur = scenario.nonconvex.heuristic if scenario.nonconvex is not None else None
        if heur is None:
            return cls(scenario.region, scenario.density, d=0.0)
        return cls(scenario.region, scenario.density, d=heur.d, c=heur.c, clock=heur.clock)

    def weight(self, t):
        tau = t if self.clock == "seconds" else self.iteration
        return heuristic_weight(tau, self.d, self.c)

    def step(self, t, poses, alive):
        poses, alive, idx, out = self._begin(t, poses, alive)
        pts = poses[:, :2]
        mass = np.asarray(out.mass, float)
        first = np.where(mass[:, None] > 0, np.nan_to_num(out.centroid) * mass[:, None], 0.0)
        w = self.weight(t)
        m_h, f_h = mass, first
        if w > 0.0:
            # the D moments enter scaled by w: their error budget grows as w decays
            md, fd = boundary_distance_moments(out.cells.geometries(), self.region,
                                               min(1e-3, self.tol / w), self.max_level)
            m_h, f_h = mass + w * md, first + w * fd
        target = pts[idx].copy()
        ok = m_h > 1e-300
        target[ok] = f_h[ok] / m_h[ok, None]
        setpoints = np.where(alive[:, None], scatter_alive(alive, target, np.nan), pts)
        masses = scatter_alive(alive, mass, 0.0)
        self.iteration += 1
        extras = {"heuristic_weight": w, **self.monitor.extras()}
        return OuterDecision(setpoints=setpoints, masses=masses, centroids=setpoints.copy(),
                             H=float(out.H), H_centroid=float(out.H_centroid), cells=out.cells,
                             extras=extras)


def final_geodesic_cost(monitor, region, density, resolution):
    """geodesic_cost of the last observed positions of the live agents (None before any step)."""
    if monitor.last_positions is None:
        return None
    from .geodesic import geodesic_cost
    alive = monitor.last_alive
    return geodesic_cost(monitor.last_positions[alive], region, density, resolution)
