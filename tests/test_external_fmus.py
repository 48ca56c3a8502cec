"""A user's FMUs on the agent contract: FMUs built by PythonFMU / pythonfmu3 with their own variable
names, degrees and a shifted origin, bound to the contract by a mapping, checked against closed
forms and against our own FMU."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from hetcov.agents.fmu_agent import FmuAgent
from hetcov.contracts import AgentSpec
from hetcov.transport.inprocess import InProcessTransport

ROOT = Path(__file__).resolve().parents[1]

SI_MAP = {"inputs": {"x_ref": "u_x_target", "y_ref": "u_y_target"},
          "outputs": {"x": "pos_x", "y": "pos_y", "heading": {"name": "psi_deg", "scale": "deg"}},
          "parameters": {"k": "gain"},
          "initial": {"x0": "px0", "y0": "py0"}}
OX, OY = 2.0, 3.0          # world position of the FMI 3.0 example's local origin
FMI3_MAP = {"inputs": {"x_ref": {"name": "target_e", "offset": OX}, "y_ref": {"name": "target_n", "offset": OY}},
            "outputs": {"x": {"name": "east", "offset": OX}, "y": {"name": "north", "offset": OY},
                        "heading": {"name": "yaw_deg", "scale": 0.017453292519943295},
                        "vx": "vel_e", "vy": "vel_n"},
            "parameters": {"k": "k_p"},
            "initial": {"x0": {"name": "east", "offset": OX}, "y0": {"name": "north", "offset": OY}}}
ME_MAP = {"inputs": {"x_ref": "tx", "y_ref": "ty"},
          "outputs": {"x": "px", "y": "py", "vx": "der_px", "vy": "der_py"},
          "initial": {"x0": "px", "y0": "py"}}


def _load_builder():
    spec = importlib.util.spec_from_file_location("hetcov_example_fmus",
                                                  ROOT / "configs/examples/fmus/build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return _load_builder().build(tmp_path_factory.mktemp("external-fmus"))


def setpoint_schedule(n_steps):
    """Piecewise-constant setpoints, changed every 10 steps (held in between, like the master)."""
    rng = np.random.default_rng(7)
    targets = rng.uniform(0, 10, size=(n_steps // 10 + 1, 2))
    return targets[np.arange(n_steps) // 10]


def closed_form(p0, setpoints, k, h):
    """p' = -k (p - C) with C held over each step: exact."""
    p = np.array(p0, dtype=float)
    out = [p.copy()]
    decay = math.exp(-k * h)
    for c in setpoints:
        p = c + (p - c) * decay
        out.append(p.copy())
    return np.array(out)


def run_agent(agent, setpoints, h, mass=1.0):
    poses = [agent.initialize()]
    for i, c in enumerate(setpoints):
        poses.append(agent.step(i * h, h, c[0], c[1], mass))
    agent.close()
    return np.array(poses)


def params(k=2.0, x0=1.0, y0=8.0, heading0=0.0):
    return {"k": k, "x0": x0, "y0": y0, "heading0": heading0, "solver_step": 0.01}


H, STEPS = 0.05, 120


def test_pythonfmu_single_integrator_mapped_matches_closed_form(fmus):
    sp = setpoint_schedule(STEPS)
    agent = FmuAgent(fmus["ExtSingleIntegrator.fmu"], "ext0", params(), mapping=SI_MAP)
    assert agent.derived == ["vx", "vy"]
    assert agent.fmi_version == "2.0" and agent.interface == "cs"
    poses = run_agent(agent, sp, H)
    ref = closed_form([1.0, 8.0], sp, 2.0, H)
    assert np.max(np.abs(poses[:, :2] - ref)) < 1e-6
    # the FMU's heading is the direction of motion in degrees; mapped, it is that angle in radians
    motion = np.diff(poses[:, :2], axis=0)
    assert np.allclose(poses[1:, 2], np.arctan2(motion[:, 1], motion[:, 0]), atol=1e-9)
    # derived velocities are backward differences, zero at the start
    assert np.all(poses[0, 3:] == 0.0)
    assert np.allclose(poses[1:, 3:5], motion / H, atol=1e-12)


