"""Cell integrals on a node grid (`control.integration: thesis-grid`): every node belongs to its
nearest agent, masses and centroids are node sums, as in the thesis' own scripts. The exact method
(Euclidean controller) is the default; this one reproduces the thesis' numbers.

With it come the thesis code's other grid conventions: an agent whose centroid lies outside the
region keeps its previous setpoint (its "don't update if goal is outside the polygon"); the
non-convex heuristic adds d exp(-c tau) D at the nodes with D the code's distance transform
(`bwdist`: from every node to the nearest node outside the region or on the grid's border, in
metres), which exceeds the exact distance by up to about one node spacing next to inner corners.
"""

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..contracts import EXCURSIONS_FILE
from .base import OuterController, OuterDecision, scatter_alive
from .excursions import ExcursionMonitor


def grid_nodes(bounds=(0.0, 0.0, 10.0, 10.0), spacing=0.1):
    """Nodes of a grid anchored at (xmin, ymin), boundary included: (N, 2), x fastest."""
    xmin, ymin, xmax, ymax = bounds
    nx = int(np.floor((xmax - xmin) / spacing + 1e-9)) + 1
    ny = int(np.floor((ymax - ymin) / spacing + 1e-9)) + 1
    X, Y = np.meshgrid(xmin + spacing * np.arange(nx), ymin + spacing * np.arange(ny))
    return np.column_stack([X.ravel(), Y.ravel()])


@dataclass
class GridPartition:
    labels: np.ndarray      # (N,) owner of every node
    mass: np.ndarray        # (n,)
    centroid: np.ndarray    # (n, 2); NaN for an empty cell
    H: float                # 1/2 sum ||q - p_i||^2 M(q)
    H_centroid: float       # 1/2 sum ||q - C_i||^2 M(q)


def partition(points, nodes, masses):
    """Nearest-agent labelling of the nodes and each cell's mass, centroid and the two costs."""
    points = np.asarray(points, float)
    n = len(points)
    d2 = np.subtract.outer(nodes[:, 0], points[:, 0])
    d2 *= d2
    dy = np.subtract.outer(nodes[:, 1], points[:, 1])
    dy *= dy
    d2 += dy
    labels = d2.argmin(axis=1)
    mass = np.bincount(labels, masses, n)
    first = np.column_stack([np.bincount(labels, masses * nodes[:, 0], n),
                             np.bincount(labels, masses * nodes[:, 1], n)])
    with np.errstate(invalid="ignore", divide="ignore"):
        centroid = np.where(mass[:, None] > 0, first / mass[:, None], np.nan)
    H = 0.5 * float(np.dot(np.take_along_axis(d2, labels[:, None], 1)[:, 0], masses))
    # sum m |q - C|^2 = sum m |q - p|^2 - M |p - C|^2 per cell (parallel axis about the centroid)
    c = np.where(np.isfinite(centroid), centroid, points)
    shift = np.einsum("ij,ij->i", points - c, points - c)
    H_centroid = H - 0.5 * float(np.dot(mass, shift))
    return GridPartition(labels, mass, centroid, H, H_centroid)


def node_distance_transform(region, spacing=0.1):
    """The thesis code's D on its node grid: `bwdist` (exact Euclidean distance transform) from every
    node to the nearest node outside the region or on the border of the grid's box, times the
    spacing. Returns (nodes in the region (N, 2), D (N,)), nodes in grid_nodes order."""
    nodes = grid_nodes(region.bounds, spacing)
    xmin, ymin, xmax, ymax = region.bounds
    nx = int(np.floor((xmax - xmin) / spacing + 1e-9)) + 1
    valid = np.asarray(region.contains(nodes), bool).reshape(-1, nx)
    obstacle = ~valid
    obstacle[0, :] = obstacle[-1, :] = obstacle[:, 0] = obstacle[:, -1] = True
    D = ndimage.distance_transform_edt(~obstacle) * spacing
    return nodes[valid.ravel()], D.ravel()[valid.ravel()]


