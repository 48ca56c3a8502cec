"""The interface every outer-control method implements; the master knows only this."""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class OuterDecision:
    setpoints: np.ndarray      # (n, 2), held until the next outer step
    masses: np.ndarray         # (n,) cell masses: the double integrator's `mass` input
    centroids: np.ndarray      # (n, 2)
    H: float                   # cost at the agents' positions, true density, region only
    H_centroid: float          # the same at the centroids
    cells: object = None       # Cells, for plots; None for grid methods
    extras: dict = field(default_factory=dict)   # scalars -> outer.csv; arrays -> timeseries.npz


class OuterController:
    def step(self, t, poses, alive):
        raise NotImplementedError

    def observe(self, t, h, poses, alive):
        """Called after every communication step."""

    def summary(self):
        return {}

    def artifacts(self):
        return {}


def scatter_alive(alive, values, fill):
    """Expand per-alive-agent rows back to all n agents, `fill` for the lost ones."""
    values = np.asarray(values)
    out = np.full((alive.size,) + values.shape[1:], fill, dtype=float)
    out[alive] = values
    return out
