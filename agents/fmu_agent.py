"""One agent FMU instance stepped through fmpy, behind the agent contract of hetcov.contracts:
the inputs (x_ref, y_ref, mass) are set before each communication step, the outputs
[x, y, heading, vx, vy] (the pose) are read after it.

Our own FMUs use the contract names (mapping None); an external FMU is bound to the contract by a
mapping (agents/mapping.py). FMI 2.0 and 3.0, Co-Simulation or Model Exchange; every FMI call goes
through one adapter per FMI version (agents/fmi_calls.py). A Model Exchange FMU is integrated here with
classic fixed-step RK4 over the ME interface, `solver_step` dividing each communication step (the
same method our own FMUs use inside doStep), with time events hit exactly, and step and state events
(event-indicator sign changes) handled at the end of the RK4 step in which they occur (located to
within one solver_step).

FMUs are unzipped into hetcov's cache, once per FMU content (hetcov.fmus.cache.unzipped), never
into the system temp folder.
"""

import ctypes
import math
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException

from hetcov.agents.fmi_calls import make_calls, vrs as _vrs
from hetcov.agents.mapping import MappingError, read_description, resolve
from hetcov.contracts import INPUTS
from hetcov.fmus.build import fmu_path
from hetcov.fmus.cache import unzipped

_descriptions: dict = {}


def _description(path):
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _descriptions:
        _descriptions[key] = read_description(path)
    return _descriptions[key]


