"""Ideal agents that jump to their setpoint each step: the thesis' discrete Lloyd iteration
(`control.move: jump`). No FMU is involved; heading is kept and velocity is zero."""

import numpy as np

from .base import StepResult, Transport


class JumpTransport(Transport):
    def __init__(self, initial_poses):
        self._poses = np.array(initial_poses, dtype=float)
        self.stats = {"dropped_messages": 0}

    def start(self, agents, t0):
        self._poses[:, 3:5] = 0.0
        return self._poses.copy()

    def step(self, k, t, h, setpoints, masses):
        self._poses[:, :2] = setpoints
        return StepResult(self._poses.copy(), np.ones(len(self._poses), dtype=bool), [])
