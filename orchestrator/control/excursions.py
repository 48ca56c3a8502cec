"""How far and how long agents leave a non-convex region, and the base of the controllers that report it.

`ExcursionMonitor` samples the agents' distance outside the region Q after every communication step:
time outside, largest excursion and the number of times an agent entered one of Q's holes, per agent
and in total, plus the series for excursions.npz. `MonitoredController` is the shared part of the
non-convex controllers (the heuristic and the geodesic one): it owns a monitor, runs the Euclidean
outer step of the live agents, and adds the geodesic cost of the final positions to the summary.
"""

from __future__ import annotations

import numpy as np
import shapely

from ..contracts import EXCURSIONS_FILE
from .base import OuterController
from .outer import geodesic_cost, outer_step

__all__ = ["ExcursionMonitor", "MonitoredController", "final_geodesic_cost"]


class ExcursionMonitor:
    """How long and how far each agent was outside the region, and how often it entered a hole.

    observe() after every communication step with the poses at the END of the step (the owning
    controller also observes the initial poses once, with h = 0, so the series lines up with
    agents.csv): an agent outside at that sample is counted outside for the whole step h
    (right-endpoint rule). A hole entry is a step whose straight swept segment meets the interior of
    one of the region's holes while the agent was not in that hole at the previous sample. Usable with
    any controller; the non-convex ones own one (`MonitoredController`)."""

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
        return {EXCURSIONS_FILE: self.monitor.timeseries()}


def final_geodesic_cost(monitor, region, density, resolution):
    """geodesic_cost of the last observed positions of the live agents (None before any step)."""
    if monitor.last_positions is None:
        return None
    alive = monitor.last_alive
    return geodesic_cost(monitor.last_positions[alive], region, density, resolution)
