"""The in-process transport steps consecutive FMI 2.0 Co-Simulation agents in one native call
(agents/batch.py, fmus/common/stepper.c): the same poses to the bit as stepping them one at a time
through fmpy, mapped agents stepped through fmpy in between, and an FMU error names the same agent."""

import numpy as np
import pytest

from hetcov.contracts import AgentSpec
from hetcov.errors import RunFault
from hetcov.fmus.build import fmu_path
from hetcov.transport.inprocess import InProcessTransport

KINDS = ("single_integrator", "double_integrator", "unicycle")
SHIFTED = {"inputs": {"x_ref": "x_ref", "y_ref": "y_ref", "mass": "mass"},
           "outputs": {"x": {"name": "x", "offset": 0.5}, "y": "y", "heading": "heading", "vx": "vx",
                       "vy": "vy"}}


def team(n, mapped=()):
    specs = []
    for i in range(n):
        kind = KINDS[i % 3]
        params = {"x0": 0.5 + 0.3 * i, "y0": 1.0 + 0.7 * (i % 5), "heading0": 0.1 * i}
        if i in mapped:
            specs.append(AgentSpec(i, "single_integrator", 1, fmu_path("single_integrator"), params,
                                   mapping=SHIFTED))
        else:
            specs.append(AgentSpec(i, kind, 0, None, params))
    return specs


def setpoints(k, n):
    i = np.arange(n)
    return np.column_stack([5 + 3 * np.cos(0.05 * k + i), 5 + 3 * np.sin(0.07 * k - i)]), 1 + 0.1 * i


def trajectory(specs, native, steps=60, h=0.05, poison=None):
    transport = InProcessTransport(native=native)
    out = [transport.start(specs, 0.0)]
    try:
        for k in range(steps):
            sp, m = setpoints(k, len(specs))
            if poison is not None and k == poison[1]:
                sp[poison[0], 0] = np.nan
            out.append(transport.step(k, k * h, h, sp, m).poses)
        return np.array(out), transport.stats, transport.agents
    finally:
        transport.close()


def test_native_stepping_gives_the_same_poses_to_the_bit():
    specs = team(12)
    native, stats, _ = trajectory(specs, True)
    plain, plain_stats, _ = trajectory(specs, False)
    assert stats["native_stepped"] == 12 and plain_stats["native_stepped"] == 0
    assert np.array_equal(native, plain)
    assert np.ptp(native[:, :, 0], axis=0).min() > 0.1          # every agent moved


def test_mapped_agents_are_stepped_through_fmpy_between_native_runs():
    specs = team(9, mapped=(0, 4, 5))
    native, stats, _ = trajectory(specs, True)
    plain, _, _ = trajectory(specs, False)
    assert stats["native_stepped"] == 6
    assert np.array_equal(native, plain)
    own = [AgentSpec(s.id, s.kind, 0, None, s.parameters) for s in specs]
    unmapped = trajectory(own, True)[0]
    assert np.allclose(native[1:, 4, 0], unmapped[1:, 4, 0] + 0.5, rtol=0, atol=1e-12)   # offset applied
    assert np.array_equal(native[:, 1:4], unmapped[:, 1:4])


@pytest.mark.parametrize("bad", [0, 5, 11])
def test_an_fmu_error_names_the_same_agent(bad):
    specs = team(12)
    messages = []
    for native in (True, False):
        with pytest.raises(RunFault) as info:
            trajectory(specs, native, steps=10, poison=(bad, 4))
        messages.append(str(info.value))
    assert messages[0] == messages[1]
    assert messages[0].startswith(f"agent {bad} ({KINDS[bad % 3]}) FMU failed at t=0.2: fmi2SetReal failed")


def test_agents_before_a_failed_one_were_stepped_and_keep_their_state():
    specs = team(6)
    transport = InProcessTransport()
    try:
        transport.start(specs, 0.0)
        sp, m = setpoints(0, 6)
        sp[3, 1] = np.inf
        with pytest.raises(RunFault):
            transport.step(0, 0.0, 0.05, sp, m)
        times = [agent.time for agent in transport.agents]
        assert times == [0.05] * 3 + [0.0] * 3
        assert transport.agents[3]._status == 3
        before = np.array([agent.outputs() for agent in transport.agents])
    finally:
        transport.close()
    reference = InProcessTransport(native=False)
    try:
        reference.start(specs, 0.0)
        sp[3:] = setpoints(0, 6)[0][3:]
        for i in range(3):
            assert np.array_equal(before[i], reference.agents[i].step(0.0, 0.05, sp[i, 0], sp[i, 1], m[i]))
    finally:
        reference.close()


def test_a_diverging_fmu_fails_in_do_step_with_the_same_fault():
    """solver_step 20 for agent 2 makes its RK4 unstable: fmi2DoStep reports the non-finite state."""
    specs = [AgentSpec(i, "double_integrator", 0, None,
                       {"x0": 1.0 + i, "y0": 1.0, "solver_step": 20.0 if i == 2 else 0.01}) for i in range(4)]
    outcome = []
    for native in (True, False):
        transport = InProcessTransport(native=native)
        transport.start(specs, 0.0)
        try:
            with pytest.raises(RunFault) as info:
                for k in range(500):
                    transport.step(k, k * 20.0, 20.0, np.full((4, 2), 5.0), np.ones(4))
            outcome.append((k, str(info.value), [agent.time for agent in transport.agents]))
        finally:
            transport.close()
    assert outcome[0] == outcome[1]
    k, message, times = outcome[0]
    assert message == f"agent 2 (double_integrator) FMU failed at t={k * 20:g}: fmi2DoStep failed with status 3 (error)."
    assert times == [(k + 1) * 20.0] * 2 + [k * 20.0] * 2


def test_without_a_compiler_for_the_stepper_agents_are_stepped_one_by_one(monkeypatch, tmp_path):
    from hetcov.agents import batch, fmu_agent
    from hetcov.fmus import build

    specs = team(4)
    reference = trajectory(specs, True, steps=10)[0]
    built = {kind: build.fmu_path(kind) for kind in KINDS}
    monkeypatch.setattr(fmu_agent, "fmu_path", built.__getitem__)        # the FMUs as built
    monkeypatch.setattr(batch, "_function", None)
    monkeypatch.setattr(build, "cache_dir", lambda: tmp_path / "fmus")   # but no stepper yet
    monkeypatch.setenv("CC", "no-such-compiler-hetcov")
    poses, stats, _ = trajectory(specs, True, steps=10)
    assert stats["native_stepped"] == 0
    assert stats["native_stepping"].startswith("off: the C compiler CC='no-such-compiler-hetcov' was not found")
    assert np.array_equal(poses, reference)
