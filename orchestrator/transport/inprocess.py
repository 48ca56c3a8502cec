"""All agent FMUs in the master's process: the default and fastest transport."""

import numpy as np
from fmpy.fmi1 import FMICallException

from hetcov.agents.fmu_agent import open_agent
from hetcov.errors import RunFault

from .base import StepResult, Transport


class InProcessTransport(Transport):
    def __init__(self):
        self.agents = []
        self.stats = {"dropped_messages": 0}

    def start(self, agents, t0):
        self.specs = list(agents)
        self.agents = [open_agent(spec, t0) for spec in self.specs]
        poses = np.empty((len(self.agents), 5))
        for i, agent in enumerate(self.agents):
            poses[i] = agent.initialize()
        self.stats["derived"] = {spec.id: agent.derived for spec, agent in zip(self.specs, self.agents)
                                 if agent.derived}
        self._poses = poses
        self._alive = np.ones(len(self.agents), dtype=bool)
        return poses.copy()

    def step(self, k, t, h, setpoints, masses):
        poses = self._poses
        for i, agent in enumerate(self.agents):
            try:
                poses[i] = agent.step(t, h, setpoints[i, 0], setpoints[i, 1], masses[i])
            except FMICallException as exc:
                raise RunFault(f"agent {self.specs[i].id} ({self.specs[i].kind}) FMU failed at "
                               f"t={t:.6g}: {exc}") from exc
        return StepResult(poses.copy(), self._alive.copy(), [])

    def close(self):
        for agent in self.agents:
            try:
                agent.close()
            except Exception:
                pass
        self.agents = []
