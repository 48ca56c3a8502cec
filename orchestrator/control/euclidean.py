"""Exact Euclidean coverage (thesis Chapter 3): setpoints are the centroids of the bounded
Voronoi cells under the known density."""

import numpy as np

from .base import OuterController, OuterDecision, scatter_alive
from .outer import outer_step


class EuclideanController(OuterController):
    def __init__(self, region, density):
        self.region, self.density = region, density

    def step(self, t, poses, alive):
        points = poses[alive, :2]
        st = outer_step(points, self.region, self.density)
        centroids = scatter_alive(alive, st.centroid, np.nan)
        setpoints = np.where(np.isfinite(centroids), centroids, poses[:, :2])
        return OuterDecision(setpoints=setpoints, masses=scatter_alive(alive, st.mass, 0.0),
                             centroids=centroids, H=st.H, H_centroid=st.H_centroid, cells=st.cells)
