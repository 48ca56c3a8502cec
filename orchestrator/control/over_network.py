"""Centralised coverage over an imperfect network: the master computes every cell, but it knows the
agents' poses only as they reach it, and the agents get their setpoints only as those reach them.

Every outer step (time t_k) each live agent sends its pose to the master, and the master sends each
agent it knows its new setpoint and cell mass, over one-way links with the network section's delay,
jitter, loss and max_age (control.hearing.Links; the master has no position, so no range). The master
computes the Voronoi diagram of the newest pose it holds of every agent (an agent it has not heard from
for max_age is left out), and each agent steers to the newest setpoint it holds (before its first one it
holds still at its current position). Messages are read at outer steps, as in decentralised runs.

Recorded as in decentralised runs: `pose_age` (the age of the agent's pose the master used), and
`cell_error` (the distance of the centroid the master computed for the agent from the centroid of its
true Voronoi cell). The costs are those of the true positions.
"""

import numpy as np

from ..density.base import cell_moments
from ..geometry.cells import voronoi_cells
from .base import OuterController, OuterDecision
from .euclidean import NetworkFigures
from .hearing import MASTER, Links
from .outer import outer_step


class CentralOverNetwork(OuterController):
    def __init__(self, region, density, n, section, comm_step):
        self.region, self.density, self.n, self.h = region, density, int(n), float(comm_step)
        agents = np.arange(self.n)
        master = np.full(self.n, MASTER)
        self.up = Links(agents, master, section)        # poses to the master
        self.down = Links(master, agents, section)      # setpoints and masses to the agents
        self.figures = NetworkFigures()

    def step(self, t, poses, alive):
        alive = np.asarray(alive, bool)
        k = int(round(t / self.h))
        self.up.send(k, t, poses[:, :2], alive)
        heard, heard_pose, age = self.up.receive(t)
        use = alive & heard                              # the agents the master counts in
        ids = np.flatnonzero(use)
        centroid = np.full((self.n, 2), np.nan)
        message = np.zeros((self.n, 3))
        if len(ids):
            pts = np.ascontiguousarray(heard_pose[ids])
            mom = cell_moments(self.density, voronoi_cells(pts, self.region))
            c = mom.centroid
            centroid[ids] = np.where(np.isfinite(c), c, pts)
            message[ids, :2], message[ids, 2] = centroid[ids], mom.mass
        self.down.send(k, t, message, use)
        held, order, _ = self.down.receive(t)
        held &= alive
        setpoints = np.where(held[:, None], order[:, :2], poses[:, :2])
        masses = np.where(held, order[:, 2], 0.0)

        live = np.flatnonzero(alive)
        true = outer_step(np.ascontiguousarray(poses[live, :2]), self.region, self.density)
        true_centroid = np.full((self.n, 2), np.nan)
        true_centroid[live] = true.centroid
        pose_age = np.where(use, age, np.nan)
        cell_error = np.linalg.norm(centroid - true_centroid, axis=1)     # NaN where not computed
        extras = self.figures.record(pose_age, cell_error)
        return OuterDecision(setpoints=setpoints, masses=masses, centroids=centroid, H=true.H,
                             H_centroid=true.H_centroid, cells=true.cells, extras=extras)

    @property
    def messages(self):
        return {key: self.up.messages[key] + self.down.messages[key] for key in self.up.messages}

    def summary(self):
        return self.figures.summary(self)
