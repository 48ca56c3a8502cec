"""The geodesic option keeps agents inside the region: a hole never gets an agent, while plain
clipping drives one into it from the same start."""

import numpy as np
import pytest

from hetcov.scenario.schema import Density
from hetcov.control.geodesic import GeodesicController, InnerModel
from hetcov.control.excursions import ExcursionMonitor
from hetcov.control.heuristic import HeuristicController
from hetcov.geometry.region import Region

from _nonconvex_sim import simulate_single

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]
HOLE = [(3.0, 3.0), (7.0, 3.0), (7.0, 7.0), (3.0, 7.0)]


def _setup():
    from hetcov.density import make_density
    region = Region.from_vertices(SQUARE, holes=[HOLE])
    return region, make_density(Density.parse({"kind": "uniform", "normalise": True}), region)


@pytest.mark.parametrize("start", [[[1.0, 1.0]], [[0.5, 0.5], [1.5, 0.5], [0.5, 1.5]]])
def test_plain_clipping_enters_the_hole(start):
    region, density = _setup()
    ctrl = HeuristicController(region, density, d=0.0)
    simulate_single(ctrl, start, h=0.05, stop=3.0)
    assert ctrl.summary()["hole_entries"] >= 1


@pytest.mark.parametrize("start", [[[1.0, 1.0]], [[0.5, 0.5], [1.5, 0.5], [0.5, 1.5]]])
def test_geodesic_never_enters_the_hole(start):
    region, density = _setup()
    ctrl = GeodesicController(region, density, resolution=0.25)
    decisions, trace = simulate_single(ctrl, start, h=0.02, stop=6.0, outer_every=2, record=True)
    s = ctrl.summary()
    assert s["hole_entries"] == 0 and s["time_outside"] == 0.0 and s["max_excursion"] == 0.0
    assert region.contains(trace.reshape(-1, 2)).all()           # sub-sampled paths too
    cost = np.array([d.extras["cost_geodesic"] for d in decisions])
    assert cost[-1] < cost[0]
    assert np.all(np.diff(cost) <= 1e-6 * cost[0])               # a descent flow for H_geo


def test_unicycle_on_wall_does_not_reverse_out():
    # heading east on the left wall, target up-left: the polar law would back out of Q at once
    region, density = _setup()
    model = InnerModel([2])
    ctrl = GeodesicController(region, density, resolution=0.25, model=model)
    poses = np.array([[0.0, 1.0, 0.0, 0.0, 0.0]])
    dec = ctrl.step(0.0, poses, np.ones(1, bool))
    path = model.paths(poses, np.array([0]), dec.setpoints, np.ones(1))
    assert region.contains(path.reshape(-1, 2)).all()
    assert np.linalg.norm(dec.setpoints[0] - poses[0, :2]) > 0   # it does move


def test_excursion_monitor_hand_made_track():
    region, _ = _setup()
    mon = ExcursionMonitor(region)
    track = [[5.0, 1.0], [5.0, -0.5], [5.0, -0.2], [5.0, 1.0], [1.0, 1.0], [2.0, 5.0], [8.0, 5.0],
             [8.0, 9.0]]
    for k, p in enumerate(track):
        mon.observe(0.1 * k, 0.1, np.array([[p[0], p[1], 0, 0, 0]]))
    s = mon.summary()
    assert s["time_outside"] == pytest.approx(0.2)               # two samples below y = 0
    assert s["max_excursion"] == pytest.approx(0.5)
    assert s["hole_entries"] == 1                                # (2,5) -> (8,5) cuts the hole
    assert mon.timeseries()["outside_distance"].shape == (8, 1)


def test_lost_agent_gets_no_cell():
    region, density = _setup()
    model = InnerModel([0, 1, 2])
    ctrl = GeodesicController(region, density, resolution=0.25, model=model)
    poses = np.array([[1.0, 1.0, 0, 0, 0], [8.0, 1.0, 0, 0, 0], [1.0, 8.0, 0, 0, 0]])
    alive = np.array([True, False, True])
    dec = ctrl.step(0.0, poses, alive)
    assert dec.masses[1] == 0.0 and np.allclose(dec.setpoints[1], poses[1, :2])
    assert dec.masses[alive].sum() == pytest.approx(1.0, rel=1e-9)
    assert region.contains(dec.setpoints).all()


LAWS = {"polar": 0, "projection": 1, "simulink": 2}
SIMULINK_LIMITS = {"omega_max": 0.0, "v_max": 0.1 * np.pi}


