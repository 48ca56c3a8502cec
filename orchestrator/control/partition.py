"""Capability-aware partitions: every agent moves to the centroid of its own kind of cell, and the
partition's own cost is the Lyapunov function of that law for single integrators.

`control.partition` (each agent's `capability`: sensing_radius r_i, speed v_i, share s_i):

- `voronoi`: V_i, cost H = 1/2 sum_i int_{V_i} |q - p_i|^2 phi (Cortés, Martínez, Karatas and Bullo,
  "Coverage control for mobile sensing networks", IEEE T-RA 20(2), 2004).
- `power`: power cells with w_i = r_i^2 and the locational cost of Pimenta, Kumar, Mesquita and
  Pereira ("Sensing and coverage for a network of heterogeneous robots", IEEE CDC 2008)
  H_P = 1/2 sum_i int_{P_i} (|q - p_i|^2 - r_i^2) phi.
- `speed`: multiplicatively weighted cells A_i (geometry.apollonius), the points agent i reaches
  first at its speed, and the weighted-time cost H_T = 1/2 sum_i int_{A_i} |q - p_i|^2 / v_i^2 phi
  (half the mean squared time to reach an event).
- `adaptive-weights`: power cells whose weights are adapted online so that every cell's mass is the
  agent's share s_i M of the total (control.weights: the concave dual of Aurenhammer, Hoffmann and
  Aronov 1998, solved by the damped Newton method of Kitagawa, Mérigot and Thibert 2019 from the
  last outer step's weights; the weighted partition of spatial load balancing, Cortés, "Coverage
  optimization and spatial load balancing by robotic sensor networks", IEEE TAC 55(3), 2010). Cost:
  the least coverage cost of a partition with those masses, H_S = 1/2 G(w*) (control.weights).

In each case the cell is where the agent's integrand f_i(q) (|q - p_i|^2 - w_i, or |q - p_i|^2 /
v_i^2) is the least, so the cost is 1/2 int min_i f_i phi, its gradient is c_i M_i (p_i - C_i) (c_i = 1
or 1 / v_i^2; the boundary terms cancel because the integrand is continuous across cell boundaries),
and the setpoint C_i (the cell's centroid) with u_i = -k (p_i - C_i) gives dH/dt = -k sum_i c_i M_i
|p_i - C_i|^2 <= 0. Moving each agent towards its centroid by any fraction in (0, 1] lowers the cost
over the old cells, and the new cells lower it again: the cost never increases in discrete time
either (tests/test_partition_controller.py). For adaptive-weights the old cells keep their masses, so
they are admissible for the new positions, which is the same argument (Bourne and Roper, "Centroidal
power diagrams, Lloyd's algorithm and applications to optimal location problems", SIAM J. Numer.
Anal. 53(6), 2015).

The figures H and H_centroid are those of the Voronoi cells of the positions in every case, so that
runs with different partitions compare on the same footing; the partition's own cost is reported
beside them every outer step (`cost_power`, `cost_time`, `cost_share`), and the summary adds the
first and last `cost_time` / `cost_power` of the team's speeds / radii where they differ between
agents (`time_cost`, `power_cost` evaluate them for any positions, e.g. a Voronoi run's).

The partition itself is a pure function of (positions, capabilities or weights, region), `cells_of`,
so that an agent can compute its own cell.
"""

from __future__ import annotations

import numpy as np

from ..density.base import cell_moments
from ..geometry.apollonius import speed_cells
from ..geometry.cells import voronoi_cells
from ..geometry.power import power_cells
from .base import OuterController, OuterDecision, scatter_alive
from .outer import costs, outer_step
from .weights import capacity_weights

__all__ = ["PartitionController", "cells_of", "quadratic", "PARTITIONS", "COST_NAMES", "time_within", "time_cost", "power_cost"]

PARTITIONS = ("voronoi", "power", "speed", "adaptive-weights")
COST_NAMES = {"voronoi": "cost", "power": "cost_power", "speed": "cost_time", "adaptive-weights": "cost_share"}


def cells_of(kind, points, weights, region):
    """The cells of partition `kind` for `points` (n, 2): weights are the power weights (power,
    adaptive-weights), the speeds (speed) or ignored (voronoi)."""
    if kind == "voronoi":
        return voronoi_cells(points, region)
    if kind in ("power", "adaptive-weights"):
        return power_cells(points, weights, region)
    if kind == "speed":
        return speed_cells(points, weights, region)
    raise ValueError(f"unknown partition {kind!r}; expected one of {', '.join(PARTITIONS)}")


def quadratic(points, mom):
    """(n,) int_{V_i} |q - p_i|^2 phi from moments about the origin."""
    p = np.asarray(points, float).reshape(-1, 2)
    trS = mom.second[:, 0, 0] + mom.second[:, 1, 1]
    return trS - 2.0 * np.einsum("ij,ij->i", p, mom.first) + np.einsum("ij,ij->i", p, p) * mom.mass


def time_cost(points, speeds, region, density):
    """H_T = 1/2 sum_i int_{A_i} |q - p_i|^2 / v_i^2 phi of any positions (their own speed cells)."""
    cells = speed_cells(points, speeds, region)
    return 0.5 * float(np.sum(quadratic(points, cell_moments(density, cells)) / np.asarray(speeds) ** 2))


def power_cost(points, radii, region, density):
    """H_P = 1/2 sum_i int_{P_i} (|q - p_i|^2 - r_i^2) phi of any positions (their own power cells)."""
    w = np.asarray(radii, float) ** 2
    mom = cell_moments(density, power_cells(points, w, region))
    return 0.5 * float(np.sum(quadratic(points, mom) - w * mom.mass))


