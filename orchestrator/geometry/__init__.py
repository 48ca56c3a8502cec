"""Pure geometry: regions, clipped Voronoi cells, boundary-sum moments, quadrature, distances to the
boundary and geodesic distances."""

from .cells import Cells, voronoi_cells
from .moments import Moments
from .region import Region

__all__ = ["Region", "Cells", "voronoi_cells", "Moments"]
