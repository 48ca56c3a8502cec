"""Capability-aware partitions in real runs: each partition's cost never increases for single
integrators, equal capabilities give the plain Voronoi run, shares are met, bad combinations are
refused in one line, and a zenoh run gives the in-process trajectories."""

import json

import numpy as np
import pytest
import yaml

from hetcov.control.partition import PartitionController, time_within
from hetcov.control.weights import capacity_weights
from hetcov.cosim.master import run
from hetcov.density import GaussianMixture
from hetcov.errors import ScenarioError
from hetcov.geometry.region import Region
from hetcov.scenario import load_scenario

SI_POSITIONS = [[0.3, 8.6], [9.2, 8.9], [7, 0.2], [1.9, 0.6], [8.7, 1.5], [4.2, 7.2], [2.3, 6.7],
                [1.6, 3.5], [7.4, 1.7], [0.7, 7.9]]


def si_team(partition, capabilities, stop_time=2.0, density=None, region=None, **control):
    """Single integrators in two groups with the given capabilities, outer step every comm step."""
    groups = [{"kind": "single_integrator", "positions": SI_POSITIONS[:5], "capability": capabilities[0]},
              {"kind": "single_integrator", "positions": SI_POSITIONS[5:], "capability": capabilities[1]}]
    spec = {"name": f"si_{partition}", "agents": groups,
            "timing": {"comm_step": 0.05, "outer_period": 0.05, "stop_time": stop_time, "solver_step": 0.01,
                       "tolerance": 0.0},
            "control": {"partition": partition, **control}}
    if density is not None:
        spec["density"] = density
    if region is not None:
        spec["region"] = region
    return spec


def load(tmp_path, spec, name="s.yaml", overrides=()):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(spec))
    return load_scenario(path, list(overrides))


BIMODAL = {"kind": "gaussian_mixture", "components": [{"weight": 1, "mean": [2, 2], "sigma": 1.5},
                                                     {"weight": 1, "mean": [8, 7], "sigma": 1.0}]}
HOLED = {"exterior": [[0, 0], [10, 0], [10, 10], [0, 10]], "holes": [[[4, 4], [6, 4], [6, 6], [4, 6]]]}
CASES = {
    "power": [{"sensing_radius": 1.5}, {"sensing_radius": 0.5}],
    "speed": [{"speed": 1.0}, {"speed": 0.4}],
    "adaptive-weights": [{"share": 2.0}, {"share": 1.0}],
}


@pytest.mark.parametrize("density", [None, BIMODAL], ids=["uniform", "gaussian"])
@pytest.mark.parametrize("kind", list(CASES))
def test_the_partition_cost_never_increases_for_single_integrators(tmp_path, kind, density):
    sc = load(tmp_path, si_team(kind, CASES[kind], density=density, region=HOLED))
    summary = run(sc, tmp_path / "run")
    z = np.load(tmp_path / "run" / "timeseries.npz")
    name = {"power": "cost_power", "speed": "cost_time", "adaptive-weights": "cost_share"}[kind]
    cost = z[name]
    assert len(cost) == summary["outer_steps"] > 30
    rises = np.diff(cost)
    assert rises.max() <= 1e-12 * abs(cost).max(), (kind, rises.max())
    assert cost[-1] < cost[0] - 0.1 * abs(cost[0])
    assert summary[f"{name}_final"] == pytest.approx(cost[-1])
    assert summary["partition"] == kind and summary["partition_cost"] == name
    assert z["partition_weights"].shape == (len(cost), 10)
    if kind == "adaptive-weights":
        assert summary["share_error_final"] <= 1e-9
        assert np.all(z["share_error"] <= 1e-9)


def test_the_shares_are_met_and_the_dual_is_concave():
    region = Region.from_preset("square")
    dens = GaussianMixture([1.0], np.array([[3.0, 3.0]]), sigma=2.0).normalised(region)
    p = np.random.default_rng(0).uniform(1, 9, (12, 2))
    s = np.arange(1, 13, dtype=float)
    sol = capacity_weights(p, s, region, dens, tol=1e-12)
    assert sol.error <= 1e-12
    assert np.allclose(sol.moments.mass, s / s.sum(), atol=1e-12)
    again = capacity_weights(p, s, region, dens, w0=sol.weights, tol=1e-12)
    assert again.iterations == 0                     # warm start: nothing to do

    def G(w):
        from hetcov.density import cell_moments
        from hetcov.geometry.power import power_cells
        from hetcov.control.partition import quadratic
        mom = cell_moments(dens, power_cells(p, w, region))
        return float(np.sum(quadratic(p, mom) - w * mom.mass + w * s / s.sum() * mom.mass.sum()))
    best = G(sol.weights)
    rng = np.random.default_rng(1)
    for _ in range(5):
        assert G(sol.weights + 0.3 * rng.standard_normal(12)) <= best + 1e-12


def plain_run(tmp_path, name, spec):
    sc = load(tmp_path, spec, name=f"{name}.yaml")
    run(sc, tmp_path / name)
    return np.load(tmp_path / name / "timeseries.npz"), json.loads((tmp_path / name / "summary.json").read_text())


def mixed(partition, capability, stop_time=3.0):
    return {"name": "mixed",
            "agents": [{"kind": "single_integrator", "positions": [[1, 1], [2, 8]], "capability": capability},
                       {"kind": "double_integrator", "positions": [[8, 2], [5, 7]], "capability": capability},
                       {"kind": "unicycle", "positions": [[9, 9], [4, 2]], "headings": [0.0, 2.0],
                        "capability": capability}],
            "region": HOLED,
            "timing": {"comm_step": 0.05, "outer_period": 0.05, "stop_time": stop_time, "solver_step": 0.01,
                       "tolerance": 0.0},
            "control": {"partition": partition}}


