"""The thesis' heuristic for non-convex regions (thesis eq. 5.6): centroids under a density that
grows away from the boundary.

Euclidean Voronoi cells clipped to a non-convex region Q can have their centroid outside Q or behind an
obstacle, and agents steering there leave the region. The heuristic computes the centroids that the
agents steer to with

    phi'(q, t) = phi(q) + d exp(-c tau) D(q),     D(q) = distance from q to the boundary of Q,

tau = the time in seconds, or the outer step's number k = 1, 2, ... (`clock: iterations`, the thesis
code's Lloyd `counter`), c = 0.5 (thesis Table 5.1). The cost figures H and H_centroid stay under the
true phi, over the region only.

Units of d. phi is the normalised density (integral 1 over Q) and D is in metres, so d is in units of
1/area per unit length. Table 5.1's d = 2 is the thesis code's: its `M1 = M + d exp(-0.5 k) D_px` adds
D in grid pixels (h = 0.1) to a per-node density M that sums to 1 over the N nodes in Q. Since the
centroid does not change when the weights are scaled, M_j + d e D_px,j = (phi_j + d' e D_j) / S with
S = sum_nodes phi and D = h D_px, i.e.

    d_here = d_code * S / h = d_code * N / (|Q| h)  (uniform phi),

2040 on the square and 2052 on the notch for d_code = 2 (`thesis_code_strength`). d = 2 in hetcov's
units is about 1/1000 of the thesis' strength.

The D moments come from geometry.distance.boundary_distance_moments, exact up to rounding (D is
integrated piecewise between its kinks); the cost figures never use them. d = 0 is plain clipping
(plain Lloyd on the clipped cells), with the same excursion metrics.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.distance import boundary_distance_moments
from .base import OuterDecision, scatter_alive
from .excursions import ExcursionMonitor, MonitoredController
from .grid import grid_nodes

__all__ = ["HeuristicController", "heuristic_weight", "thesis_code_strength"]


def heuristic_weight(tau, d=2.0, c=0.5):
    """d exp(-c tau): the weight of D in phi'."""
    return float(d) * math.exp(-float(c) * float(tau))


def thesis_code_strength(d_code, region, density, spacing=0.1):
    """The d in hetcov's units (normalised phi, D in metres) that weights D as the thesis code's d
    does on its node grid (spacing h, nodes in the region, boundary included): d_code * sum phi / h."""
    nodes = grid_nodes(region.bounds, spacing)
    nodes = nodes[np.asarray(region.contains(nodes), bool)]
    return float(d_code) * float(np.sum(density(nodes))) / float(spacing)


class HeuristicController(MonitoredController):
    """Euclidean cells clipped to Q, setpoints = centroids under phi' = phi + d exp(-c tau) D.

    d = 0 is plain clipping (plain Lloyd on the clipped cells), with the same excursion metrics."""

    def __init__(self, region, density, d=2.0, c=0.5, clock="seconds", cost_resolution=0.05):
        if clock not in ("seconds", "iterations"):
            raise ValueError(f"clock must be 'seconds' or 'iterations', got {clock!r}")
        if d < 0 or c < 0:
            raise ValueError("d and c must be non-negative")
        self.region, self.density = region, density
        self.d, self.c, self.clock = float(d), float(c), clock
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
        tau = t if self.clock == "seconds" else self.iteration + 1
        return heuristic_weight(tau, self.d, self.c)

    def step(self, t, poses, alive):
        poses, alive, idx, out = self._begin(t, poses, alive)
        pts = poses[:, :2]
        mass = np.asarray(out.mass, float)
        first = np.where(mass[:, None] > 0, np.nan_to_num(out.centroid) * mass[:, None], 0.0)
        w = self.weight(t)
        m_h, f_h = mass, first
        if w > 0.0:
            md, fd = boundary_distance_moments(out.cells.geometries(), self.region)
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
