"""Shared by the zenoh tests: agent specs on real FMUs, a fixed input sequence, process checks."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hetcov.contracts import AgentSpec
from hetcov.transport.inprocess import InProcessTransport

ROOT = Path(__file__).resolve().parents[1]
H = 0.05

# A stand-in agent FMU (single integrator, contract variables) used while our C FMUs are not built.
STANDIN = '''
import math
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

class standin(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x_ref = self.y_ref = 0.0; self.mass = 1.0
        self.x = self.y = self.heading = self.vx = self.vy = 0.0
        self.k = 1.0; self.solver_step = 0.01; self.x0 = self.y0 = 0.0
        for n in ("x_ref", "y_ref", "mass"):
            self.register_variable(Real(n, causality=Fmi2Causality.input))
        for n in ("x", "y", "heading", "vx", "vy"):
            self.register_variable(Real(n, causality=Fmi2Causality.output))
        for n in ("k", "solver_step", "x0", "y0"):
            self.register_variable(Real(n, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
    def exit_initialization_mode(self):
        self.x, self.y = self.x0, self.y0
    def do_step(self, t, dt):
        n = max(1, int(round(dt / self.solver_step))); s = dt / n
        for _ in range(n):
            self.vx = self.k * (self.x_ref - self.x); self.vy = self.k * self.mass * (self.y_ref - self.y)
            self.x += s * self.vx; self.y += s * self.vy
            self.heading = math.atan2(self.vy, self.vx)
        return True
'''


def _real_fmus():
    try:
        from hetcov.fmus.build import fmu_path
        for kind in ("single_integrator", "double_integrator", "unicycle"):
            fmu_path(kind)
        return True
    except Exception:
        return False


@pytest.fixture(scope="session")
def make_specs(tmp_path_factory):
    """make_specs(n) -> AgentSpecs: our FMUs (mixed kinds) when they build, else the stand-in."""
    if _real_fmus():
        kinds = ("single_integrator", "double_integrator", "unicycle")

        def make(n):
            return [AgentSpec(i, kinds[i % 3], i % 3, None,
                              {"x0": 1.0 + 0.7 * i, "y0": 2.0 + 0.3 * i, "heading0": 0.1 * i})
                    for i in range(n)]
        return make
    src = tmp_path_factory.mktemp("standin") / "standin.py"
    src.write_text(STANDIN)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(src), "-d", str(src.parent)],
                   check=True, capture_output=True)
    fmu = src.parent / "standin.fmu"

    def make(n):
        return [AgentSpec(i, "single_integrator", 0, fmu,
                          {"k": 1.5 + 0.1 * i, "x0": 1.0 + 0.7 * i, "y0": 2.0 + 0.3 * i}) for i in range(n)]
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


