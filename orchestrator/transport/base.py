"""The transport interface the master steps."""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class StepResult:
    poses: np.ndarray          # (n, 5) x, y, heading, vx, vy
    alive: np.ndarray          # (n,) bool
    lost: list = field(default_factory=list)   # ids newly lost at this step


class Transport:
    """Lock-step exchange: setpoints out for step k, poses at t + h back."""

    stats: dict

    def start(self, agents, t0):
        raise NotImplementedError

    def step(self, k, t, h, setpoints, masses):
        raise NotImplementedError

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
