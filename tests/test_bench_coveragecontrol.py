"""The optional side-by-side benchmark against CoverageControl: one skipped row with the reason where
the package is absent; where it is installed, the same scenario on both sides (its centroids within
its raster error of our exact ones)."""

import importlib.util

import numpy as np
import pytest

from hetcov.bench import coveragecontrol as cc
from hetcov.bench.runner import table


def test_skipped_with_the_reason_where_the_package_is_absent(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "coverage_control" else real(name, *a))
    rows = cc.run(quick=True)
    assert len(rows) == 1 and rows[0]["median_ms"] is None
    assert "coverage_control is not installed" in rows[0]["skipped"]
    assert "skipped: coverage_control is not installed (pip install 'hetcov[bench]')" in table(rows)


@pytest.mark.slow
def test_the_same_scenario_on_both_sides():
    if importlib.util.find_spec("coverage_control") is None:
        pytest.skip("coverage_control (optional, GPL-3.0) is not installed: pip install 'hetcov[bench]'")
    from hetcov.control.outer import outer_step

    core = cc.load_core()
    region, mix, robots = cc.scenario(12, seed=3)
    ours = outer_step(robots, region, mix)
    ctl, keep = cc.clairvoyant(core, mix, robots)
    ctl.ComputeActions()
    goals = np.array([np.asarray(g, float).ravel() for g in ctl.GetGoals()])
    gap = np.abs(goals - ours.centroid).max() / region.diameter
    assert 1e-7 < gap < 1e-3                 # its 1 m raster, not a different scenario
    np.testing.assert_allclose(np.asarray(keep[2].GetRobotPositions()), robots)
