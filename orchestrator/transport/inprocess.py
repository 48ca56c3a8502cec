"""All agent FMUs in the master's process: the default and fastest transport.

Consecutive agents that can be stepped from native code (FMI 2.0 Co-Simulation, contract inputs and
outputs unscaled: every agent of our own FMUs) are stepped in one call each step
(hetcov.agents.batch); the others one at a time through fmpy. Either way every instance gets the same
FMI calls in the same order, so the poses are identical."""

import numpy as np
from fmpy.fmi1 import FMICallException

from hetcov.agents.batch import NativeBatch, NativeFault
from hetcov.agents.fmu_agent import open_agent
from hetcov.errors import HetcovError, RunFault

from .base import StepResult, Transport


def _runs(handles):
    """(start, stop, batched) for the maximal runs of consecutive agents with / without a handle."""
    runs, start = [], 0
    for i in range(1, len(handles) + 1):
        if i == len(handles) or (handles[i] is None) != (handles[start] is None):
            runs.append((start, i, handles[start] is not None))
            start = i
    return runs


class InProcessTransport(Transport):
    def __init__(self, native=True):
        self.agents = []
        self.native = native
        self.stats = {"dropped_messages": 0}

    def start(self, agents, t0):
        self.specs = list(agents)
        self.agents = [open_agent(spec, t0) for spec in self.specs]
        poses = np.empty((len(self.agents), 5))
        for i, agent in enumerate(self.agents):
            poses[i] = agent.initialize()
        self.stats["derived"] = {spec.id: agent.derived for spec, agent in zip(self.specs, self.agents)
                                 if agent.derived}
        self._plan = self._make_plan()
        self._poses = poses
        self._alive = np.ones(len(self.agents), dtype=bool)
        return poses.copy()

    def _make_plan(self):
        handles = [agent.native_handle() if self.native else None for agent in self.agents]
        plan = []
        for a, b, batched in _runs(handles):
            if batched:
                try:
                    plan.append((a, b, NativeBatch(self.agents[a:b], handles[a:b])))
                    continue
                except HetcovError as exc:           # no C compiler for the stepper: step one by one
                    self.stats["native_stepping"] = f"off: {exc}"
            plan += [(i, i + 1, None) for i in range(a, b)]
        self.stats["native_stepped"] = sum(b - a for a, b, batch in plan if batch is not None)
        return plan

    def _fault(self, i, t, exc):
        spec = self.specs[i]
        return RunFault(f"agent {spec.id} ({spec.kind}) FMU failed at t={t:.6g}: {exc}")

    def step(self, k, t, h, setpoints, masses):
        poses = self._poses
        for a, b, batch in self._plan:
            if batch is None:
                try:
                    poses[a] = self.agents[a].step(t, h, setpoints[a, 0], setpoints[a, 1], masses[a])
                except FMICallException as exc:
                    raise self._fault(a, t, exc) from exc
                continue
            try:
                poses[a:b] = batch.step(t, h, setpoints[a:b], masses[a:b])
            except NativeFault as fault:
                raise self._fault(a + fault.index, t, fault.error) from fault.error
        return StepResult(poses.copy(), self._alive.copy(), [])

    def close(self):
        for agent in self.agents:
            try:
                agent.close()
            except Exception:
                pass
        self.agents = []
        self._plan = []
