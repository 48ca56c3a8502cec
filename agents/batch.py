"""Many agents' FMU instances stepped in one native call.

Every agent stays its own FMU instance behind the FMI API; `NativeBatch` only moves the loop over
them into C (fmus/common/stepper.c, built and cached by hetcov.fmus.build.stepper_path): for each
instance in turn fmi2SetReal(x_ref, y_ref, mass), fmi2DoStep(t, h), fmi2GetReal(pose), through
that instance's own function pointers, the same calls in the same order as `FmuAgent.step` one at
a time, so the poses are the same to the bit. The loop stops at the first call that fails, as
stepping one by one does; `NativeFault` says which agent and carries fmpy's exception for it.

Only agents whose `FmuAgent.native_handle()` is not None take part (FMI 2.0 Co-Simulation with the
contract inputs and outputs unscaled); the others are stepped through fmpy.
"""

import ctypes

import numpy as np

from hetcov.fmus.build import stepper_path

CALLS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")
_function = None


def _stepper():
    global _function
    if _function is None:
        f = ctypes.CDLL(str(stepper_path())).hetcov_step_fmi2
        f.argtypes = [ctypes.c_size_t] + [ctypes.c_void_p] * 8 + [
            ctypes.c_double, ctypes.c_double, ctypes.POINTER(ctypes.c_long), ctypes.POINTER(ctypes.c_int)]
        f.restype = ctypes.c_int
        _function = f
    return _function


class NativeFault(Exception):
    """The FMI call of agent `index` (position in the batch) failed; `error` is fmpy's exception."""

    def __init__(self, index, error):
        super().__init__(str(error))
        self.index, self.error = index, error


class NativeBatch:
    """Agents (FmuAgent, each with a native handle) stepped together; `poses` (m, 5) is theirs."""

    def __init__(self, agents, handles):
        self._step = _stepper()
        self.agents = list(agents)
        m = len(self.agents)
        self._pointers = np.array([[*native] for native, _, _ in handles], dtype=np.uintp).T.copy()
        self._vr_in = np.array([vr for _, vr, _ in handles], dtype=np.uint32).reshape(m, 3)
        self._vr_out = np.array([vr for _, _, vr in handles], dtype=np.uint32).reshape(m, 5)
        self._inputs = np.zeros((m, 3))
        self._outputs = np.zeros((m, 5))
        self.poses = np.zeros((m, 5))
        times = {agent.time for agent in self.agents}
        self._clock = [times.pop()] if len(times) == 1 else None
        for agent, row in zip(self.agents, self.poses):
            agent.share_pose(row)
            if self._clock is not None:
                agent.share_clock(self._clock)
        self._failed, self._call = ctypes.c_long(-1), ctypes.c_int(-1)
        self._args = (m, *(int(self._pointers[j].ctypes.data) for j in range(4)),
                      self._vr_in.ctypes.data, self._vr_out.ctypes.data, self._inputs.ctypes.data,
                      self._outputs.ctypes.data)
        self._refs = (ctypes.byref(self._failed), ctypes.byref(self._call))

    def step_one(self, t, h, x_ref, y_ref, mass):
        """`step` of a batch of one agent; returns its pose (a copy)."""
        inputs = self._inputs[0]
        inputs[0], inputs[1], inputs[2] = x_ref, y_ref, mass
        status = self._step(*self._args, t, h, *self._refs)
        if self._failed.value >= 0:
            raise NativeFault(0, self.agents[0].native_failed(CALLS[self._call.value], status))
        pose = self.poses[0]
        pose[:] = self._outputs[0]
        self.agents[0].time = t + h
        return pose.copy()

    def step(self, t, h, setpoints, masses):
        """One communication step of every agent; returns `poses` (also each agent's own pose)."""
        self._inputs[:, :2] = setpoints
        self._inputs[:, 2] = masses
        status = self._step(*self._args, t, h, *self._refs)
        done = len(self.agents) if self._failed.value < 0 else self._failed.value
        self.poses[:done] = self._outputs[:done]
        if done < len(self.agents):
            for agent in self.agents:               # their times part here: a clock each from now on
                agent.share_clock(None)
            self._clock = None
        if self._clock is not None:
            self._clock[0] = t + h
        else:
            for agent in self.agents[:done]:
                agent.time = t + h
        if done < len(self.agents):
            raise NativeFault(done, self.agents[done].native_failed(CALLS[self._call.value], status))
        return self.poses
