"""Side by side with CoverageControl (KumarRobotics, `pip install 'hetcov[bench]'`, GPL-3.0, an
optional benchmark-only install): its CPU centroidal-Voronoi step `ClairvoyantCVT.ComputeActions`
against our exact outer step, on the same scenario (the same robots, the same 16 Gaussians in a
1024 x 1024 m world, its map at 1 m resolution and no truncation of the Gaussians).

CoverageControl's Python package imports torch at the top level; only its compiled core `_core` is
needed here, so that is loaded on its own. Its Voronoi step runs one OpenMP thread per robot (a
`num_threads(number of robots)` clause, whatever OMP_NUM_THREADS says), so on a machine with few
cores it oversubscribes them; ours is single-threaded. `error` = max over robots of |C - C_ref| /
region diameter with C_ref from an independent method (refined triangle quadrature, as in
bench/outer_step.py); `vs_exact` of the CoverageControl rows is the same against our exact
centroids. Skipped with the reason where the package is not installed."""

import importlib.machinery
import importlib.util
import os
from pathlib import Path

import numpy as np

from hetcov.bench.common import median_ms, row
from hetcov.bench.outer_step import reference_centroids, scene
from hetcov.bench.runner import table
from hetcov.control.outer import outer_step
from hetcov.density import GaussianMixture
from hetcov.geometry.region import Region

WORLD = 1024                    # metres; CoverageControl's map cells are 1 m
SIZES = (32, 128, 512)


class Unavailable(Exception):
    pass


def load_core():
    """CoverageControl's compiled module, without running the package's __init__ (torch)."""
    spec = importlib.util.find_spec("coverage_control")
    if spec is None or not spec.submodule_search_locations:
        raise Unavailable("coverage_control is not installed (pip install 'hetcov[bench]')")
    found = sorted(Path(spec.submodule_search_locations[0]).glob("_core*.so"))
    if not found:
        raise Unavailable(f"coverage_control has no compiled _core in {spec.submodule_search_locations[0]}")
    loader = importlib.machinery.ExtensionFileLoader("_core", str(found[0]))
    module = importlib.util.module_from_spec(importlib.util.spec_from_file_location("_core", found[0],
                                                                                     loader=loader))
    try:
        with _quiet():                  # its first CUDA query prints an error when there is no GPU
            loader.exec_module(module)
            module.CudaUtils.SetUseCuda(False)
    except Exception as exc:
        raise Unavailable(f"coverage_control's _core does not load: {exc}") from None
    return module


class _quiet:
    """Silence the process's stdout and stderr (C++ writes to the file descriptors directly)."""

    def __enter__(self):
        self.saved = [os.dup(1), os.dup(2)]
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.close(null)

    def __exit__(self, *exc):
        for fd, saved in zip((1, 2), self.saved):
            os.dup2(saved, fd)
            os.close(saved)


def scenario(n, seed=5):
    """(region, mixture, robots): bench/outer_step.py's 16 Gaussians scaled to the world."""
    _, dens = scene()
    mix = dens["mixture16"]
    k = WORLD / 10.0
    sigma = np.sqrt(mix.covs[:, 0, 0])
    world_mix = GaussianMixture(mix.weights, mix.means * k, sigma=sigma * k)
    region = Region.from_vertices([(0, 0), (WORLD, 0), (WORLD, WORLD), (0, WORLD)])
    robots = np.random.default_rng(seed).uniform(0.5, WORLD - 0.5, (n, 2))
    return region, world_mix, robots


def clairvoyant(core, mix, robots):
    """A ClairvoyantCVT on CoverageControl's own map of `mix`, robots held where they are, and what
    it refers to (it keeps a C++ reference to the CoverageSystem, which must stay alive)."""
    p = core.Parameters()
    p.pNumRobots = len(robots)
    p.pNumGaussianFeatures = len(mix.weights)
    p.pWorldMapSize = p.pRobotMapSize = WORLD
    p.pResolution = 1.0
    p.pTruncationBND = 1e3                     # no truncation: the same density as ours
    p.pUpdateRobotMap = p.pUpdateSensorView = False
    idf = core.WorldIDF(p)
    for mean, var, w in zip(mix.means, mix.covs[:, 0, 0], mix.weights):
        idf.AddNormalDistribution(core.BivariateNormalDistribution(
            core.Point2(float(mean[0]), float(mean[1])), float(np.sqrt(var)), float(w)))
    idf.GenerateMap()
    env = core.CoverageSystem(p, idf, core.PointVector([core.Point2(float(x), float(y)) for x, y in robots]))
    return core.ClairvoyantCVT(p, env), (p, idf, env)


def run(quick=False):
    try:
        core = load_core()
    except Unavailable as exc:
        return [row("coveragecontrol", 0, "ClairvoyantCVT", None, skipped=str(exc))]
    rows = []
    repeat = 3 if quick else 7
    for n in ((32,) if quick else SIZES):
        region, mix, robots = scenario(n)
        ours = outer_step(robots, region, mix)
        ref = reference_centroids(ours.cells, "mixture16", mix)
        ok = np.isfinite(ref[:, 0])
        diam = region.diameter
        t_ours = median_ms(lambda: outer_step(robots, region, mix), repeat=repeat)
        rows.append(row("coveragecontrol", n, "hetcov exact outer step", t_ours,
                        float(np.max(np.abs(ours.centroid[ok] - ref[ok]))) / diam))
        ctl, keep = clairvoyant(core, mix, robots)
        t_cc = median_ms(ctl.ComputeActions, repeat=repeat, min_time=0.0)
        goals = np.array([np.asarray(g, float).ravel() for g in ctl.GetGoals()])
        rows.append(row("coveragecontrol", n, "CoverageControl ClairvoyantCVT", t_cc,
                        float(np.max(np.abs(goals[ok] - ref[ok]))) / diam,
                        vs_exact=float(np.max(np.abs(goals - ours.centroid))) / diam,
                        threads=f"{n} OpenMP threads on {os.cpu_count()} cores", speedup=t_cc / t_ours))
        del ctl, keep
    return rows


if __name__ == "__main__":
    print(table(run(quick=True)))