def test_pythonfmu_single_integrator_matches_our_fmu(fmus):
    from hetcov.fmus import build as fmu_build
    sp = setpoint_schedule(STEPS)
    ours = run_agent(FmuAgent(fmu_build.fmu_path("single_integrator"), "own", params()), sp, H)
    ext = run_agent(FmuAgent(fmus["ExtSingleIntegrator.fmu"], "ext", params(), mapping=SI_MAP), sp, H)
    assert np.max(np.abs(ours[:, :2] - ext[:, :2])) < 1e-6


def test_fmi3_cosimulation_shifted_origin_and_degrees(fmus):
    sp = setpoint_schedule(STEPS)
    agent = FmuAgent(fmus["ExtSiFmi3.fmu"], "ext3", params(k=1.5), mapping=FMI3_MAP)
    assert agent.fmi_version == "3.0" and agent.interface == "cs" and agent.derived == []
    poses = run_agent(agent, sp, H)
    ref = closed_form([1.0, 8.0], sp, 1.5, H)
    assert np.max(np.abs(poses[:, :2] - ref)) < 1e-9
    # its velocity outputs are the model's own: -k (p - C) at the end of each step, in world frame
    assert np.allclose(poses[1:, 3:5], -1.5 * (ref[1:] - sp), atol=1e-9)
    assert np.allclose(poses[1:, 2], np.arctan2(poses[1:, 4], poses[1:, 3]), atol=1e-9)


def test_model_exchange_only_fmu_is_integrated_by_rk4(fmus):
    sp = setpoint_schedule(STEPS)
    agent = FmuAgent(fmus["ExtSiMe.fmu"], "me", params(k=3.0, heading0=0.4), mapping=ME_MAP)
    assert agent.interface == "me" and agent.derived == ["heading"]
    assert agent.binding.solver_step == 0.01
    poses = run_agent(agent, sp, H)
    ref = closed_form([1.0, 8.0], sp, 3.0, H)
    err = np.max(np.abs(poses[:, :2] - ref))
    assert err < 1e-6
    assert err > 0.0                           # RK4, not the exact solution: a real integration
    assert np.all(poses[:, 2] == 0.4)          # heading held at heading0
    assert np.allclose(poses[1:, 3:5], -3.0 * (poses[1:, :2] - sp), atol=1e-12)


def test_model_exchange_rk4_error_scales_with_fourth_power(fmus):
    sp = setpoint_schedule(40)
    ref = closed_form([1.0, 8.0], sp, 3.0, 0.1)
    errs = []
    for step in (0.05, 0.025):
        mapping = dict(ME_MAP, solver_step=step)
        poses = run_agent(FmuAgent(fmus["ExtSiMe.fmu"], "me", params(k=3.0), mapping=mapping), sp, 0.1)
        errs.append(np.max(np.abs(poses[:, :2] - ref)))
    assert 12 < errs[0] / errs[1] < 20         # 2^4 = 16


def test_instances_of_one_fmu_are_independent(fmus):
    sp = setpoint_schedule(60)
    cases = [(fmus["ExtSingleIntegrator.fmu"], SI_MAP), (fmus["ExtSiMe.fmu"], ME_MAP)]
    for path, mapping in cases:
        gains, starts = [1.0, 2.5, 4.0], [(0.0, 0.0), (9.0, 1.0), (3.0, 7.0)]
        agents = [FmuAgent(path, f"a{i}", params(k=k, x0=x, y0=y), mapping=mapping)
                  for i, (k, (x, y)) in enumerate(zip(gains, starts))]
        traj = [[a.initialize()] for a in agents]
        for i, c in enumerate(sp):                 # interleaved, each with its own setpoint
            for j, a in enumerate(agents):
                traj[j].append(a.step(i * H, H, c[0] + j, c[1] - j, 1.0))
        for j, a in enumerate(agents):
            a.close()
            ref = closed_form(starts[j], sp + np.array([j, -j]), gains[j], H)
            assert np.max(np.abs(np.array(traj[j])[:, :2] - ref)) < 1e-6


