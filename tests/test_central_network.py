"""A centralised master over an imperfect network: it computes every cell from the poses that reached
it, and every agent steers to the newest setpoint that reached it (control.over_network)."""

from pathlib import Path

import numpy as np
import pytest

from hetcov.control.euclidean import EuclideanController
from hetcov.control.hearing import MASTER, Links, draws
from hetcov.control.over_network import CentralOverNetwork
from hetcov.cosim.master import run
from hetcov.density import Uniform
from hetcov.density.base import cell_moments
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.region import Region
from hetcov.scenario.load import load_scenario
from hetcov.scenario.schema import Network as NetworkSection

REPO = Path(__file__).resolve().parents[1]
THESIS = REPO / "configs" / "thesis"
H = 0.05


def _scene(n=9, seed=2):
    region = Region.from_preset("square")
    rng = np.random.default_rng(seed)
    poses = np.zeros((n, 5))
    poses[:, :2] = rng.uniform(0.5, 9.5, (n, 2))
    return region, Uniform().normalised(region), poses


def _walk(poses, steps, seed=3):
    """A pose sequence: every agent moves a little each step."""
    rng = np.random.default_rng(seed)
    out = [poses.copy()]
    for _ in range(steps):
        nxt = out[-1].copy()
        nxt[:, :2] = np.clip(nxt[:, :2] + rng.normal(0, 0.1, (len(poses), 2)), 0.1, 9.9)
        out.append(nxt)
    return out


def test_a_network_without_delay_or_loss_gives_the_centralised_decisions():
    region, density, poses = _scene()
    alive = np.ones(len(poses), bool)
    central = EuclideanController(region, density)
    relayed = CentralOverNetwork(region, density, len(poses), NetworkSection.parse({}), H)
    for k, p in enumerate(_walk(poses, 5)):
        a, b = central.step(k * H, p, alive), relayed.step(k * H, p, alive)
        assert np.array_equal(a.setpoints, b.setpoints) and np.array_equal(a.masses, b.masses)
        assert a.H == b.H and a.H_centroid == b.H_centroid
        assert np.nanmax(b.extras["pose_age"]) == 0.0 and np.nanmax(b.extras["cell_error"]) == 0.0


def test_a_delay_of_one_step_each_way_steers_by_the_poses_of_two_steps_ago():
    region, density, poses = _scene()
    n = len(poses)
    alive = np.ones(n, bool)
    relayed = CentralOverNetwork(region, density, n, NetworkSection.parse({"delay": H}), H)
    walk = _walk(poses, 6)
    for k, p in enumerate(walk):
        d = relayed.step(k * H, p, alive)
        if k == 0:      # nothing has reached the master yet: everybody holds still, nothing computed
            assert np.array_equal(d.setpoints, p[:, :2]) and np.all(d.masses == 0)
            assert np.all(np.isnan(d.extras["pose_age"]))
            continue
        assert np.allclose(d.extras["pose_age"], H)             # the master used the poses of k - 1
        mom = cell_moments(density, voronoi_cells(walk[k - 1][:, :2], region))
        assert np.allclose(d.extras["cell_error"],
                           np.linalg.norm(mom.centroid - cell_moments(
                               density, voronoi_cells(p[:, :2], region)).centroid, axis=1), atol=1e-12)
        if k == 1:      # its first setpoints are on their way
            assert np.array_equal(d.setpoints, p[:, :2])
            continue
        old = cell_moments(density, voronoi_cells(walk[k - 2][:, :2], region))
        assert np.allclose(d.setpoints, old.centroid, rtol=0, atol=1e-12)
        assert np.allclose(d.masses, old.mass, rtol=0, atol=1e-15)
        true = cell_moments(density, voronoi_cells(p[:, :2], region))   # the record: true positions
        assert d.H == pytest.approx(0.5 * float(np.sum(
            true.second[:, 0, 0] + true.second[:, 1, 1] - 2 * np.einsum("ij,ij->i", p[:, :2], true.first)
            + np.einsum("ij,ij->i", p[:, :2], p[:, :2]) * true.mass)), rel=1e-12)


def test_links_lose_what_the_draws_say_and_keep_the_newest_message():
    section = NetworkSection.parse({"loss": 0.3, "delay": 0.02, "jitter": 0.2, "seed": 7})
    n, steps = 40, 200
    up = Links(np.arange(n), np.full(n, MASTER), section)
    newest = np.full(n, -np.inf)
    for k in range(steps):
        t = k * H
        up.send(k, t, np.full((n, 1), float(k)), np.ones(n, bool))
        known, values, age = up.receive(t)
        # the same draws as any other process: what was sent, lost or arrives, link by link
        for j in range(k + 1):
            lost = draws(7, np.arange(n), MASTER, j, 0) < 0.3
            arrive = j * H + 0.02 + 0.2 * draws(7, np.arange(n), MASTER, j, 1)
            got = ~lost & (arrive <= t + 1e-9)
            newest = np.where(got & (j > newest), j, newest)
        held = np.isfinite(newest) & (t - newest * H <= section.max_age + 1e-9)
        assert np.array_equal(known, held)
        assert np.array_equal(values[known, 0], newest[known])
        assert np.allclose(age[known], t - newest[known] * H)
    assert up.messages["sent"] == n * steps
    assert abs(up.messages["lost"] / (n * steps) - 0.3) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("config, low, high", [("ch3_uniform_random.yaml", 0.985, 1.005),
                                               ("ch3_bimodal_random.yaml", 0.995, 1.005)])
def test_a_lossy_slow_network_still_converges_near_the_perfect_cost(tmp_path, config, low, high):
    """Measured: loss 0.2 and delay 0.1 s each way end at 0.9924 (uniform) and 1.0003 (bimodal) of
    the perfect network's final cost."""
    costs = {}
    for name, sets in (("perfect", []), ("lossy", ["network.delay=0.1", "network.loss=0.2"])):
        d = tmp_path / name
        summary = run(load_scenario(THESIS / config, sets, output_dir=d), d)
        assert summary["status"] == "converged"
        costs[name] = summary["cost_final"]
        ts = np.load(d / "timeseries.npz")
        if name == "lossy":
            assert 0.1 <= summary["pose_age_mean_s"] <= 0.2
            net = summary["network_messages"]
            assert abs(net["lost"] / net["sent"] - 0.2) < 0.02
            assert np.nanmax(ts["cell_error"][-1]) < 0.01   # at rest, stale poses are the true ones
        else:
            assert "pose_age" not in ts
    assert low <= costs["lossy"] / costs["perfect"] <= high
