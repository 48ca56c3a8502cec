"""Adaptive coverage with a finite communication range: every agent learns from its own limited-range
cell V_i ∩ Q ∩ B(p_i, range/2), whose basis moments are the chords' polygon in closed form plus the
arcs' caps by Gauss-Legendre (density.basis, density.gaussian)."""

from pathlib import Path

import numpy as np
import pytest

from hetcov.cosim.master import run
from hetcov.density.basis import Basis
from hetcov.density.base import cell_moments
from hetcov.geometry.arcs import quadrature_cap_moments, scatter_caps
from hetcov.geometry.limited import limited_voronoi_cells
from hetcov.geometry.region import Region
from hetcov.scenario.load import load_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "configs" / "examples"


def _team(seed=4, n=12):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.5, 9.5, (n, 2))


def _basis():
    rng = np.random.default_rng(9)
    return Basis(rng.uniform(0, 10, (6, 2)), 1.3, rng.uniform(0.5, 2.0, 6), constant=0.01)


@pytest.mark.parametrize("radius", [1.0, 1.7, 2.5])
def test_basis_moments_over_limited_cells_agree_with_an_independent_cap_rule(radius):
    region, basis = Region.from_preset("square"), _basis()
    cells = limited_voronoi_cells(_team(), region, radius)
    assert len(cells.arcs)
    M, L = basis.component_moments(cells)
    # the same polygon part, the caps by one 24 x 24 Gauss-Legendre panel per cap for each function
    chords = basis.component_moments(cells.chord_cells())
    for j in range(basis.m):
        def kernel(q, j=j):
            return basis.features(q)[:, j]
        caps = scatter_caps(cells, quadrature_cap_moments(cells.arcs, kernel, np.inf, 24))
        assert np.allclose(M[:, j], chords[0][:, j] + caps.mass, rtol=0, atol=1e-13)
        assert np.allclose(L[:, j], chords[1][:, j] + caps.first, rtol=0, atol=1e-12)
    # and the weighted sum is the density's own moments (its caps summed before the quadrature)
    mom = cell_moments(Basis(basis.centers, basis.sigma, basis.a), cells)
    assert np.allclose(M @ basis.a, mom.mass, rtol=1e-13, atol=1e-16)
    assert np.allclose(np.einsum("imk,m->ik", L, basis.a), mom.first, rtol=1e-13, atol=1e-15)


def test_a_range_wider_than_the_region_learns_as_the_unlimited_run(tmp_path):
    out = {}
    for name, sets in (("unlimited", []), ("wide", ["network.range=40"])):
        d = tmp_path / name
        sc = load_scenario(EXAMPLES / "ch4_adaptive_consensus.yaml",
                           ["control.architecture=decentralised", "timing.stop_time=100", *sets],
                           output_dir=d)
        out[name] = (run(sc, d), np.load(d / "final_estimates.npz")["a_hat"], dict(np.load(d / "timeseries.npz")))
    (a, ea, ta), (b, eb, tb) = out["unlimited"], out["wide"]
    assert np.abs(ta["positions"] - tb["positions"]).max() <= 1e-9
    assert abs(a["cost_final"] - b["cost_final"]) <= 1e-10
    assert np.abs(ea - eb).max() <= 1e-7 * np.abs(ea).max()


@pytest.mark.slow
def test_agent_processes_with_a_range_learn_as_the_in_process_team(tmp_path):
    """Over zenoh every agent process computes its limited-range cell and its estimate itself."""
    out = {}
    for transport in ("inprocess", "zenoh"):
        d = tmp_path / transport
        sc = load_scenario(EXAMPLES / "ch4_adaptive_consensus.yaml",
                           ["control.architecture=decentralised", "network.range=4", "timing.stop_time=60",
                            f"transport.kind={transport}"], output_dir=d)
        summary = run(sc, d)
        assert summary["status"] == "completed" and not summary.get("agents_lost")
        out[transport] = (np.load(d / "timeseries.npz")["positions"], np.load(d / "final_estimates.npz")["a_hat"])
    assert np.array_equal(out["inprocess"][0], out["zenoh"][0])
    assert np.array_equal(out["inprocess"][1], out["zenoh"][1])