@pytest.mark.parametrize("kind, params", [
    ("single_integrator", {"x0": 1.0, "y0": 2.0, "k": 4.0}),
    ("double_integrator", {"x0": 1.0, "y0": 2.0, "vx0": 0.7, "vy0": -0.4, "k1": 2.0}),
    ("unicycle", {"x0": 1.0, "y0": 2.0, "heading0": 2.5, "controller": 0}),
    ("unicycle", {"x0": 1.0, "y0": 2.0, "heading0": 2.5, "controller": 1, "v_max": 1.0}),
    ("unicycle", {"x0": 1.0, "y0": 2.0, "heading0": 2 * np.pi + 2.5, "controller": 2, **SIMULINK_LIMITS}),
], ids=["single", "double", "polar", "projection", "simulink"])
def test_look_ahead_predicts_with_the_agents_own_model(kind, params):
    """InnerModel's path is the agent FMU's trajectory (same law, limits and RK4 steps), for every
    kind and unicycle controller; the simulink law from the unwrapped heading 2 pi + 2.5."""
    from fmu_support import Slave
    goal = np.array([6.0, 4.0])
    fmu = Slave(kind, {**params, "solver_step": 0.01}, {"x_ref": goal[0], "y_ref": goal[1]})
    _, out = fmu.run(0.05, 60)
    code = {"single_integrator": 0, "double_integrator": 1, "unicycle": 2}[kind]
    model = InnerModel([code], [{**params, "solver_step": 0.01}], mass_one=True, horizon=3.0)
    state = np.array([[params["x0"], params["y0"], params.get("heading0", 0.0),
                       params.get("vx0", 0.0), params.get("vy0", 0.0)]])
    path = model.paths(state, np.array([0]), goal[None], np.ones(1))
    assert path.shape == (300, 1, 2)
    np.testing.assert_allclose(path[4::5, 0], out[1:, :2], rtol=0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("controller", list(LAWS))
def test_no_agent_leaves_the_region_for_any_kind_and_controller(tmp_path, controller):
    """Real FMUs through the master on the notch, agents on its walls facing out: with every agent
    predicted by its own model, no sample of any agent is ever outside Q. (Predicting the
    projection unicycles with the polar law took one out for 5.7 s from these starts.)"""
    import yaml

    from hetcov.cosim.master import run
    from hetcov.scenario import load_scenario
    uni = {"kind": "unicycle", "positions": [[3.243, 5.663], [10 / 3, 9.468], [10 / 3, 7.464]],
           "headings": [-1.281, -0.925, 1.24], "controller": controller}
    if controller == "simulink":
        uni["gains"] = dict(SIMULINK_LIMITS)
    spec = {"region": {"preset": "notch"}, "density": {"kind": "uniform"},
            "agents": [{"kind": "single_integrator", "positions": [[0.0, 9.0]]},
                       {"kind": "double_integrator", "positions": [[9.0, 0.0]], "velocities": [[0.5, 0.0]]},
                       uni],
            "timing": {"comm_step": 0.05, "outer_period": 0.05, "solver_step": 0.01, "stop_time": 5.0,
                       "tolerance": 0},
            "control": {"mass_input": "one"}, "nonconvex": {"partition": "geodesic", "resolution": 0.25}}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(spec))
    summary = run(load_scenario(path), out_dir=tmp_path / "run")
    assert summary["status"] == "completed"
    assert summary["time_outside"] == 0.0 and summary["max_excursion"] == 0.0
    moved = np.linalg.norm(np.array([a["final_position"] for a in summary["agents"]])
                           - np.array([[0, 9], [9, 0], *uni["positions"]]), axis=1)
    assert np.all(moved > 0.05)                                   # everyone moves, not just holds


def test_unwrapped_heading_is_followed_through_the_steps():
    region, density = _setup()
    model = InnerModel([2], [{"controller": 2, "heading0": 2 * np.pi + 0.3}])
    ctrl = GeodesicController(region, density, resolution=0.5, model=model)
    pose = np.array([[1.0, 1.0, 0.3, 0.0, 0.0]])
    ctrl.step(0.0, pose, np.ones(1, bool))
    assert ctrl.phi[0] == pytest.approx(2 * np.pi + 0.3)
    for heading in (1.5, 2.9, -2.9, -1.0):                      # turning on through +pi
        pose[0, 2] = heading
        ctrl.observe(0.0, 0.05, pose, np.ones(1, bool))
    assert ctrl.phi[0] == pytest.approx(2 * np.pi + 2 * np.pi - 1.0)
