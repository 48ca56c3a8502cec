"""Shared by the zenoh tests: agent specs on real FMUs, a fixed input sequence, process checks."""

from pathlib import Path

import numpy as np
import pytest

from hetcov.contracts import AgentSpec
from hetcov.transport.inprocess import InProcessTransport

ROOT = Path(__file__).resolve().parents[1]
H = 0.05

KINDS = ("single_integrator", "double_integrator", "unicycle")


@pytest.fixture(scope="session")
def make_specs():
    """make_specs(n) -> AgentSpecs of our FMUs, the kinds in turn."""
    def make(n):
        return [AgentSpec(i, KINDS[i % 3], i % 3, None,
                          {"x0": 1.0 + 0.7 * i, "y0": 2.0 + 0.3 * i, "heading0": 0.1 * i})
                for i in range(n)]
    return make


def setpoints_for(k, n):
    """A fixed, pose-independent input sequence, so that survivors can be compared after a loss."""
    i = np.arange(n)
    return np.column_stack([5 + 3 * np.cos(0.2 * k + i), 5 + 3 * np.sin(0.3 * k - i)]), 0.5 + 0.1 * i


def drive(transport, specs, steps, on_step=None):
    poses = [transport.start(specs, 0.0)]
    results = []
    for k in range(steps):
        if on_step:
            on_step(k, transport)
        sp, m = setpoints_for(k, len(specs))
        result = transport.step(k, k * H, H, sp, m)
        results.append(result)
        poses.append(result.poses)
    return np.array(poses), results


def reference(specs, steps):
    with InProcessTransport() as tr:
        return drive(tr, specs, steps)[0]


def gone(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            return any(line.startswith("State:") and "Z" in line.split()[1] for line in f)
    except FileNotFoundError:
        return True


