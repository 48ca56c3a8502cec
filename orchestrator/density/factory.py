"""make_density: the scenario's `density` section -> Density.

    kind: uniform | gaussian_mixture | basis        (default uniform)
    normalise: true                                 (integral over the region = 1)
    components: [{weight: 1.0, mean: [x, y], sigma: s}  or  {..., cov: [[a, b], [b, c]]}]
    centers: [[x, y], ...]  sigma: s  weights: [...]  constant: 0.0       (basis)

Bad input raises DensitySpecError (a ValueError) whose `field` names the offending key
(e.g. "density.components[1].sigma"); str(error) is "field: message".
"""

from __future__ import annotations

import numpy as np

from .basis import Basis
from .gaussian import GaussianMixture
from .uniform import Uniform

KINDS = ("uniform", "gaussian_mixture", "basis")
KIND_KEYS = {   # the keys each kind reads; the scenario schema uses the same table
    "uniform": {"kind", "normalise", "value"},
    "gaussian_mixture": {"kind", "normalise", "components"},
    "basis": {"kind", "normalise", "centers", "sigma", "weights", "constant"},
}


class DensitySpecError(ValueError):
    def __init__(self, field, message):
        self.field, self.message = field, message
        super().__init__(f"{field}: {message}")


def _num(v, field, positive=False, nonneg=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise DensitySpecError(field, f"expected a finite number, got {v!r}")
    if positive and not v > 0:
        raise DensitySpecError(field, f"must be positive, got {v!r}")
    if nonneg and v < 0:
        raise DensitySpecError(field, f"must be non-negative, got {v!r}")
    return float(v)


def _vec(v, field, shape):
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != shape or not np.all(np.isfinite(arr)):
        want = "[x, y]" if shape == (2,) else "[[a, b], [b, c]]" if shape == (2, 2) else f"shape {shape}"
        raise DensitySpecError(field, f"expected {want}, got {v!r}")
    return arr


def make_density(spec, region):
    spec = {} if spec is None else spec
    if not isinstance(spec, dict):
        raise DensitySpecError("density", f"expected a mapping, got {type(spec).__name__}")
    kind = spec.get("kind", "uniform")
    if kind not in KINDS:
        raise DensitySpecError("density.kind", f"unknown kind {kind!r}; expected one of {', '.join(KINDS)}")
    for key in spec:
        if key not in KIND_KEYS[kind]:
            raise DensitySpecError(f"density.{key}", f"unknown key for kind {kind!r}; "
                                   f"allowed: {', '.join(sorted(KIND_KEYS[kind]))}")
    normalise = spec.get("normalise", True)
    if not isinstance(normalise, bool):
        raise DensitySpecError("density.normalise", f"expected true or false, got {normalise!r}")

    if kind == "uniform":
        dens = Uniform(_num(spec.get("value", 1.0), "density.value", positive=True))
    elif kind == "gaussian_mixture":
        comps = spec.get("components")
        if not isinstance(comps, list) or not comps:
            raise DensitySpecError("density.components", "expected a non-empty list of components")
        w, mu, cov = [], [], []
        for i, c in enumerate(comps):
            f = f"density.components[{i}]"
            if not isinstance(c, dict):
                raise DensitySpecError(f, "expected a mapping with weight, mean and sigma or cov")
            for key in c:
                if key not in ("weight", "mean", "sigma", "cov"):
                    raise DensitySpecError(f"{f}.{key}", "unknown key; allowed: weight, mean, sigma, cov")
            w.append(_num(c.get("weight", 1.0), f"{f}.weight", positive=True))
            if "mean" not in c:
                raise DensitySpecError(f"{f}.mean", "missing")
            mu.append(_vec(c["mean"], f"{f}.mean", (2,)))
            if ("sigma" in c) == ("cov" in c):
                raise DensitySpecError(f, "give exactly one of sigma or cov")
            if "sigma" in c:
                s = _num(c["sigma"], f"{f}.sigma", positive=True)
                cov.append(s * s * np.eye(2))
            else:
                C = _vec(c["cov"], f"{f}.cov", (2, 2))
                if abs(C[0, 1] - C[1, 0]) > 1e-12 * abs(C).max():
                    raise DensitySpecError(f"{f}.cov", "must be symmetric")
                if not np.all(np.linalg.eigvalsh(C) > 0):
                    raise DensitySpecError(f"{f}.cov", "must be positive definite")
                cov.append(C)
        dens = GaussianMixture(w, np.array(mu), np.array(cov))
    else:
        if "centers" not in spec:
            raise DensitySpecError("density.centers", "missing (list of [x, y])")
        try:
            centers = np.asarray(spec["centers"], dtype=float)
        except (TypeError, ValueError):
            centers = None
        if centers is None or centers.ndim != 2 or centers.shape[1] != 2 or len(centers) == 0 \
                or not np.all(np.isfinite(centers)):
            raise DensitySpecError("density.centers", f"expected a list of [x, y], got {spec['centers']!r}")
        if "sigma" not in spec:
            raise DensitySpecError("density.sigma", "missing")
        sigma = _num(spec["sigma"], "density.sigma", positive=True)
        if "weights" not in spec:
            raise DensitySpecError("density.weights", "missing (one per center)")
        wts = spec["weights"]
        if not isinstance(wts, list) or len(wts) != len(centers):
            raise DensitySpecError("density.weights", f"expected a list of {len(centers)} numbers "
                                   f"(one per center), got {wts!r}")
        a = [_num(v, f"density.weights[{i}]", nonneg=True) for i, v in enumerate(wts)]
        const = _num(spec.get("constant", 0.0), "density.constant", nonneg=True)
        if not (any(a) or const):
            raise DensitySpecError("density.weights", "all weights and the constant are zero")
        dens = Basis(centers, sigma, a, const)
    if normalise:
        tot = dens.total(region)
        if not tot > 1e-300:
            raise DensitySpecError("density", f"no mass inside the region (integral {tot:g}); "
                                   "move the components into the region")
        dens = dens.scaled(1.0 / tot)
    return dens
