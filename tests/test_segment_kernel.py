"""The C kernel of the Gaussian boundary terms (geometry/segment_basis.c) against the numpy path it
replaces: the same operations, so the same numbers to within a rounding of the node sums; and without
a C compiler the numpy path runs."""

import numpy as np
import pytest

from hetcov.density import GaussianMixture
from hetcov.geometry import moments as M
from hetcov.geometry import segment_kernel
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.region import Region


def _rows(native, segments, means, covs, monkeypatch):
    monkeypatch.setattr(M, "NATIVE", native)
    return M._segment_rows(segments, means, covs)


def _hard_segments(rng, means):
    """Ordinary pieces, pieces through or next to a mean (h = 0, the Owen's T pairs), long ones,
    zero-length ones, far tails beyond the cutoff and pieces ending at a mean."""
    a = rng.uniform(-2, 12, (300, 2))
    b = a + rng.normal(0, 0.3, (300, 2))
    through = means[rng.integers(0, len(means), 40)]
    d = rng.normal(0, 1, (40, 2))
    long_a, long_b = rng.uniform(-5, 15, (40, 2)), rng.uniform(-5, 15, (40, 2))
    same = rng.uniform(0, 10, (10, 2))
    far = np.array([[80.0, 80.0], [81.0, 80.5]])
    segs = np.concatenate([
        np.hstack([a, b]),
        np.hstack([through - d, through + d]),                      # through the mean
        np.hstack([through - d + 1e-9, through + d + 1e-9]),        # next to it
        np.hstack([long_a, long_b]),
        np.hstack([same, same]),
        np.hstack([far[:1], far[1:]]),
        np.hstack([through[:10], through[:10] + d[:10]]),           # from the mean
    ])
    return segs


def test_the_kernel_computes_what_numpy_computes(monkeypatch):
    assert segment_kernel.kernel() is not None, segment_kernel.unavailable()
    rng = np.random.default_rng(3)
    means = rng.uniform(0, 10, (7, 2))
    A = rng.normal(0, 1, (7, 2, 2))
    covs = np.einsum("kij,klj->kil", A, A) + 0.2 * np.eye(2)        # anisotropic
    segs = _hard_segments(rng, means)
    fast = _rows(True, segs, means, covs, monkeypatch)
    slow = _rows(False, segs, means, covs, monkeypatch)
    assert np.all(np.isfinite(fast))
    scale = np.abs(slow).max(axis=(1, 2), keepdims=True)
    assert np.abs(fast - slow).max() <= 1e-15 * scale.max()
    rel = np.abs(fast - slow) / np.maximum(np.abs(slow), 1e-300)
    assert np.median(rel) == 0.0 and np.quantile(rel[slow != 0], 0.99) <= 1e-14
    assert np.all(fast[:, -11] == 0)                                # the far tail
    assert np.all(fast[:, 420:430] == 0)                            # zero length


@pytest.mark.parametrize("n", [15, 400])
def test_moments_by_the_kernel_equal_the_numpy_moments(monkeypatch, n):
    region = Region.from_preset("square")
    rng = np.random.default_rng(n)
    mix = GaussianMixture(rng.uniform(0.5, 1.5, 16), rng.uniform(1, 9, (16, 2)),
                          sigma=rng.uniform(0.8, 2.0, 16)).normalised(region)
    cells = voronoi_cells(rng.uniform(0, 10, (n, 2)), region)
    monkeypatch.setattr(M, "NATIVE", True)
    a = mix.moments(cells)
    monkeypatch.setattr(M, "NATIVE", False)
    b = mix.moments(cells)
    assert np.allclose(a.mass, b.mass, rtol=1e-13, atol=1e-17)
    assert np.nanmax(np.abs(a.centroid - b.centroid)) <= 1e-13 * region.diameter
    assert np.allclose(a.second, b.second, rtol=1e-13, atol=1e-16)


def test_without_a_compiler_the_numpy_path_gives_the_moments(monkeypatch, tmp_path):
    monkeypatch.setattr(segment_kernel, "_state", {})
    monkeypatch.setenv("HETCOV_CACHE", str(tmp_path))               # nothing compiled there yet
    monkeypatch.setenv("CC", "no-such-compiler-hetcov")
    assert segment_kernel.kernel() is None
    assert "no-such-compiler-hetcov" in segment_kernel.unavailable()
    region = Region.from_preset("square")
    mix = GaussianMixture([1.0, 2.0], [[3, 3], [7, 6]], sigma=[1.0, 1.5]).normalised(region)
    cells = voronoi_cells(np.random.default_rng(1).uniform(0, 10, (30, 2)), region)
    assert abs(mix.moments(cells).mass.sum() - 1.0) < 1e-13
    assert not any(tmp_path.rglob("*.so"))
