"""Decentralised coverage in-process: every agent computes its own cell from the poses it heard.
With a perfect network (no delay, no loss, unlimited range) a decentralised run is the centralised
run; the network model's draws are reproducible and do what the section says."""

from pathlib import Path

import numpy as np
import pytest

from hetcov.control.hearing import Network, Perfect, draws
from hetcov.control.local import local_cells
from hetcov.cosim.master import run
from hetcov.density.base import cell_moments
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.limited import limited_voronoi_cells
from hetcov.scenario.load import load_scenario
from hetcov.scenario.schema import Network as NetworkSection

REPO = Path(__file__).resolve().parents[1]
THESIS = REPO / "configs" / "thesis"
EXAMPLES = REPO / "configs" / "examples"


def _pair(tmp_path, config, *sets):
    out = {}
    for arch in ("centralised", "decentralised"):
        d = tmp_path / arch
        sc = load_scenario(config, [f"control.architecture={arch}", *sets], output_dir=d)
        summary = run(sc, d)
        out[arch] = (summary, dict(np.load(d / "timeseries.npz")), d)
    return out


def _final(summary):
    return np.array([a["final_position"] for a in summary["agents"]])


@pytest.mark.slow
@pytest.mark.parametrize("config", ["ch3_uniform_random.yaml", "ch3_bimodal_random.yaml"])
def test_perfect_network_is_the_centralised_run(tmp_path, config):
    runs = _pair(tmp_path, THESIS / config)
    (a, ta, _), (b, tb, _) = runs["centralised"], runs["decentralised"]
    assert a["status"] == b["status"] == "converged" and a["steps"] == b["steps"]
    assert np.abs(_final(a) - _final(b)).max() <= 1e-9
    assert abs(a["cost_final"] - b["cost_final"]) <= 1e-9
    assert np.abs(ta["H"] - tb["H"]).max() <= 1e-9
    assert np.abs(ta["positions"] - tb["positions"]).max() <= 1e-9
    # the decentralised record says what every agent used: fresh poses, its true cell
    assert np.nanmax(tb["pose_age"]) == 0.0 and np.nanmax(tb["cell_error"]) <= 1e-12
    assert "pose_age" not in ta


@pytest.mark.slow
def test_adaptive_consensus_decentralised_is_the_centralised_run(tmp_path):
    runs = _pair(tmp_path, EXAMPLES / "ch4_adaptive_consensus.yaml", "timing.stop_time=300")
    (a, ta, da), (b, tb, db) = runs["centralised"], runs["decentralised"]
    assert a["steps"] == b["steps"] == 6000
    assert np.abs(_final(a) - _final(b)).max() <= 1e-9
    assert abs(a["cost_final"] - b["cost_final"]) <= 1e-9
    ea, eb = (np.load(d / "final_estimates.npz")["a_hat"] for d in (da, db))
    assert ea.shape == (15, 10) and np.abs(ea - eb).max() <= 1e-9
    assert np.abs(ta["a_hat"] - tb["a_hat"]).max() <= 1e-9        # every a_hat_i at every outer step
    assert np.ptp(ea[:, 0]) > 0                                     # the agents' estimates differ
    assert abs(a["parameter_error_final"] - b["parameter_error_final"]) <= 1e-9


def test_draws_are_a_function_of_their_key():
    keys = (7, np.arange(50)[:, None], np.arange(50)[None, :], 3, 0)
    u = draws(*keys)
    assert u.shape == (50, 50) and np.array_equal(u, draws(*keys))
    assert u.min() >= 0 and u.max() < 1
    assert abs(u.mean() - 0.5) < 0.02 and abs(u.var() - 1 / 12) < 0.01
    assert not np.array_equal(u, draws(8, *keys[1:]))              # the seed
    assert not np.array_equal(u, draws(7, keys[1], keys[2], 4, 0))  # the step
    assert not np.array_equal(u, draws(7, keys[1], keys[2], 3, 1))  # the stream
    assert not np.allclose(u, u.T)                                  # the direction of the link
    assert draws(7, 2, 5, 3, 0) == u[2, 5]                         # one draw alone is the same


def _net(n, **kw):
    return Network(n, NetworkSection.parse(kw))


def _poses(points):
    p = np.zeros((len(points), 5))
    p[:, :2] = points
    return p


def test_delay_and_jitter_deliver_at_send_time_plus_their_draw():
    n, h = 3, 0.05
    net = _net(n, delay=0.1, jitter=0.04, seed=5)
    alive = np.ones(n, bool)
    for k in range(12):
        net.send(k, k * h, _poses(np.full((n, 2), float(k))), alive)
    arrivals = 0.1 + 0.04 * draws(5, np.arange(n)[None, :], np.arange(n)[:, None], 0, 1)
    for k in range(12):
        t = k * h
        v = net.views(t)
        # what i holds of j: the newest message whose arrival is due
        for i in range(n):
            for j in range(n):
                if i == j:
                    assert v.points[i, i, 0] == k and v.age[i, i] == 0
                    continue
                due = [m for m in range(k + 1)
                       if m * h + 0.1 + 0.04 * draws(5, j, i, m, 1) <= t + 1e-9]
                if due:
                    assert v.points[i, j, 0] == max(due)
                    assert v.age[i, j] == pytest.approx(t - max(due) * h)
                else:
                    assert not v.known[i, j]
    assert arrivals.shape == (n, n)


