"""A 200-agent, 1201-step run: every figure and a 100-frame animation in bounded time."""

import json
import time

import numpy as np
import pytest
import yaml
from PIL import Image

from hetcov.viz.animate import animate_run
from hetcov.viz.plots import plot_run


def big_run(path, n=200, K=1201):
    rng = np.random.default_rng(0)
    path.mkdir()
    kinds = np.array(["single_integrator", "double_integrator", "unicycle"])[np.arange(n) % 3]
    goal = rng.uniform(0, 10, (n, 2))
    start = rng.uniform(0, 2, (n, 2))
    t = np.arange(K) * 0.05
    s = (1 - np.exp(-t / 8))[:, None, None]
    P = start[None] * (1 - s) + goal[None] * s + 0.05 * np.sin(t)[:, None, None]
    H = 5 * np.exp(-t / 8) + 0.1
    np.savez(path / "timeseries.npz", t=t, positions=P, headings=np.zeros((K, n)), velocities=np.gradient(P, axis=0),
             setpoints=P, masses=np.full((K, n), 1 / n), outer_t=t, H=H, H_centroid=0.9 * H,
             centroids=P, ids=np.arange(n), kinds=kinds)
    (path / "scenario.yaml").write_text(yaml.safe_dump({"name": "big", "region": {"preset": "square"},
                                                        "density": {"kind": "uniform", "normalise": True}}))
    (path / "summary.json").write_text(json.dumps({"name": "big", "status": "completed"}))
    return path


@pytest.mark.slow
def test_200_agents_plot_and_animate_in_bounded_time(tmp_path):
    run = big_run(tmp_path / "big")
    t0 = time.perf_counter()
    written = plot_run(run)
    t_plot = time.perf_counter() - t0
    t0 = time.perf_counter()
    gif = animate_run(run, frames=100, mp4=False)[0]
    t_anim = time.perf_counter() - t0
    print(f"200 agents x 1201 steps: plot {t_plot:.2f} s, 100-frame GIF {t_anim:.2f} s")
    assert len(written) == 5
    with Image.open(gif) as im:
        assert im.n_frames == 100
    assert t_plot < 20 and t_anim < 60