def test_inprocess_transport_runs_mixed_external_groups(fmus):
    specs = [AgentSpec(0, "single_integrator", 0, fmus["ExtSingleIntegrator.fmu"], params(x0=1, y0=1), SI_MAP),
             AgentSpec(1, "single_integrator", 1, fmus["ExtSiFmi3.fmu"], params(x0=9, y0=1), FMI3_MAP),
             AgentSpec(2, "single_integrator", 2, fmus["ExtSiMe.fmu"], params(x0=5, y0=9), ME_MAP)]
    transport = InProcessTransport()
    poses = transport.start(specs, 0.0)
    assert np.allclose(poses[:, :2], [[1, 1], [9, 1], [5, 9]])
    assert [a.derived for a in transport.agents] == [["vx", "vy"], [], ["heading"]]
    target = np.array([[5.0, 5.0]] * 3)
    for k in range(100):
        result = transport.step(k, k * H, H, target, np.ones(3))
    transport.close()
    gap = np.linalg.norm(result.poses[:, :2] - target, axis=1)
    expected = np.linalg.norm(np.array([[1, 1], [9, 1], [5, 9]]) - target, axis=1) * math.exp(-2.0 * 100 * H)
    assert np.allclose(gap, expected, rtol=1e-5, atol=1e-9)


OWN_PARAMS = {"single_integrator": {"k": 6.0},
              "double_integrator": {"k1": 3.0, "k2": 2.0, "vx0": 0.5, "vy0": -0.2},
              "unicycle": {"k3": 1.0, "gamma": 3.0, "h": 1.0, "omega_max": math.pi, "v_max": 0.0,
                           "controller": 0}}


@pytest.mark.parametrize("kind", sorted(OWN_PARAMS))
def test_our_fmus_through_model_exchange_match_their_cosimulation(kind):
    """FMI 2.0 Model Exchange path: hetcov's RK4 over our FMU's ME interface reproduces the FMU's own
    RK4 inside doStep (same solver_step), for every kind, with a varying cell mass."""
    from hetcov.fmus import build as fmu_build
    path = fmu_build.fmu_path(kind)
    p = dict(OWN_PARAMS[kind], x0=1.0, y0=8.0, heading0=0.3, solver_step=0.01)
    sp = setpoint_schedule(80)
    masses = np.linspace(0.5, 1.5, len(sp))
    runs = []
    for mapping in (None, {"interface": "model-exchange"}):
        agent = FmuAgent(path, kind, p, mapping=mapping)
        rows = [agent.initialize()]
        rows += [agent.step(i * H, H, c[0], c[1], masses[i]) for i, c in enumerate(sp)]
        agent.close()
        runs.append(np.array(rows))
    assert FmuAgent(path, "x", p, mapping={"interface": "me"}).interface == "me"
    assert np.max(np.abs(runs[0] - runs[1])) < 1e-9
    assert np.max(np.abs(runs[0][-1, :2] - runs[0][0, :2])) > 1.0      # it moved


@pytest.mark.parametrize("name,mapping", [("ExtSingleIntegrator.fmu", SI_MAP), ("ExtSiFmi3.fmu", FMI3_MAP),
                                          ("ExtSiMe.fmu", ME_MAP)])
def test_reinitialise_after_close_starts_afresh(fmus, name, mapping):
    """The zenoh agent host re-initialises an agent on a repeated INIT (close, set time, initialize)."""
    sp = setpoint_schedule(20)
    agent = FmuAgent(fmus[name], "again", params(), mapping=mapping)
    first = run_agent(agent, sp, H)
    agent.time = 0.0
    second = run_agent(agent, sp, H)
    assert np.array_equal(first, second)
    assert np.array_equal(agent.outputs(), second[-1])