def test_loss_drops_its_share_and_range_cuts_far_links():
    n = 20
    net = _net(n, loss=0.2, seed=1)
    alive = np.ones(n, bool)
    for k in range(200):
        net.send(k, 0.05 * k, _poses(np.zeros((n, 2))), alive)
    assert net.messages["lost"] / net.messages["sent"] == pytest.approx(0.2, abs=0.01)
    far = _net(3, range=2.0)
    far.send(0, 0.0, _poses([[0, 0], [1.5, 0], [3.5, 0]]), np.ones(3, bool))
    v = far.views(0.0)
    assert v.known.tolist() == [[True, True, False], [True, True, True], [False, True, True]]


def test_a_late_old_message_does_not_replace_a_newer_one_and_old_poses_are_forgotten():
    net = _net(2, delay=0.0, jitter=0.3, seed=3, max_age=0.5)
    alive = np.ones(2, bool)
    # find a step whose message to agent 0 is slower than the next step's
    d = 0.3 * draws(3, 1, 0, np.arange(100), 1)
    k = int(np.flatnonzero(d[:-1] > d[1:] + 0.1)[0])
    net.send(k, k * 0.1, _poses([[0, 0], [1, k]]), alive)
    net.send(k + 1, (k + 1) * 0.1, _poses([[0, 0], [1, k + 1]]), alive)
    v = net.views((k + 1) * 0.1 + 0.3)
    assert v.points[0, 1, 1] == k + 1
    assert v.known[0, 1] and not net.views((k + 1) * 0.1 + 0.9).known[0, 1]


def test_limited_cell_from_the_agents_heard_is_the_limited_cell_of_the_team():
    sc = load_scenario(THESIS / "ch3_bimodal_random.yaml")
    p, alive = sc.initial_poses, np.ones(15, bool)
    net = Perfect()
    net.send(0, 0.0, p, alive)
    for r in (1.0, 2.5):
        loc = local_cells(net.views(0.0), alive, sc.region, sc.density, r)
        full = cell_moments(sc.density, limited_voronoi_cells(p[:, :2], sc.region, r))
        assert np.abs(loc.mass - full.mass).max() <= 1e-12
        c = np.where(np.isfinite(full.centroid), full.centroid, p[:, :2])
        assert np.abs(loc.centroid - c).max() <= 1e-12
    # unlimited: one diagram, the team's Voronoi cells
    loc = local_cells(net.views(0.0), alive, sc.region, sc.density)
    assert len(loc.diagrams) == 1
    full = cell_moments(sc.density, voronoi_cells(p[:, :2], sc.region))
    assert np.array_equal(loc.mass, full.mass)


def test_a_cell_that_is_a_whole_disk_has_its_moments():
    """An agent alone, its disk inside the region: a cell of one arc and no segments."""
    sc = load_scenario(THESIS / "ch3_bimodal_random.yaml")
    p = np.array([[5.0, 5.0], [9.5, 9.5]])
    mom = cell_moments(sc.density, limited_voronoi_cells(p, sc.region, 1.0))
    g = np.linspace(4.0, 6.0, 1601)
    x, y = np.meshgrid(0.5 * (g[1:] + g[:-1]), 0.5 * (g[1:] + g[:-1]))
    inside = (x - 5) ** 2 + (y - 5) ** 2 <= 1.0
    q = np.column_stack([x[inside], y[inside]])
    w = sc.density(q) * (g[1] - g[0]) ** 2
    assert mom.mass[0] == pytest.approx(w.sum(), rel=2e-3)
    assert mom.centroid[0] == pytest.approx((w[:, None] * q).sum(0) / w.sum(), abs=1e-3)


@pytest.mark.slow
def test_limited_range_and_a_lossy_late_network_cost_what_was_measured(tmp_path):
    """ch3_uniform_random: the converged cells are 3.3 to 4.0 m across. Measured: range 3 m
    (cells of radius 1.5 m) ends 2.0 % above the unlimited cost; loss 0.2 with delay 0.1 s and
    jitter 0.05 s 0.07 % below it (another local minimum)."""
    config = THESIS / "ch3_uniform_random.yaml"
    free = run(load_scenario(config, ["control.architecture=decentralised"]), None)
    near = run(load_scenario(config, ["control.architecture=decentralised", "network.range=3"]), None)
    lossy = run(load_scenario(config, ["control.architecture=decentralised", "network.loss=0.2",
                                       "network.delay=0.1", "network.jitter=0.05"]), None)
    assert free["status"] == near["status"] == lossy["status"] == "converged"
    assert 1.01 < near["cost_final"] / free["cost_final"] < 1.03
    assert abs(lossy["cost_final"] / free["cost_final"] - 1) < 0.005
    m = lossy["network_messages"]
    assert m["lost"] / m["sent"] == pytest.approx(0.2, abs=0.01) and m["out_of_range"] == 0
    assert 0.1 < lossy["pose_age_mean_s"] < 0.2                   # delay + mean jitter + losses
    assert free["pose_age_mean_s"] == 0.0 and free["cell_error_final"] <= 1e-12
    assert near["network_messages"]["out_of_range"] > 0
    assert near["cell_error_final"] > 0.01                        # its disk is not its true cell