class GridController(OuterController):
    """`control.integration: thesis-grid`: cells, masses and centroids on a node grid over the
    region (spacing `control.grid_spacing`, nodes inside the region, boundary included), with the
    scenario's density sampled at the nodes and normalised to sum 1. With `control.move: jump` and
    outer_period = comm_step every outer step is one thesis iteration.

    `heuristic` (d, c, clock): the centroids use the node weights m_j + d exp(-c tau) D_j / S, S the
    sum of phi over the nodes, which is the thesis code's M + d_code exp(-c tau) D_px for
    d = d_code S / h (control.heuristic.thesis_code_strength). Excursions outside a non-convex region
    are reported as by the exact non-convex controllers."""

    def __init__(self, region, density, spacing=0.1, heuristic=None):
        self.nodes, self.D = node_distance_transform(region, spacing)
        phi = np.asarray(density(self.nodes), float)
        if not np.all(np.isfinite(phi)) or phi.sum() <= 0:
            raise ValueError("the density is not positive on the grid nodes")
        self.masses = phi / phi.sum()
        self.region = region
        self.heuristic = heuristic
        self.D_weight = self.D / phi.sum()
        self.iteration = 0
        self.previous = None
        self.monitor = None if region.is_convex else ExcursionMonitor(region)

    @classmethod
    def from_scenario(cls, scenario):
        nc = scenario.nonconvex
        heur = None
        if nc is not None and nc.heuristic is not None and nc.heuristic.d > 0:
            heur = (nc.heuristic.d, nc.heuristic.c, nc.heuristic.clock)
        return cls(scenario.region, scenario.density, scenario.control.grid_spacing, heur)

    def weight(self, t):
        if self.heuristic is None:
            return 0.0
        d, c, clock = self.heuristic
        return d * np.exp(-c * (t if clock == "seconds" else self.iteration + 1))

    def step(self, t, poses, alive):
        alive = np.asarray(alive, bool)
        if self.monitor is not None and self.monitor.last_positions is None:
            self.monitor.observe(t, 0.0, poses, alive)
        part = partition(poses[alive, :2], self.nodes, self.masses)
        centroids = scatter_alive(alive, part.centroid, np.nan)
        goals = centroids
        w = self.weight(t)
        if w > 0:
            weights = self.masses + w * self.D_weight
            m = np.bincount(part.labels, weights, alive.sum())
            first = np.column_stack([np.bincount(part.labels, weights * self.nodes[:, 0], alive.sum()),
                                     np.bincount(part.labels, weights * self.nodes[:, 1], alive.sum())])
            with np.errstate(invalid="ignore", divide="ignore"):
                goals = scatter_alive(alive, np.where(m[:, None] > 0, first / m[:, None], np.nan), np.nan)
        held = poses[:, :2] if self.previous is None else self.previous
        ok = np.isfinite(goals[:, 0])
        ok[ok] = np.asarray(self.region.contains(goals[ok]), bool)
        setpoints = np.where(ok[:, None], goals, held)
        self.previous = setpoints.copy()
        self.iteration += 1
        extras = {"heuristic_weight": w} if self.heuristic is not None else {}
        if self.monitor is not None:
            extras.update(self.monitor.extras())
        return OuterDecision(setpoints=setpoints, masses=scatter_alive(alive, part.mass, 0.0),
                             centroids=centroids, H=part.H, H_centroid=part.H_centroid, cells=None,
                             extras=extras)

    def observe(self, t, h, poses, alive):
        if self.monitor is not None:
            self.monitor.observe(t, h, poses, alive)

    def summary(self):
        return {} if self.monitor is None else self.monitor.summary()

    def artifacts(self):
        return {} if self.monitor is None else {EXCURSIONS_FILE: self.monitor.timeseries()}
