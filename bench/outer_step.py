"""Outer step (cells, mass, centroid, H, H_centroid) for N = 15 ... 2000 agents in the square,
uniform and a 16-component Gaussian mixture: our exact method against a raster method
(nearest-agent labelling of a 1024 x 1024 pixel grid with cKDTree, the density pre-rasterised,
as grid-based tools do). `error` = max over agents of |C - C_ref| / region diameter, with C_ref
from an independent method: shapely polygon centroids (uniform) or high-order triangle
quadrature of the mixture (order 14 collapsed Gauss-Legendre on every fan triangle, refined)."""

import numpy as np
from scipy.spatial import cKDTree

from hetcov.bench.common import median_ms, row
from hetcov.bench.runner import table
from hetcov.control.outer import outer_step
from hetcov.density import GaussianMixture, Uniform
from hetcov.geometry import quadrature
from hetcov.geometry.region import Region

SIZES = (15, 32, 128, 512, 2000)
GRID = 1024
FLOORS_MS = {(128, "mixture16"): 6.0, (2000, "mixture16"): 25.0}


def scene(seed=11):

    region = Region.from_preset("square")
    rng = np.random.default_rng(seed)
    mix = GaussianMixture(rng.uniform(0.5, 1.5, 16), rng.uniform(1, 9, (16, 2)),
                          sigma=rng.uniform(0.8, 2.0, 16)).normalised(region)
    return region, {"uniform": Uniform().normalised(region), "mixture16": mix}


def reference_centroids(cells, kind, density):
    import shapely

    if kind == "uniform":
        geoms = cells.geometries()
        c = shapely.get_coordinates(shapely.centroid(np.array(geoms, dtype=object)))
        return c
    refine = 2 if cells.n <= 128 else 1
    return quadrature.integrate(density, cells, order=14, refine=refine).centroid


class Raster:
    """Nearest-agent labelling of pixel centres; density values pre-computed once."""

    def __init__(self, region, density, grid=GRID):
        xmin, ymin, xmax, ymax = region.bounds
        xs = xmin + (np.arange(grid) + 0.5) * (xmax - xmin) / grid
        ys = ymin + (np.arange(grid) + 0.5) * (ymax - ymin) / grid
        X, Y = np.meshgrid(xs, ys)
        q = np.stack([X.ravel(), Y.ravel()], axis=1)
        inside = region.contains(q)
        self.q = q[inside]
        self.w = density(self.q) * ((xmax - xmin) * (ymax - ymin) / grid ** 2)
        self.wq = self.w[:, None] * self.q
        self.wqq = self.w * np.einsum("ij,ij->i", self.q, self.q)

    def step(self, p):
        lab = cKDTree(p).query(self.q)[1]
        n = len(p)
        M = np.bincount(lab, self.w, minlength=n)
        L = np.stack([np.bincount(lab, self.wq[:, 0], minlength=n),
                      np.bincount(lab, self.wq[:, 1], minlength=n)], axis=1)
        trS = np.bincount(lab, self.wqq, minlength=n)
        C = L / M[:, None]
        H = 0.5 * np.sum(trS - 2 * np.einsum("ij,ij->i", p, L) + np.einsum("ij,ij->i", p, p) * M)
        Hc = 0.5 * np.sum(trS - np.einsum("ij,ij->i", L, C))
        return M, C, H, Hc


def run(quick=False):

    region, dens = scene()
    sizes = (15, 128, 2000) if quick else SIZES
    repeat = 3 if quick else 7
    rows = []
    rng = np.random.default_rng(5)
    rasters = {k: Raster(region, d) for k, d in dens.items()}
    for n in sizes:
        p = rng.uniform(0, 10, (n, 2))
        for kind, d in dens.items():
            st = outer_step(p, region, d)
            ref = reference_centroids(st.cells, kind, d)
            ok = np.isfinite(ref[:, 0])
            err = float(np.max(np.abs(st.centroid[ok] - ref[ok]))) / region.diameter
            t = median_ms(lambda: outer_step(p, region, d), repeat=repeat)
            floor = FLOORS_MS.get((n, kind))
            extra = {} if floor is None else {"floor_ms": floor, "within_floor": bool(t <= floor)}
            rows.append(row("outer_step", n, f"exact {kind}", t, err, **extra))
            ras = rasters[kind]
            _, C, _, _ = ras.step(p)
            rerr = float(np.nanmax(np.abs(C[ok] - ref[ok]))) / region.diameter
            t = median_ms(lambda: ras.step(p), repeat=max(1, repeat // 2), min_time=0.0)
            rows.append(row("outer_step", n, f"raster{GRID} {kind}", t, rerr))
    return rows


if __name__ == "__main__":
    print(table(run()))
