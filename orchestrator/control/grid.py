"""Cell integrals on a node grid (`control.integration: thesis-grid`): every node belongs to its
nearest agent, masses and centroids are node sums, as in the thesis' own scripts. The exact method
(Euclidean controller) is the default; this one reproduces the thesis' numbers."""

from dataclasses import dataclass

import numpy as np

from .base import OuterController, OuterDecision, scatter_alive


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


class GridController(OuterController):
    """`control.integration: thesis-grid`: cells, masses and centroids on a node grid over the
    region (spacing `control.grid_spacing`, nodes inside the region, boundary included), with the
    scenario's density sampled at the nodes and normalised to sum 1. With `control.move: jump` and
    outer_period = comm_step every outer step is one thesis iteration."""

    def __init__(self, region, density, spacing=0.1):
        nodes = grid_nodes(region.bounds, spacing)
        self.nodes = nodes[np.asarray(region.contains(nodes), bool)]
        m = np.asarray(density(self.nodes), float)
        if not np.all(np.isfinite(m)) or m.sum() <= 0:
            raise ValueError("the density is not positive on the grid nodes")
        self.masses = m / m.sum()

    @classmethod
    def from_scenario(cls, scenario):
        return cls(scenario.region, scenario.density, scenario.control.grid_spacing)

    def step(self, t, poses, alive):
        alive = np.asarray(alive, bool)
        part = partition(poses[alive, :2], self.nodes, self.masses)
        centroids = scatter_alive(alive, part.centroid, np.nan)
        setpoints = np.where(np.isfinite(centroids), centroids, poses[:, :2])
        return OuterDecision(setpoints=setpoints, masses=scatter_alive(alive, part.mass, 0.0),
                             centroids=centroids, H=part.H, H_centroid=part.H_centroid, cells=None)
