"""What the viewer's page draws under the agents, built once per run from its resolved scenario:
the region with its holes, the density as a heat-map image, the partition's outline function and,
for adaptive runs, the basis to draw an agent's estimated density with."""

import io

import numpy as np
from matplotlib import colormaps
from matplotlib.image import imsave

from hetcov.scenario.load import region_and_density
from hetcov.viz import style
from hetcov.viz.fields import raster

from hetcov.viz.outlines import outlines_for

HEAT_RES = 160           # heat-map pixels along the longer side
CMAP = "Purples"


def _flat(coords):
    return np.round(np.asarray(coords, float)[:, :2], 6).ravel().tolist()


def _png(Z, vmin, vmax, cmap=CMAP, light=(0.0, 1.0)):
    """Z (ny, nx), row 0 at the bottom, NaN transparent -> PNG bytes (row 0 at the top). Values
    vmin..vmax take the colour map's range `light` (a flat field its lower end)."""
    lo, hi = light
    if vmax > vmin:
        frac = lo + (hi - lo) * np.clip((np.nan_to_num(Z, nan=vmin) - vmin) / (vmax - vmin), 0, 1)
    else:
        frac = np.full(Z.shape, lo + 0.1 * (hi - lo))
    rgba = colormaps[cmap](frac)
    rgba[..., 3] = np.where(np.isfinite(Z), 1.0, 0.0)
    buf = io.BytesIO()
    imsave(buf, rgba[::-1], format="png")
    return buf.getvalue()


class Scene:
    def __init__(self, resolved, source, ids, kinds, name=None):
        """`resolved`: the run's resolved scenario (dict); `source`: its file, named in errors."""
        self.resolved = resolved
        self.region, self.density = region_and_density(resolved, source)
        self.ids = [int(i) for i in ids]
        self.kinds = [str(k) for k in kinds]
        self.name = name or resolved.get("name") or "run"
        self.outlines = outlines_for(resolved, self.region)
        timing = resolved.get("timing") or {}
        self.comm_step = float(timing.get("comm_step", 0.05))
        self.outer_every = max(1, int(round(float(timing.get("outer_period", self.comm_step))
                                            / self.comm_step)))
        self.nonconvex = not self.region.is_convex or bool(resolved.get("nonconvex"))
        X, Y, inside, _ = raster(self.region.polygon, HEAT_RES)
        self._inside = inside
        self._q = np.column_stack([X[inside], Y[inside]])
        self._heat = np.full(X.shape, np.nan)
        self._heat[inside] = np.asarray(self.density(self._q), float)
        dens = resolved.get("density") or {}
        adaptive = resolved.get("adaptive") or {}
        self.basis = None
        if adaptive.get("enabled") and dens.get("kind") == "basis":
            # estimates are in the units of density.weights: K(q)^T a_hat + constant
            self.basis = self.density.features(self._q)
            self._constant = float(dens.get("constant") or 0.0)
            self._weights = np.asarray(dens["weights"], float)

    def as_json(self):
        polygon = self.region.polygon
        rings = [_flat(polygon.exterior.coords)] + [_flat(r.coords) for r in polygon.interiors]
        blocked = polygon.envelope.difference(polygon)
        blocked = [_flat(p.exterior.coords) for p in style.polygons_of(blocked)
                   if p.area > 1e-9 * polygon.area]
        values = self._heat[np.isfinite(self._heat)]
        return {
            "name": self.name, "n": len(self.ids), "ids": self.ids, "kinds": self.kinds,
            "bounds": list(self.region.bounds), "rings": rings, "blocked": blocked,
            "density": {"min": float(values.min()), "max": float(values.max()),
                        "uniform": bool(np.ptp(values) <= 1e-12 * max(abs(values.max()), 1e-300))},
            "comm_step": self.comm_step, "outer_every": self.outer_every,
            "partition": (self.resolved.get("nonconvex") or {}).get("partition", "euclidean"),
            "nonconvex": self.nonconvex, "adaptive": self.basis is not None,
        }

    def density_png(self):
        values = self._heat[np.isfinite(self._heat)]
        return _png(self._heat, values.min(), values.max(), light=(0.02, 0.6))   # light under the agents

    def estimate_png(self, a_hat):
        """One agent's estimated density K(q)^T a_hat + constant (None: the true weights) as an
        image on its own scale (the shape decides the centroids), and its peak value."""
        Z = np.full(self._heat.shape, np.nan)
        a = self._weights if a_hat is None else np.asarray(a_hat, float)
        Z[self._inside] = self.basis @ a + self._constant
        peak = float(np.nanmax(Z))
        return _png(Z, 0.0, peak, "viridis"), peak

    def outside(self, points):
        """(n,) bool: agents outside the region (non-convex runs: the time-outside figures)."""
        p = np.asarray(points, float)
        ok = np.isfinite(p).all(axis=1)
        out = np.zeros(len(p), bool)
        out[ok] = ~self.region.contains(p[ok])
        return out
