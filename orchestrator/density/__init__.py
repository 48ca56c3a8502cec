"""Importance densities over the region: exact cell moments for every kind."""

from .base import Density, QuadratureDensity, Sum, cell_moments, region_cells
from .basis import Basis
from .factory import DensitySpecError, make_density
from .gaussian import GaussianMixture
from .uniform import Uniform, constant_value

__all__ = ["Density", "Uniform", "GaussianMixture", "Basis", "Sum", "QuadratureDensity",
           "make_density", "DensitySpecError", "region_cells", "cell_moments", "constant_value"]