def test_equal_capabilities_give_the_plain_voronoi_run(tmp_path):
    ref, ref_summary = plain_run(tmp_path, "voronoi", mixed("voronoi", {}))
    for kind, cap in (("power", {"sensing_radius": 0.7}), ("speed", {"speed": 0.5})):
        got, summary = plain_run(tmp_path, kind, mixed(kind, cap))
        assert np.abs(got["positions"] - ref["positions"]).max() < 1e-12, kind
        assert np.abs(got["centroids"] - ref["centroids"]).max() < 1e-12, kind
        assert np.abs(got["H"] - ref["H"]).max() < 1e-12, kind
        assert summary["cost_final"] == pytest.approx(ref_summary["cost_final"], abs=1e-12)
    # the partition's own cost is then the plain cost shifted (power) or scaled (speed)
    assert np.allclose(got["cost_time"], got["H"] / 0.25, rtol=1e-12)


def test_speed_defaults_to_the_unicycles_v_max_and_bad_combinations_are_refused(tmp_path):
    spec = mixed("speed", {})
    spec["agents"][2]["gains"] = {"v_max": 0.25}
    del spec["agents"][2]["capability"]
    sc = load(tmp_path, spec)
    assert [g.capability.speed for g in sc.spec.agents] == [1.0, 1.0, 0.25]
    assert isinstance(PartitionController.from_scenario(sc), PartitionController)
    assert sc.resolved["agents"][2]["capability"] == {"sensing_radius": 0.0, "speed": 0.25, "share": 1.0}
    bad = [({"control": {"partition": "power"}}, "control.partition", "sensing_radius"),
           ({"control": {"partition": "speed", "integration": "thesis-grid"}}, "control.partition", "exact"),
           ({"control": {"partition": "speed"}, "nonconvex": {"heuristic": True}}, "control.partition", "nonconvex"),
           ({"control": {"partition": "voronio"}}, "control.partition", "did you mean 'voronoi'"),
           ({"agents": [{"kind": "unicycle", "count": 2, "capability": {"speed": 0}}]},
            "agents.0.capability.speed", "positive")]
    for change, field, text in bad:
        spec = {**mixed("voronoi", {}), **change}
        with pytest.raises(ScenarioError) as info:
            load(tmp_path, spec, name="bad.yaml")
        assert info.value.field == field and text in str(info.value), (change, str(info.value))


def test_time_within_five_percent_of_the_final_value():
    t = np.arange(6.0)
    assert time_within(t, [10, 5, 2.2, 2.04, 2.2, 2.0]) == 5.0             # 2.2 > 2.1 again at t = 4
    assert time_within(t, [10, 5, 2.09, 2.05, 2.02, 2.0]) == 2.0
    assert time_within(t, [-1, -2, -3, -3.1, -3.1, -3.1]) == 2.0                      # negative costs
    assert time_within([], []) is None


def test_a_speed_partition_over_zenoh_gives_the_in_process_trajectories(tmp_path):
    spec = mixed("speed", {}, stop_time=1.0)
    spec["agents"][2]["gains"] = {"v_max": 0.3}
    del spec["agents"][2]["capability"]
    ref, _ = plain_run(tmp_path, "inprocess", spec)
    spec["transport"] = {"kind": "zenoh"}
    got, summary = plain_run(tmp_path, "zenoh", spec)
    assert summary["status"] == "completed" and summary["dropped_messages"] == 0
    assert got["positions"].tobytes() == ref["positions"].tobytes()
    assert np.array_equal(got["cost_time"], ref["cost_time"])


def test_figures_rebuild_the_run_cells_with_their_arcs(tmp_path):
    from hetcov.geometry.apollonius import speed_cells
    from hetcov.viz.animate import render_frames
    from hetcov.viz.plots import plot_run
    from hetcov.viz.rundata import load_run
    spec = mixed("speed", {}, stop_time=0.5)
    spec["agents"][2]["capability"] = {"speed": 0.3}
    sc = load(tmp_path, spec)
    run(sc, tmp_path / "run")
    data = load_run(tmp_path / "run")
    assert data.partition == "speed"
    assert np.array_equal(data.partition_weights(), [1, 1, 1, 1, 0.3, 0.3])
    edges, owner = data.cells(data.positions[-1], data.t[-1])
    cells = speed_cells(data.positions[-1], data.partition_weights(), sc.region)
    assert len(cells.arcs)
    for a in cells.arcs:                      # every arc is drawn by chords of its own circle
        on = np.abs(np.hypot(edges[:, 0] - a[4], edges[:, 1] - a[5]) - a[6]) < 1e-9
        assert on.sum() >= abs(a[7]) / (np.pi / 90) - 1
    assert set(owner) == set(range(6))
    written = plot_run(data)
    assert {p.name for p in written} >= {"positions.png", "cost_map.png"}
    assert len(render_frames(data, data.frame_indices(3), dpi=40)) == 3
def test_the_speed_default_follows_the_simulink_unicycle(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("control: {partition: speed, agent_models: simulink}\n"
                    "agents:\n  - {kind: unicycle, positions: [[1, 1], [2, 2]]}\n"
                    "  - {kind: single_integrator, positions: [[5, 5]]}\n")
    speeds = [g.capability.speed for g in load_scenario(path).spec.agents]
    assert speeds == [pytest.approx(0.1 * np.pi), 1.0]
