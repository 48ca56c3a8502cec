"""A run directory as one `RunData` object for the figures: the arrays of results.reader, with
region, density and cells rebuilt from scenario.yaml through the scenario and geometry modules."""

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from hetcov.control.partition import cells_of
from hetcov.errors import HetcovError
from hetcov.geometry.arcs import outline_edges
from hetcov.geometry.cells import voronoi_cells
from hetcov.results.reader import read_run
from hetcov.scenario import load_scenario
from hetcov.scenario.load import region_and_density


@dataclass
class RunData:
    path: Path
    summary: dict
    scenario: dict                     # the resolved scenario.yaml
    events: list
    t: np.ndarray                      # (K,)
    positions: np.ndarray              # (K, n, 2)
    headings: np.ndarray               # (K, n)
    velocities: np.ndarray             # (K, n, 2)
    setpoints: np.ndarray              # (K, n, 2)
    masses: np.ndarray                 # (K, n)
    alive: np.ndarray                  # (K, n) bool: False from the step an agent was lost
    ids: np.ndarray                    # (n,)
    kinds: np.ndarray                  # (n,) str
    outer_t: np.ndarray                # (Ko,)
    H: np.ndarray                      # (Ko,)
    H_centroid: np.ndarray             # (Ko,)
    centroids: np.ndarray | None       # (Ko, n, 2) or None (csv fallback)
    extras: dict = field(default_factory=dict)   # the outer controller's series: param_error, a_hat, ...
    final_estimates: dict | None = None
    artifacts: dict = field(default_factory=dict)  # other *.npz of the outer controller, e.g. excursions
    source: str = "npz"                # "npz" | "csv"

    @property
    def name(self):
        return self.summary.get("name") or self.scenario.get("name") or self.path.name

    @property
    def n(self):
        return len(self.ids)

    @property
    def status(self):
        return self.summary.get("status", "interrupted" if not self.summary else "unknown")

    @property
    def is_adaptive(self):
        return "param_error" in self.extras or "a_hat" in self.extras

    @property
    def is_nonconvex(self):
        return "excursions" in self.artifacts or bool(self.scenario.get("nonconvex")) \
            or not self._region_obj.is_convex

    @cached_property
    def _scenario_obj(self):
        """The Scenario, or None where it cannot be rebuilt here (e.g. its FMUs are elsewhere)."""
        try:
            return load_scenario(self.path / "scenario.yaml")
        except (HetcovError, OSError, ValueError, KeyError, TypeError):
            return None

    @cached_property
    def _region_and_density(self):
        sc = self._scenario_obj
        if sc is not None:
            return sc.region, sc.density
        return region_and_density(self.scenario, self.path / "scenario.yaml")

    @property
    def _region_obj(self):
        return self._region_and_density[0]

    @property
    def region_geometry(self):
        """The hetcov.geometry Region (the cells and distances work on it)."""
        return self._region_obj

    @cached_property
    def region(self):
        """The region as a shapely polygon (holes included)."""
        return self._region_obj.polygon

    @cached_property
    def density(self):
        """phi(q): (k, 2) -> (k,), the true density as the run used it."""
        return self._region_and_density[1]

    @property
    def partition(self):
        """The run's partition (control.partition): voronoi, power, speed or adaptive-weights."""
        return (self.scenario.get("control") or {}).get("partition") or "voronoi"

    def partition_weights(self, t=None):
        """(n,) the partition's weights (power weights or speeds) at the last outer step at or
        before time t (default: the last), or None for Voronoi runs and runs that did not record them."""
        w = self.extras.get("partition_weights")
        if self.partition == "voronoi" or w is None or not len(w):
            return None
        w = np.asarray(w, float)
        k = len(w) - 1 if t is None or len(self.outer_t) != len(w) else \
            max(0, int(np.searchsorted(self.outer_t, t + 1e-9, side="right")) - 1)
        return w[k]

    def cells(self, points, t=None):
        """The run's cells of `points` (at time t, for the weights then) in the region: (E, 4)
        edges [x0, y0, x1, y1] (arcs as short chords of their circles) and (E,) owners. Rows with NaN
        (lost agents) get no cell; owners index the original rows."""
        points = np.asarray(points, float)
        ok = np.isfinite(points).all(axis=1)
        weights = self.partition_weights(t)
        if weights is not None:
            ok &= np.isfinite(weights)
        index = np.flatnonzero(ok)
        if weights is None:
            c = voronoi_cells(points[ok], self._region_obj)
            edges, owner = np.asarray(c.edges, float).reshape(-1, 4), np.asarray(c.owner, int)
        else:
            c = cells_of(self.partition, points[ok], weights[ok], self._region_obj)
            edges, owner = outline_edges(c)
        return edges, index[owner] if len(owner) else owner

    def basis_features(self):
        """(features(q) -> (k, m)) for adaptive runs, or None: from final_estimates.npz, else the density."""
        fe = self.final_estimates or {}
        if "centers" in fe and "sigma" in fe:
            centers = np.asarray(fe["centers"], float).reshape(-1, 2)
            sigma = float(np.asarray(fe["sigma"]).ravel()[0])
            constant_basis = float(np.asarray(fe.get("constant_basis", 0.0)).ravel()[0])

            def features(q):
                q = np.asarray(q, float).reshape(-1, 2)
                d2 = ((q[:, None, :] - centers[None]) ** 2).sum(-1)
                K = np.exp(-d2 / (2 * sigma**2)) / (2 * np.pi * sigma**2)
                if constant_basis:                      # the estimated constant's basis function
                    K = np.hstack([K, np.full((len(K), 1), constant_basis)])
                return K
            return features
        return getattr(self.density, "features", None)

    def frame_indices(self, count):
        """At most `count` indices into t, evenly spread, first and last included."""
        K = len(self.t)
        if K <= count:
            return np.arange(K)
        return np.unique(np.linspace(0, K - 1, count).round().astype(int))


def load_run(run_dir) -> RunData:
    return RunData(**read_run(run_dir))
