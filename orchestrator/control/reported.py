"""The master's side of a decentralised team on the bus: every agent took its own outer step
(hetcov.agents.outer) and reported it; the master computes the costs under the true density from the
true positions, and records what the agents decided, as in-process decentralised runs record it.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from .base import OuterController, OuterDecision
from .euclidean import NetworkFigures
from .outer import outer_step


@dataclass
class Report:
    """One agent's outer step at state k, as it reported it (REPORT message)."""
    k: int
    setpoint: np.ndarray        # (2,)
    mass: float                 # its cell's mass (adaptive: under its estimate)
    centroid: np.ndarray        # (2,) the centroid it steers to (adaptive: under its estimate)
    view_centroid: np.ndarray   # (2,) its own cell's centroid under the known density
    pose_age: float             # mean age of the others' poses it used (NaN: it heard nobody)
    messages: tuple             # sent to it, lost, out of range (so far)
    missed: int                 # STATE messages it waited for in vain (so far): 0 in a faithful run
    a_hat: np.ndarray           # its estimate after its step (adaptive; the estimator's units)

    @classmethod
    def from_message(cls, msg):
        v = msg.values
        return cls(int(msg.k), np.array(v[0:2]), float(v[2]), np.array(v[3:5]), np.array(v[5:7]),
                   float(v[7]), tuple(int(c) for c in msg.counts[:3]), int(msg.counts[3]),
                   np.asarray(msg.estimate, float))


class ReportedController(OuterController):
    def __init__(self, region, density, comm_step, adaptive=None):
        """`adaptive`: the team's AdaptiveController, for the estimates' units and figures (its own
        estimator holds the estimates the agents reported)."""
        self.region, self.density, self.h = region, density, float(comm_step)
        self.adaptive = adaptive
        self.figures = NetworkFigures()
        self.messages = {}          # row -> its last reported counts
        self.missed = {}            # row -> its last reported count of STATE messages missed
        self.source = dict
        self.latest = False         # paced teams: each agent's newest report, whatever its state

    def listen(self, reports):
        """`reports()` -> {row: Report}: the agents' last reports (the transport's)."""
        self.source = reports

    def step(self, t, poses, alive):
        alive = np.asarray(alive, bool)
        n, k = len(alive), int(round(t / self.h))
        points = np.ascontiguousarray(poses[alive, :2])
        st = outer_step(points, self.region, self.density)
        reports = self.source()
        setpoints, masses = poses[:, :2].astype(float), np.zeros(n)
        centroids, view, age = np.full((n, 2), np.nan), np.full((n, 2), np.nan), np.full(n, np.nan)
        ad = self.adaptive
        for row in np.flatnonzero(alive):
            r = reports.get(int(row))
            if r is None or (r.k != k and not self.latest):
                continue                    # its report was lost: recorded as unknown
            setpoints[row], masses[row], centroids[row] = r.setpoint, r.mass, r.centroid
            view[row], age[row] = r.view_centroid, r.pose_age
            self.messages[int(row)], self.missed[int(row)] = r.messages, r.missed
            if ad is not None and r.a_hat.size == ad.m:
                ad.est.a_hat[row] = r.a_hat
        true_mom = st.moments
        true_centroid = np.where(np.isfinite(true_mom.centroid), true_mom.centroid, points)
        extras = {}
        if ad is not None:
            H_est = ad._cost_at(true_mom, centroids[alive], points)
            ad.cost_estimated.append(H_est)
            err = ad.est.parameter_error(ad.a_true, alive) * ad.unit
            if ad.error_initial is None:
                ad.error_initial = err
            extras = {"param_error": err, "H_estimated": H_est, "a_hat": ad.est.a_hat * ad.unit}
        error = np.full(n, np.nan)
        error[alive] = np.linalg.norm(view[alive] - true_centroid, axis=1)   # NaN: no report
        extras.update(self.figures.record(age, error))
        return OuterDecision(setpoints=setpoints, masses=masses, centroids=centroids, H=st.H,
                             H_centroid=st.H_centroid, cells=st.cells, extras=extras)

    @property
    def network_messages(self):
        """The messages sent to the agents, lost and out of range: the sum of their counts."""
        counts = np.sum(list(self.messages.values()), axis=0) if self.messages else np.zeros(3, int)
        return dict(zip(("sent", "lost", "out_of_range"), (int(c) for c in counts)))

    def summary(self):
        out = self.figures.summary(SimpleNamespace(messages=self.network_messages))
        out["states_missed"] = int(sum(self.missed.values()))     # each a departure from the model
        if self.adaptive is not None:
            timing = ("estimator_ms_per_comm_step", "adaptive_ms_per_outer_step")   # the agents'
            out = {**{k: v for k, v in self.adaptive.summary().items() if k not in timing}, **out}
        return out

    def artifacts(self):
        return {} if self.adaptive is None else self.adaptive.artifacts()