def test_only_once_per_process_fmus_get_a_private_copy_each(tmp_path):
    """canBeInstantiatedOnlyOncePerProcess="true": each instance loads its own copy of the binary."""
    from pythonfmu.builder import FmuBuilder
    path = FmuBuilder.build_FMU(ROOT / "configs/examples/fmus/ext_single_integrator.py", dest=tmp_path,
                                needsExecutionTool="false", canBeInstantiatedOnlyOncePerProcess="true")
    a = FmuAgent(path, "a", params(k=1.0), mapping=SI_MAP)
    b = FmuAgent(path, "b", params(k=3.0), mapping=SI_MAP)
    assert a.binding.only_once_per_process
    assert a._api.fmu.unzipDirectory != b._api.fmu.unzipDirectory
    sp = setpoint_schedule(50)
    ta, tb = [a.initialize()], [b.initialize()]
    for i, c in enumerate(sp):
        ta.append(a.step(i * H, H, c[0], c[1], 1.0))
        tb.append(b.step(i * H, H, c[0], c[1], 1.0))
    a.close()
    b.close()
    assert np.max(np.abs(np.array(ta)[:, :2] - closed_form([1.0, 8.0], sp, 1.0, H))) < 1e-9
    assert np.max(np.abs(np.array(tb)[:, :2] - closed_form([1.0, 8.0], sp, 3.0, H))) < 1e-9


SWITCHING_ME = '''
from pythonfmu3 import (Fmi3Causality, Fmi3Initial, Fmi3SlaveBase, Fmi3Variability, Float64,
                        ModelExchange, Fmi3UpdateDiscreteStatesResult)


class SwitchingGain(Fmi3SlaveBase, ModelExchange):
    """p' = -k (p - t) with k doubling at a time event at t = 0.1234 (not on any step grid)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.tx = self.ty = 0.0
        self.k = 1.0
        self.px = self.py = 0.0
        self.der_px = self.der_py = 0.0
        self.factor = 1.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for name in ("tx", "ty"):
            self.register_variable(Float64(name, causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Float64("k", causality=Fmi3Causality.parameter,
                                       variability=Fmi3Variability.fixed, start=1.0))
        vrs = {}
        for name in ("px", "py"):
            var = Float64(name, causality=Fmi3Causality.output, start=0.0,
                          variability=Fmi3Variability.continuous, initial=Fmi3Initial.exact)
            self.register_variable(var)
            vrs[name] = var.value_reference
        for name in ("px", "py"):
            self.register_variable(Float64("der_" + name, causality=Fmi3Causality.local,
                                           variability=Fmi3Variability.continuous,
                                           derivative=vrs[name]))

    def get_continuous_state_derivatives(self):
        k = self.k * self.factor
        self.der_px = -k * (self.px - self.tx)
        self.der_py = -k * (self.py - self.ty)
        return [self.der_px, self.der_py]

    def update_discrete_states(self):
        if self.time >= 0.1234 - 1e-12:
            self.factor = 2.0
            return Fmi3UpdateDiscreteStatesResult()
        return Fmi3UpdateDiscreteStatesResult(nextEventTimeDefined=True, nextEventTime=0.1234)
'''


def test_model_exchange_time_event_is_hit_exactly(tmp_path):
    from pythonfmu3.builder import FmuBuilder
    script = tmp_path / "switching_gain.py"
    script.write_text(SWITCHING_ME)
    path = FmuBuilder.build_FMU(script, dest=tmp_path, needsExecutionTool="false")
    agent = FmuAgent(path, "sw", params(k=2.0, x0=1.0, y0=8.0), mapping=ME_MAP)
    poses = run_agent(agent, [(5.0, 5.0)] * 10, H)
    te = 0.1234
    p0, c = np.array([1.0, 8.0]), np.array([5.0, 5.0])
    t = np.arange(11) * H
    exact = np.where((t <= te)[:, None], c + (p0 - c) * np.exp(-2.0 * t)[:, None],
                     c + (p0 - c) * np.exp(-2.0 * te - 4.0 * (t - te))[:, None])
    assert np.max(np.abs(poses[:, :2] - exact)) < 1e-7        # RK4 truncation only
    late = np.where((t <= 0.13)[:, None], c + (p0 - c) * np.exp(-2.0 * t)[:, None],
                    c + (p0 - c) * np.exp(-2.0 * 0.13 - 4.0 * (t - 0.13))[:, None])
    assert np.max(np.abs(late - exact)) > 1e-3                   # a switch on the 0.01 grid would show