def test_plot_draws_pose_age_and_cell_error_and_compare_names_the_network(tmp_path):
    from hetcov.viz.compare import compare_runs
    from hetcov.viz.plots import plot_run

    config = THESIS / "ch3_uniform_random.yaml"
    sets = ["timing.stop_time=1", "control.architecture=decentralised", "network.loss=0.2",
            "network.delay=0.1"]
    run(load_scenario(config, sets, output_dir=tmp_path / "dec"), tmp_path / "dec")
    run(load_scenario(config, ["timing.stop_time=1"], output_dir=tmp_path / "cen"), tmp_path / "cen")
    data = np.load(tmp_path / "dec" / "timeseries.npz")
    assert data["pose_age"].shape == data["cell_error"].shape == (21, 15)
    assert np.isnan(data["pose_age"][0]).all()                       # at t = 0 nobody was heard yet
    assert np.nanmin(data["pose_age"][5:]) >= 0.1 - 1e-9              # nothing arrives sooner than the delay
    header = (tmp_path / "dec" / "outer.csv").read_text().splitlines()[0]
    assert header.endswith("pose_age_max,cell_error_max")
    names = [p.name for p in plot_run(tmp_path / "dec", tmp_path / "plots_dec")]
    assert "network.png" in names
    assert "network.png" not in [p.name for p in plot_run(tmp_path / "cen", tmp_path / "plots_cen")]
    text, _ = compare_runs([tmp_path / "cen", tmp_path / "dec"], tmp_path / "cmp",
                           "run,architecture,network,pose_age_mean_s")
    assert "| centralised" in text and "| decentralised | loss 0.2, delay 0.1" in text


def test_the_bench_rows_agree_with_the_team_cells():
    from hetcov.bench import decentralised

    rows = decentralised.step_rows(quick=True)
    assert [r["n"] for r in rows] == [15, 15, 15, 60, 60, 60]
    assert all(r["error"] <= 1e-12 and r["median_ms"] > 0 for r in rows)
    region = decentralised.scene()[0]
    rows = decentralised.agent_rows(region, repeat=1)
    assert [(r["n"], r["method"]) for r in rows] == [
        (15, "master's central step (uniform)"), (15, "one agent process's step"),
        (60, "master's central step (uniform)"), (60, "one agent process's step")]
    assert all(r["median_ms"] > 0 for r in rows) and rows[1]["error"] == rows[3]["error"] == 0.0


def test_consensus_over_heard_estimates_is_the_law_over_pairs_when_they_are_current():
    from hetcov.control.estimator import AdaptiveEstimator

    rng = np.random.default_rng(3)
    n, m = 6, 4
    pairs = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [0, 5], [1, 4]])
    W = np.zeros((n, n))
    W[pairs[:, 0], pairs[:, 1]] = W[pairs[:, 1], pairs[:, 0]] = 1.0
    args = (rng.uniform(0, 1, (n, m)), rng.uniform(0, 1, n), rng.normal(size=(n, m, 2)),
            rng.normal(size=(n, 2)))
    a0 = rng.uniform(0.2, 2.0, (n, m))
    one, two, stale = (AdaptiveEstimator(n, m, a0, 0.1, gamma_a=2.0, Gamma=0.05, zeta=3.0,
                                         memory="instantaneous") for _ in range(3))
    assert one.step(0.0, 0.05, *args, neighbours=pairs) == 1
    two.step(0.0, 0.05, *args, heard=(W, np.broadcast_to(a0[None], (n, n, m))))
    assert np.abs(one.a_hat - two.a_hat).max() <= 1e-14
    # what i heard is what counts: an estimate heard as a_min pulls i down, one not heard not at all
    heard = np.broadcast_to(a0[None], (n, n, m)).copy()
    heard[0, 1] = 0.1
    W0 = W.copy()
    W0[0, 5] = 0.0
    stale.step(0.0, 0.05, *args, heard=(W0, heard))
    expect = two.a_hat[0] + 0.05 * 0.05 * 3.0 * ((0.1 - a0[1]) - (a0[5] - a0[0]))
    assert np.abs(stale.a_hat[0] - np.maximum(expect, 0.1)).max() <= 1e-14
    assert np.array_equal(stale.a_hat[1:], two.a_hat[1:])