class FmuAgent:
    """An FMU exposing the contract outputs [x, y, heading, vx, vy] for inputs (x_ref, y_ref, mass).

    `derived` lists the contract outputs hetcov computes because the FMU lacks them (heading: held at
    heading0; vx, vy: backward differences of the position over each step); `ignored` lists contract
    parameters the FMU has no place for; `binding` is the resolved mapping."""

    def __init__(self, fmu_path, name, parameters, start_time=0.0, mapping=None):
        self.name = name
        self.path = Path(fmu_path)
        self._clock = [float(start_time)]
        md = _description(self.path)
        self.binding = b = resolve(mapping, md, parameters)
        self.derived = list(b.derived)
        self.ignored = list(b.ignored)
        self.interface = b.interface
        self.fmi_version = b.fmi_version
        # An FMU that can be instantiated only once per process gets a private copy of its files
        # per FmuAgent, so that its shared library is loaded separately; the others share one.
        unzipdir = str(unzipped(self.path, private=b.only_once_per_process))
        self._make_api = lambda: make_calls(b.fmi_version, md, unzipdir, b.model_identifier, name,
                                            b.interface == "me")
        try:
            self._api = self._make_api()
        except Exception as exc:
            raise MappingError("fmu", f"cannot load the FMU's binary: {str(exc).splitlines()[0]}") from None
        self._used = False
        variables = {v.name: v for v in md.modelVariables}
        self._n_in = len(b.inputs)
        self._in_plan = [(INPUTS.index(link.contract), link.scale, link.offset) for link in b.inputs]
        self._in_plain = self._in_plan == [(0, 1.0, 0.0), (1, 1.0, 0.0), (2, 1.0, 0.0)]
        self._in_vr = _vrs([variables[link.name] for link in b.inputs])
        self._in_val = (ctypes.c_double * max(3, self._n_in))()
        self._in_discrete = any(variables[link.name].variability == "discrete" for link in b.inputs)
        self._n_out = len(b.outputs)
        self._out_index = np.array([i for i, _ in b.outputs], dtype=int)
        self._out_vr = _vrs([variables[link.name] for _, link in b.outputs])
        self._out_scale = np.array([link.scale for _, link in b.outputs])
        self._out_offset = np.array([link.offset for _, link in b.outputs])
        self._out_val = (ctypes.c_double * max(1, self._n_out))()
        self._out_np = np.frombuffer(self._out_val, dtype=np.float64)[:self._n_out]
        self._identity = (self._n_out == 5 and not np.any(self._out_scale != 1.0)
                          and not np.any(self._out_offset != 0.0))
        self._starts = b.starts
        self._heading0 = float((parameters or {}).get("heading0", 0.0))
        # Until the first setpoint arrives the agent's goal is where it stands, so the outputs read
        # at initialisation (velocities in particular) are those of an agent at rest.
        self._rest_goal = (float((parameters or {}).get("x0", 0.0)),
                           float((parameters or {}).get("y0", 0.0)))
        self._pose = np.zeros(5)
        self._instantiated = False
        self._status = 0                           # worst FMI status seen (3 error, 4 fatal)
        if b.interface == "me":
            self._nx = md.numberOfContinuousStates
            self._nz = md.numberOfEventIndicators

    # --- life cycle ---------------------------------------------------------------------------------

    def initialize(self):
        try:
            return self._initialize()
        except FMICallException as exc:
            self._status = max(self._status, getattr(exc, "status", 3))
            raise

    def step(self, t, h, x_ref, y_ref, mass):
        try:
            return self._step(t, h, x_ref, y_ref, mass)
        except FMICallException as exc:
            self._status = max(self._status, getattr(exc, "status", 3))
            raise

    def _initialize(self):
        if self._instantiated:
            self.close()
        if self._used:                   # a fresh wrapper per instance (pythonfmu3 needs it)
            self._api, self._status = self._make_api(), 0
        self._used = True
        api = self._api
        api.instantiate(self.time)
        self._instantiated = True
        for var, value in self._starts:
            api.set_start(var, value)
        api.enter_init(self.time)
        self._set_inputs(*self._rest_goal, 0.0)
        api.exit_init()
        if self.interface == "me":
            self._me_start()
        self._pose[:] = 0.0
        self._pose[2] = self._heading0
        return self._read(None)

    def _set_inputs(self, x_ref, y_ref, mass):
        vals = self._in_val
        if self._in_plain:
            vals[0], vals[1], vals[2] = x_ref, y_ref, mass
        else:
            contract = (x_ref, y_ref, mass)
            for j, (index, scale, offset) in enumerate(self._in_plan):
                vals[j] = (contract[index] - offset) / scale
        if self._n_in:
            self._api.set_reals(self._in_vr, self._n_in, vals)

    def _step(self, t, h, x_ref, y_ref, mass):
        self._set_inputs(x_ref, y_ref, mass)
        if self.interface == "me":
            self._me_advance(t, h)
        else:
            self._api.do_step(t, h)
        self.time = t + h
        return self._read(h)

    @property
    def time(self):
        """The FMU's current time (shared with the other agents of a native batch)."""
        return self._clock[0]

    @time.setter
    def time(self, value):
        self._clock[0] = value

    def outputs(self):
        return self._pose.copy()

    # --- stepped from native code together with other agents (hetcov.agents.batch) -------------------

    def native_handle(self):
        """What a native stepping loop needs to make exactly the calls `step` makes: (fmi2SetReal,
        fmi2DoStep, fmi2GetReal, component) addresses, the 3 input and the 5 output value
        references; None unless this is an initialised FMI 2.0 Co-Simulation instance whose inputs
        are the contract inputs unscaled and whose outputs are the pose unscaled."""
        if not (self._instantiated and self.interface == "cs" and self._in_plain and self._identity):
            return None
        native = self._api.native()
        if native is None:
            return None
        return native, tuple(self._in_vr[:3]), tuple(self._out_vr[:5])

    def share_pose(self, row):
        """Keep the pose in `row` (a (5,) float64 view) from now on, so that native stepping writes it."""
        row[:] = self._pose
        self._pose = row

    def share_clock(self, clock):
        """Keep the time in `clock` (a one-element list) from now on, or in a list of its own (None)."""
        self._clock = [self.time] if clock is None else clock

    def native_failed(self, function, status):
        """The native loop's `function` returned `status` (> warning) on this instance."""
        self._status = max(self._status, status)
        return FMICallException(function=function, status=status)

    def _read(self, h):
        self._api.get_reals(self._out_vr, self._n_out, self._out_val)
        if self._identity:
            self._pose[:] = self._out_np
            return self._pose.copy()
        previous = self._pose[:2].copy()
        self._pose[self._out_index] = self._out_scale * self._out_np + self._out_offset
        if "vx" in self.derived:
            self._pose[3] = 0.0 if h is None else (self._pose[0] - previous[0]) / h
        if "vy" in self.derived:
            self._pose[4] = 0.0 if h is None else (self._pose[1] - previous[1]) / h
        return self._pose.copy()

    def close(self):
        if self._instantiated:
            self._instantiated = False
            self._api.close(self._status)

    # --- model exchange: fixed-step RK4 over the ME interface ----------------------------------------

    def _me_start(self):
        nx, nz = self._nx, self._nz
        self._x = (ctypes.c_double * max(1, nx))()
        self._dx = (ctypes.c_double * max(1, nx))()
        self._z = (ctypes.c_double * max(1, nz))()
        self._xn = np.frombuffer(self._x, dtype=np.float64)[:nx]
        self._dxn = np.frombuffer(self._dx, dtype=np.float64)[:nx]
        self._zn = np.frombuffer(self._z, dtype=np.float64)[:nz]
        self._next_event = math.inf
        self._event_iteration()
        self._api.enter_continuous_time_mode()
        self._api.get_states(self._x, nx)
        if nz:
            self._api.event_indicators(self._z, nz)
        self._z_prev = self._zn.copy()

    def _event_iteration(self):
        while True:
            needed, terminate, _, defined, next_time = self._api.update_discrete()
            if terminate:
                raise MappingError("", f"FMU asked to terminate the simulation at t={self.time:.6g}")
            if not needed:
                break
        self._next_event = next_time if defined else math.inf

    def _event(self, t):
        api, nx = self._api, self._nx
        api.enter_event_mode()
        self._event_iteration()
        api.enter_continuous_time_mode()
        api.get_states(self._x, nx)
        if self._nz:
            api.event_indicators(self._z, self._nz)
            self._z_prev[:] = self._zn

    def _deriv(self, t, x):
        api, nx = self._api, self._nx
        api.set_time(t)
        self._xn[:] = x
        api.set_states(self._x, nx)
        api.derivatives(self._dx, nx)
        return self._dxn.copy()

    def _me_advance(self, t, h):
        api, nx = self._api, self._nx
        if self._in_discrete:
            self._event(t)
        end = t + h
        n_sub = max(1, math.ceil(h / self.binding.solver_step - 1e-9))
        dt_nominal = h / n_sub
        tc = t
        while tc < end - 1e-12 * max(1.0, abs(end)):
            target = min(end, tc + dt_nominal)
            if end - target < 1e-9 * dt_nominal:
                target = end
            time_event = self._next_event <= target
            if time_event:
                target = max(self._next_event, tc)
            dt = target - tc
            if nx and dt > 0:
                x = self._xn.copy()
                k1 = self._deriv(tc, x)
                k2 = self._deriv(tc + dt / 2, x + dt / 2 * k1)
                k3 = self._deriv(tc + dt / 2, x + dt / 2 * k2)
                k4 = self._deriv(target, x + dt * k3)
                x_new = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                self._xn[:] = x_new
                api.set_states(self._x, nx)
            api.set_time(target)
            step_event, terminate = api.completed_integrator_step()
            if terminate:
                raise MappingError("", f"FMU asked to terminate the simulation at t={target:.6g}")
            state_event = False
            if self._nz:
                api.event_indicators(self._z, self._nz)
                state_event = bool(np.any((self._z_prev > 0) != (self._zn > 0)))
                self._z_prev[:] = self._zn
            if time_event or step_event or state_event:
                self._event(target)
                if self._next_event <= target:       # an FMU that repeats a past time event
                    self._next_event = math.inf
            tc = target
        if nx:
            self._deriv(end, self._xn.copy())    # outputs computed from the derivatives are current


def open_agent(spec, t0=0.0):
    """The agent of an AgentSpec: a system of FMUs (hetcov.agents.system), our own FMU of its kind,
    or the user's FMU through its mapping."""
    if spec.system is not None:
        # loaded for systems only: SSP reading (lxml, fmpy.ssp) costs an agent process 20 ms at start
        from hetcov.agents.system import open_system
        return open_system(spec, t0)
    if spec.fmu is None:
        return FmuAgent(fmu_path(spec.kind), f"agent{spec.id}", spec.parameters, t0)
    return FmuAgent(spec.fmu, f"agent{spec.id}", spec.parameters, t0, mapping=spec.mapping)
