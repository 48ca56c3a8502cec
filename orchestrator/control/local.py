"""The outer step of one agent: from its own pose and the poses it heard (control.hearing.Views) to
its own cell, the cell's moments under the density, and its neighbours. The centralised controller
is the case where everyone hears everyone at once; both architectures call `local_cells`.

Agents that know the same poses compute the same diagram, so the diagram is computed once per
distinct view (with a perfect network: once for the team, the centralised step's cost). With a
finite `radius` an agent's cell is its limited-range Voronoi cell V_i ∩ Q ∩ B(p_i, radius)
(geometry.limited), which needs only the agents within 2 radius: the diagram is of those alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..density.base import cell_moments
from ..geometry.cells import voronoi_cells
from ..geometry.limited import limited_voronoi_cells


@dataclass
class Diagram:
    """One distinct view: the agents that share it, the ids it holds, their points, its cells and
    moments."""
    agents: np.ndarray      # the agents (ids) whose view this is
    ids: np.ndarray         # the ids of the points, ascending
    points: np.ndarray      # (k, 2)
    cells: object
    moments: object

    def row(self, i):
        return int(np.searchsorted(self.ids, i))

    def neighbours(self, i):
        """The ids of the agents whose cells share a boundary with agent i's in this diagram."""
        pairs = np.asarray(self.cells.neighbours, int).reshape(-1, 2)
        r = self.row(i)
        other = np.concatenate([pairs[pairs[:, 0] == r, 1], pairs[pairs[:, 1] == r, 0]])
        return np.unique(self.ids[other])


@dataclass
class LocalCells:
    diagrams: list          # [Diagram]
    mass: np.ndarray        # (n,) each agent's cell mass (0 for lost agents)
    centroid: np.ndarray    # (n, 2) its centroid (its own position for an empty cell; NaN: lost)

    def diagram_of(self, i):
        """The diagram agent i computed."""
        return next(d for d in self.diagrams if i in d.agents)

    def shared(self, ids, points):
        """The diagram whose points are exactly `points` of `ids` (e.g. the true positions), if any."""
        for d in self.diagrams:
            if len(d.ids) == len(ids) and np.array_equal(d.ids, ids) and np.array_equal(d.points, points):
                return d
        return None


def local_cells(views, alive, region, density, radius=None) -> LocalCells:
    alive = np.asarray(alive, bool)
    n = len(alive)
    groups = {}
    live = np.flatnonzero(alive)
    if views.shared and radius is None and len(live):
        ids = np.flatnonzero(views.known[live[0]])
        groups[None] = (ids, np.ascontiguousarray(views.points[live[0], ids]), list(live))
    for i in live if not groups else ():
        known = views.known[i]
        if radius is not None:          # farther than 2 radius, a bisector misses the disk
            gap = np.linalg.norm(views.points[i] - views.points[i, i], axis=1)
            known = known & (gap <= 2.0 * radius)
        ids = np.flatnonzero(known)
        pts = np.ascontiguousarray(views.points[i, ids])
        key = (ids.tobytes(), pts.tobytes())
        groups.setdefault(key, (ids, pts, []))[2].append(i)
    diagrams = []
    mass, centroid = np.zeros(n), np.full((n, 2), np.nan)
    for ids, pts, agents in groups.values():
        if radius is None:
            cells = voronoi_cells(pts, region)
        else:
            cells = limited_voronoi_cells(pts, region, radius)
        mom = cell_moments(density, cells)
        d = Diagram(np.asarray(agents), ids, pts, cells, mom)
        diagrams.append(d)
        c = mom.centroid
        c = np.where(np.isfinite(c), c, pts)
        rows = np.searchsorted(ids, d.agents)
        mass[d.agents], centroid[d.agents] = mom.mass[rows], c[rows]
    return LocalCells(diagrams, mass, centroid)


def view_ages(views, alive):
    """(n,) the mean age of the other agents' poses each live agent used (NaN: it heard nobody)."""
    known = views.known & ~np.eye(len(alive), dtype=bool)
    count = known.sum(axis=1)
    total = np.where(known, views.age, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.asarray(alive, bool) & (count > 0), total / count, np.nan)
