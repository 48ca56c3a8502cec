"""Exact Euclidean coverage (thesis Chapter 3): setpoints are the centroids of the bounded
Voronoi cells under the known density.

Every agent's cell comes from the per-agent step (control.local) on what it knows (control.hearing):
centralised, the master knows every pose at once; decentralised, every agent knows what it heard over
the network model. The recorded costs are always those of the true positions; decentralised runs add
`pose_age` (the mean age of the poses an agent used) and `cell_error` (the distance of its centroid
from the centroid of its true Voronoi cell), per agent and as the team's largest.
"""

import numpy as np

from .base import OuterController, OuterDecision
from .hearing import Perfect
from .local import local_cells, view_ages
from .outer import costs, outer_step


class EuclideanController(OuterController):
    def __init__(self, region, density, hearing=None, comm_step=1.0, radius=None):
        """`hearing`: Perfect() (centralised, the default) or a hearing.Network (decentralised);
        `radius`: the limited-range cells' radius (None: unlimited)."""
        self.region, self.density = region, density
        self.decentralised = hearing is not None
        self.hearing = Perfect() if hearing is None else hearing
        self.h, self.radius = float(comm_step), radius
        self.last_sent = None
        self.figures = NetworkFigures()

    def send(self, t, poses, alive, payload=None):
        k = int(round(t / self.h))
        if self.last_sent != k or not self.decentralised:
            self.hearing.send(k, t, poses, alive, payload)
            self.last_sent = k

    def observe(self, t, h, poses, alive):
        if self.decentralised:
            self.send(t, poses, alive)

    def step(self, t, poses, alive):
        alive = np.asarray(alive, bool)
        self.send(t, poses, alive)
        views = self.hearing.views(t)
        loc = local_cells(views, alive, self.region, self.density, self.radius)
        ids, points = np.flatnonzero(alive), np.ascontiguousarray(poses[alive, :2])
        true = loc.shared(ids, points) if self.radius is None else None
        if true is not None:
            cells, mom = true.cells, true.moments
            H, Hc = costs(points, mom)
            true_centroid = loc.centroid[alive]
        else:
            st = outer_step(points, self.region, self.density)
            cells, mom, H, Hc, true_centroid = st.cells, st.moments, st.H, st.H_centroid, st.centroid
        setpoints = np.where(np.isfinite(loc.centroid), loc.centroid, poses[:, :2])
        extras = {}
        if self.decentralised:
            extras = self.figures.add(views, alive, loc.centroid, true_centroid)
        return OuterDecision(setpoints=setpoints, masses=loc.mass, centroids=loc.centroid, H=H,
                             H_centroid=Hc, cells=cells, extras=extras)

    def summary(self):
        return self.figures.summary(self.hearing) if self.decentralised else {}


class NetworkFigures:
    """Per outer step: the mean age of the poses each agent used and the distance of its centroid
    from the centroid of its true Voronoi cell; over the run, their means and the messages' fates."""

    def __init__(self):
        self.ages, self.errors = [], []

    def add(self, views, alive, centroid, true_centroid):
        age = view_ages(views, alive)
        error = np.full(len(alive), np.nan)
        error[alive] = np.linalg.norm(centroid[alive] - true_centroid, axis=1)
        return self.record(age, error)

    def record(self, age, error):
        """One outer step's (n,) pose ages and cell errors (NaN: none)."""
        self.ages.append(age)
        self.errors.append(error)
        return {"pose_age_max": _nanmax(age), "cell_error_max": _nanmax(error),
                "pose_age": age, "cell_error": error}

    def summary(self, hearing):
        ages = np.array(self.ages)
        out = {"pose_age_mean_s": float(np.nanmean(ages)) if np.isfinite(ages).any() else None,
               "cell_error_final": _nanmax(self.errors[-1]) if self.errors else None}
        messages = getattr(hearing, "messages", None)
        if messages is not None:
            out["network_messages"] = dict(messages)
        return out


def _nanmax(values):
    values = np.asarray(values, float)
    return float(np.nanmax(values)) if np.isfinite(values).any() else float("nan")
