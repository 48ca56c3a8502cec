"""make_density: the scenario's checked `density` section -> Density.

The section (hetcov.scenario.schema.Density, or anything with the same attributes) is taken as it
is: the scenario loader has checked every key. The one thing only the region can tell is whether the
density has mass inside it; that raises DensitySpecError naming the field.
"""

from __future__ import annotations

import numpy as np

from .basis import Basis
from .gaussian import GaussianMixture
from .uniform import Uniform


class DensitySpecError(ValueError):
    def __init__(self, field, message):
        self.field, self.message = field, message
        super().__init__(f"{field}: {message}")


def _covariance(component):
    if component.cov is not None:
        return np.asarray(component.cov, float)
    return float(component.sigma) ** 2 * np.eye(2)


def make_density(spec, region):
    """kind uniform (value), gaussian_mixture (components: weight, mean, sigma or cov) or basis
    (centers, sigma, weights, constant); normalised to integral 1 over the region if asked."""
    if spec.kind == "uniform":
        dens = Uniform(float(spec.value))
    elif spec.kind == "gaussian_mixture":
        comps = spec.components
        dens = GaussianMixture([float(c.weight) for c in comps], np.array([c.mean for c in comps], float),
                               np.array([_covariance(c) for c in comps]))
    elif spec.kind == "basis":
        dens = Basis(np.asarray(spec.centers, float), float(spec.sigma), [float(a) for a in spec.weights],
                     float(spec.constant))
    else:
        raise DensitySpecError("density.kind", f"unknown kind {spec.kind!r}")
    if spec.normalise:
        tot = dens.total(region)
        if not tot > 1e-300:
            raise DensitySpecError("density", f"no mass inside the region (integral {tot:g}); "
                                   "move the components into the region")
        dens = dens.scaled(1.0 / tot)
    return dens