def time_within(t, cost, fraction=0.05):
    """The first time from which on the cost stays within `fraction` of its final value (cost -
    final <= fraction |final|): when the run reached 95 % of its final coverage. None without samples."""
    t, cost = np.asarray(t, float), np.asarray(cost, float)
    if not len(cost) or not np.all(np.isfinite(cost)):
        return None
    far = cost - cost[-1] > fraction * abs(cost[-1])
    last_far = np.flatnonzero(far)
    return float(t[last_far[-1] + 1]) if len(last_far) else float(t[0])


class PartitionController(OuterController):
    def __init__(self, region, density, kind, speeds, radii, shares, tolerance=1e-9):
        if kind not in PARTITIONS:
            raise ValueError(f"unknown partition {kind!r}")
        self.region, self.density, self.kind = region, density, kind
        self.speeds = np.asarray(speeds, float)
        self.radii = np.asarray(radii, float)
        self.shares = np.asarray(shares, float)
        self.tolerance = float(tolerance)
        n = len(self.speeds)
        self.weights = np.zeros(n)                    # adaptive-weights: the last outer step's
        self.report_time = kind != "speed" and np.ptp(self.speeds) > 0
        self.report_power = kind != "power" and np.ptp(self.radii) > 0
        self.series = {"t": []}
        self.ends = []                                # (points, alive) of the first and last step
        self.last_error = None
        self.newton_steps = 0

    @classmethod
    def from_scenario(cls, scenario):
        caps = [scenario.spec.agents[a.group].capability for a in scenario.agents]
        return cls(scenario.region, scenario.density, scenario.control.partition,
                   [c.speed for c in caps], [c.sensing_radius for c in caps], [c.share for c in caps],
                   scenario.control.share_tolerance)

    def _weights(self, alive, points):
        if self.kind == "speed":
            return self.speeds[alive]
        if self.kind == "power":
            return self.radii[alive] ** 2
        return np.zeros(int(alive.sum()))

    def step(self, t, poses, alive):
        alive = np.asarray(alive, bool)
        points = poses[alive, :2]
        extras = {}
        if self.kind == "adaptive-weights":
            sol = capacity_weights(points, self.shares[alive], self.region, self.density,
                                   self.weights[alive], self.tolerance)
            w, cells, mom = sol.weights, sol.cells, sol.moments
            self.weights[alive] = w
            self.last_error = sol.error
            self.newton_steps += sol.iterations
            extras["share_error"] = sol.error
        else:
            w = self._weights(alive, points)
            cells = cells_of(self.kind, points, w, self.region)
            mom = cell_moments(self.density, cells)
        quad = quadratic(points, mom)
        own = self._own_cost(quad, mom, w, alive)
        vor = outer_step(points, self.region, self.density) if self.kind != "voronoi" else None
        if vor is None:
            H, Hc = costs(points, mom)
        else:
            H, Hc = vor.H, vor.H_centroid
        if self.kind != "voronoi":
            extras[COST_NAMES[self.kind]] = own
        self.ends = self.ends[:1] + [(points.copy(), alive.copy())]
        c = mom.centroid
        c = np.where(np.isfinite(c), c, points)
        centroids = scatter_alive(alive, c, np.nan)
        setpoints = np.where(np.isfinite(centroids), centroids, poses[:, :2])
        if self.kind != "voronoi":
            extras["partition_weights"] = scatter_alive(alive, w, np.nan)
        self.series["t"].append(float(t))
        for key in ("cost",) + tuple(k for k in extras if k.startswith("cost_")):
            self.series.setdefault(key, []).append(H if key == "cost" else extras[key])
        return OuterDecision(setpoints=setpoints, masses=scatter_alive(alive, mom.mass, 0.0),
                             centroids=centroids, H=float(H), H_centroid=float(Hc), cells=cells,
                             extras=extras)

    def _own_cost(self, quad, mom, w, alive):
        if self.kind == "speed":
            return 0.5 * float(np.sum(quad / w ** 2))
        if self.kind == "power":
            return 0.5 * float(np.sum(quad - w * mom.mass))
        if self.kind == "adaptive-weights":
            s = self.shares[alive] / self.shares[alive].sum()
            return 0.5 * float(np.sum(quad - w * mom.mass + w * s * mom.mass.sum()))
        return 0.5 * float(np.sum(quad))

    def summary(self):
        out = {"partition": self.kind, "partition_cost": COST_NAMES[self.kind],
               "capabilities": {"speed": self.speeds.tolist(), "sensing_radius": self.radii.tolist(),
                                "share": self.shares.tolist()}}
        t = self.series["t"]
        for key, values in self.series.items():
            if key == "t" or not values:
                continue
            if key != "cost":
                out[f"{key}_initial"], out[f"{key}_final"] = values[0], values[-1]
            out[f"{key}_t95_s"] = time_within(t, values)
        for key, report, of, values in (("cost_time", self.report_time, time_cost, self.speeds),
                                        ("cost_power", self.report_power, power_cost, self.radii)):
            if report and self.ends:
                first, last = self.ends[0], self.ends[-1]
                out[f"{key}_initial"] = of(first[0], values[first[1]], self.region, self.density)
                out[f"{key}_final"] = of(last[0], values[last[1]], self.region, self.density)
        if self.kind == "adaptive-weights":
            out["share_error_final"] = self.last_error
            out["weights_final"] = self.weights.tolist()
            out["newton_steps"] = self.newton_steps
        return out
