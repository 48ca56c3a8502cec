"""An agent made of several FMUs (a system: an SSP package or `components` + `connections` in the
scenario), stepped behind the same agent contract as one FMU (hetcov.agents.fmu_agent).

The system's variables are named `component.variable`; a contract name not in the mapping also
finds a variable of its own name when exactly one component has one that is free (an input no
connection drives, an output, a parameter), and an SSP system connector by its name. The mapping
(names, scale, offset, derived heading and velocities) is that of a single external FMU
(hetcov.agents.mapping), checked against the system's variables instead of one model description.

Every communication step of length h is divided into n = ceil(h / solver_step) micro-steps
dt = h / n. In each, every component advances over [t, t + dt] with its inputs held, and values pass
through the connections at the micro-step boundaries (docs/systems.md):

- gauss-seidel (default): the exchange at each instant follows the connections in dependency order,
  so an input always holds the value its output has at the same instant, also through components
  with direct feedthrough (a controller's command is that of the plant's pose at t);
- jacobi: every component steps with the inputs set from the outputs read after the previous
  micro-step, and no value passes on within one instant (libcosim's fixed-step algorithm): every component with direct feedthrough on a loop delays the loop by one micro-step.

Both hold every input constant over a micro-step, so they differ from the continuous connection by
O(dt). The third coupling has no such error:

- model-exchange: every component's Model Exchange interface, all their states integrated together
  as one ODE by classic RK4 at solver_step, the connections evaluated (in dependency order) at every
  RK4 stage: the system is then the same ODE, integrated the same way, as one FMU holding all its
  parts. Components without event indicators only.

FMI 2.0 or 3.0 components.
"""

import ctypes
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from fmpy.fmi1 import FMICallException

from hetcov.agents.fmi_calls import make_calls
from hetcov.agents.mapping import MappingError, check_binary, check_start, resolve
from hetcov.agents.ssp import read_ssp
from hetcov.agents.wiring import ComponentDef, CompositionError, ConnectionDef, SystemDef, Wiring
from hetcov.contracts import GAINS, INPUTS, COUPLINGS
from hetcov.fmus.build import fmu_path
from hetcov.fmus.cache import unzipped


def _end(text, field):
    if not isinstance(text, str) or text.count(".") < 1 or text.startswith(".") or text.endswith("."):
        raise CompositionError(field, f"expected component.variable, got {text!r}")
    comp, name = text.split(".", 1)
    return comp, name


def system_from_scenario(system):
    """The SystemDef of an AgentSpec's `system` ({"ssp": path} or {"components", "connections"})."""
    if system.get("ssp"):
        return read_ssp(system["ssp"])
    components = []
    for i, c in enumerate(system.get("components") or ()):
        fmu = Path(c["fmu"]) if c.get("fmu") else fmu_path(c["model"])
        components.append(ComponentDef(c["name"], fmu, f"components.{i}",
                                       dict(c.get("set") or {}), c.get("feedthrough")))
    names = [c.name for c in components]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise CompositionError(f"components.{i}.name", f"a second component named '{name}'")
    connections = []
    for j, c in enumerate(system.get("connections") or ()):
        connections.append(ConnectionDef(_end(c["output"], f"connections.{j}.output"),
                                         _end(c["input"], f"connections.{j}.input"),
                                         f"connections.{j}", float(c.get("scale", 1.0)),
                                         float(c.get("offset", 0.0))))
    return SystemDef(tuple(components), tuple(connections), "components")


class _Variables:
    """The system's variables as one model description for hetcov.agents.mapping.resolve: every
    component variable as `component.variable` (the value reference indexes `targets`), free names
    alone where unambiguous, and the SSP system connectors."""

    def __init__(self, wiring):
        self.targets = []                  # value reference -> [(component, variable, factor, offset)]
        self.modelVariables = []
        self.fmiVersion = "2.0"
        self.modelExchange = None
        self.coSimulation = SimpleNamespace(modelIdentifier="system", canBeInstantiatedOnlyOncePerProcess=False)
        self.numberOfContinuousStates = self.numberOfEventIndicators = 0
        free = {}
        for comp, variables in wiring.variables.items():
            for var in variables.values():
                self._add(f"{comp}.{var.name}", var, [(comp, var.name, 1.0, 0.0)])
                if var.causality == "input" and (comp, var.name) in wiring.drivers:
                    continue
                if var.causality in ("input", "output", "parameter"):
                    free.setdefault(var.name, []).append((comp, var))
        for name, outer in wiring.system.outer.items():
            comp, var_name = outer.targets[0][:2]
            var = wiring.variables[comp][var_name]
            self._add(name, var, [t for t in outer.targets], causality=outer.kind)
        taken = {v.name for v in self.modelVariables}
        for name, found in free.items():
            if len(found) == 1 and name not in taken:
                comp, var = found[0]
                self._add(name, var, [(comp, var.name, 1.0, 0.0)])

    def _add(self, name, var, targets, causality=None):
        proxy = SimpleNamespace(name=name, causality=causality or var.causality, type=var.type,
                                variability=var.variability, initial=var.initial, dimensions=var.dimensions,
                                valueReference=len(self.targets), start=getattr(var, "start", None))
        self.targets.append(targets)
        self.modelVariables.append(proxy)


class SystemAgent:
    """A system of FMUs exposing the contract outputs [x, y, heading, vx, vy] for (x_ref, y_ref, mass).

    Raises CompositionError / MappingError (one line, `field` relative to the agent group) when the
    system does not fit its FMUs or the contract."""

    def __init__(self, system, name, parameters, start_time=0.0, mapping=None, coupling="gauss-seidel",
                 load=True):
        self.name = name
        self.time = float(start_time)
        self.coupling = coupling
        self.definition = system if isinstance(system, SystemDef) else system_from_scenario(system)
        self.wiring = w = Wiring(self.definition)
        self.me = coupling == "model-exchange"
        for comp, md in w.md.items():
            if self.me and (md.modelExchange is None or md.numberOfEventIndicators):
                raise CompositionError(self._component_field(comp), f"component '{comp}' has no Model "
                                       "Exchange interface without event indicators; coupling "
                                       "model-exchange needs one in every component (or use "
                                       "gauss-seidel)" if md.modelExchange is None else
                                       f"component '{comp}' has event indicators; coupling "
                                       "model-exchange handles none (use gauss-seidel)")
            if not self.me and md.coSimulation is None:
                raise CompositionError(self._component_field(comp), f"component '{comp}' has no "
                                       "Co-Simulation interface; coupling gauss-seidel and jacobi need "
                                       "one in every component (model-exchange: its Model Exchange "
                                       "interface)")
        self.table = _Variables(w)
        params = dict(parameters or {})
        offered = {v.name for v in self.table.modelVariables}
        mapped = set((mapping or {}).get("parameters") or {}) if isinstance(mapping, dict) else set()
        for gain in GAINS:                 # the kind's default gains land where the system has them
            if gain in params and gain not in offered and gain not in mapped:
                params.pop(gain)
        try:
            self.binding = b = resolve(mapping, self.table, params, interface_hint="cs")
        except MappingError as exc:
            raise MappingError(f"mapping.{exc.field}" if exc.field and exc.field != "fmu" else exc.field,
                               exc.message) from None
        self.derived, self.ignored = list(b.derived), list(b.ignored)
        self.solver_step = float(params.get("solver_step", 0.01))
        self._heading0 = float(params.get("heading0", 0.0))
        self._rest_goal = (float(params.get("x0", 0.0)), float(params.get("y0", 0.0)))
        self._inputs = [(INPUTS.index(link.contract), link, self.table.targets[self._var(link.name).valueReference])
                        for link in b.inputs]
        given = {(c, v) for _, _, targets in self._inputs for c, v, _, _ in targets}
        for link in b.inputs:
            for comp, var, _, _ in self.table.targets[self._var(link.name).valueReference]:
                if (comp, var) in w.drivers:
                    raise CompositionError(f"mapping.inputs.{link.contract}", f"'{comp}.{var}' is driven "
                                           f"already, by {w.drivers[(comp, var)].text()}; an input takes "
                                           "one connection")
        self._starts = {comp: [] for comp in w.components}
        for var, value in b.starts:
            for comp, name, factor, offset in self.table.targets[var.valueReference]:
                real = w.variables[comp][name]
                if real.type in ("Real", "Float64") and (factor != 1.0 or offset != 0.0):
                    value = factor * float(value) + offset          # component = factor * system + offset
                self._starts[comp].append((real, value))
                given.add((comp, name))
        for c in self.definition.components:
            for name, value in c.starts.items():
                try:
                    real, value = check_start(w.variables[c.name], name, value, "")
                except MappingError as exc:
                    raise CompositionError(self._component_field(c.name, f"set.{name}"),
                                           f"component '{c.name}': {exc.message.replace('the FMU', 'its FMU')}") from None
                self._starts[c.name].insert(0, (real, value))
                given.add((c.name, name))
        w.check_driven(given)
        self._outputs = [(index, link, self.table.targets[self._var(link.name).valueReference][0])
                         for index, link in b.outputs]
        self._plan = w.flow(sinks=[target[:2] for _, _, target in self._outputs])
        self._pose = np.zeros(5)
        self._status = 0
        self._instantiated = False
        self._api = None
        if load:
            self._load(name)

    def _var(self, name):
        return self.table.modelVariables[[v.name for v in self.table.modelVariables].index(name)]

    def _component_field(self, comp, sub="fmu"):
        c = self.wiring.components[comp]
        return f"{c.field}.{sub}" if c.field.startswith("components.") else c.field

    # --- loading ------------------------------------------------------------------------------------

    def _load(self, name):
        w = self.wiring
        self._api = {}
        for comp, md in w.md.items():
            part = md.modelExchange if self.me else md.coSimulation
            version = "3.0" if str(md.fmiVersion).startswith("3") else "2.0"
            fmu = w.components[comp].fmu
            try:
                check_binary(fmu, SimpleNamespace(fmi_version=version, model_identifier=part.modelIdentifier))
            except MappingError as exc:
                raise CompositionError(self._component_field(comp), f"component '{comp}': {exc.message}") from None
            folder = str(unzipped(fmu, private=bool(getattr(part, "canBeInstantiatedOnlyOncePerProcess", False))))
            try:
                self._api[comp] = make_calls(version, md, folder, part.modelIdentifier, f"{name}.{comp}",
                                             self.me)
            except Exception as exc:
                raise CompositionError(self._component_field(comp), f"component '{comp}': cannot load the "
                                       f"FMU's binary: {str(exc).splitlines()[0]}") from None
        # the exchange plan as ctypes buffers: per component the value references it reads and sets
        self._values = {}
        self._gets, self._sets = [], []
        plan = []
        for op, comp, items in self._plan:
            if op == "get":
                refs = [w.variables[comp][n].valueReference for n in items]
                buf = (ctypes.c_double * len(refs))()
                plan.append(("get", comp, (ctypes.c_uint32 * len(refs))(*refs), len(refs), buf))
                for k, n in enumerate(items):
                    self._values[(comp, n)] = (buf, k)
            else:
                refs = [w.variables[comp][con.input[1]].valueReference for con in items]
                buf = (ctypes.c_double * len(refs))()
                plan.append(("set", comp, (ctypes.c_uint32 * len(refs))(*refs), len(refs), buf, items))
        self._exchange_plan = plan
        self._input_plan = []
        for index, link, targets in self._inputs:
            for comp, var, factor, offset in targets:
                ref = w.variables[comp][var].valueReference
                self._input_plan.append((comp, (ctypes.c_uint32 * 1)(ref), index, link, factor, offset))
        self._one = (ctypes.c_double * 1)()
        self._output_plan = [(index, link, comp, (ctypes.c_uint32 * 1)(w.variables[comp][name].valueReference),
                              factor, offset) for index, link, (comp, name, factor, offset) in self._outputs]

    # --- stepping -----------------------------------------------------------------------------------

    def _exchange(self):
        """Values through every connection at one instant, in dependency order."""
        api = self._api
        for entry in self._exchange_plan:
            if entry[0] == "get":
                _, comp, refs, n, buf = entry
                api[comp].get_reals(refs, n, buf)
            else:
                _, comp, refs, n, buf, cons = entry
                for k, con in enumerate(cons):
                    src, j = self._values[con.output]
                    buf[k] = con.scale * src[j] + con.offset
                api[comp].set_reals(refs, n, buf)

    def _get_all(self):
        for entry in self._exchange_plan:
            if entry[0] == "get":
                _, comp, refs, n, buf = entry
                self._api[comp].get_reals(refs, n, buf)

    def _set_all(self):
        """Every connected input from the outputs last read (no propagation at one instant)."""
        for entry in self._exchange_plan:
            if entry[0] == "set":
                _, comp, refs, n, buf, cons = entry
                for k, con in enumerate(cons):
                    src, j = self._values[con.output]
                    buf[k] = con.scale * src[j] + con.offset
                self._api[comp].set_reals(refs, n, buf)

    def _set_inputs(self, x_ref, y_ref, mass):
        contract = (x_ref, y_ref, mass)
        for comp, ref, index, link, factor, offset in self._input_plan:
            self._one[0] = factor * link.to_fmu(contract[index]) + offset
            self._api[comp].set_reals(ref, 1, self._one)

    def _guard(self, fn, *args):
        try:
            return fn(*args)
        except FMICallException as exc:
            self._status = max(self._status, getattr(exc, "status", 3))
            raise

    def initialize(self):
        return self._guard(self._initialize)

    def step(self, t, h, x_ref, y_ref, mass):
        return self._guard(self._step, t, h, x_ref, y_ref, mass)

    def _initialize(self):
        if self._api is None:
            self._load(self.name)
        if self._instantiated:
            self.close()
            self._load(self.name)
        for comp, api in self._api.items():
            api.instantiate(self.time)
        self._instantiated = True
        for comp, api in self._api.items():
            for var, value in self._starts[comp]:
                api.set_start(var, value)
            api.enter_init(self.time)
        self._set_inputs(*self._rest_goal, 0.0)
        self._exchange()
        for api in self._api.values():
            api.exit_init()
        self._exchange()
        if self.me:
            self._me_start()
        self._pose[:] = 0.0
        self._pose[2] = self._heading0
        return self._read(None)

    def _step(self, t, h, x_ref, y_ref, mass):
        self._set_inputs(x_ref, y_ref, mass)
        if self.me:
            self._me_advance(t, h)
            self.time = t + h
            return self._read(h)
        jacobi = self.coupling == "jacobi"
        if not jacobi:
            self._exchange()
        n = max(1, math.ceil(h / self.solver_step - 1e-9))
        dt = h / n
        apis = list(self._api.values())
        for i in range(n):
            tc = t + i * dt
            if jacobi:
                self._set_all()
            for api in apis:
                api.do_step(tc, dt)
            if jacobi:
                self._get_all()
            else:
                self._exchange()
        self.time = t + h
        return self._read(h)

    # --- model exchange: the components' states as one ODE, classic RK4 ------------------------------

    def _me_start(self):
        self._me = []
        for comp, api in self._api.items():
            while True:
                needed, terminate, _, _, _ = api.update_discrete()
                if terminate:
                    raise MappingError("", f"component '{comp}' asked to terminate the simulation")
                if not needed:
                    break
            api.enter_continuous_time_mode()
            nx = self.wiring.md[comp].numberOfContinuousStates
            x = (ctypes.c_double * max(1, nx))()
            dx = (ctypes.c_double * max(1, nx))()
            if nx:
                api.get_states(x, nx)
            self._me.append((api, nx, x, dx, np.frombuffer(x, dtype=np.float64)[:nx],
                             np.frombuffer(dx, dtype=np.float64)[:nx]))
        self._state = np.concatenate([xn for *_, xn, _ in self._me]) if self._me else np.zeros(0)

    def _put(self, t, state):
        k = 0
        for api, nx, x, _, xn, _ in self._me:
            api.set_time(t)
            if nx:
                xn[:] = state[k:k + nx]
                api.set_states(x, nx)
                k += nx
        self._exchange()

    def _deriv(self, t, state):
        self._put(t, state)
        out = []
        for api, nx, _, dx, _, dxn in self._me:
            if nx:
                api.derivatives(dx, nx)
                out.append(dxn.copy())
        return np.concatenate(out) if out else np.zeros(0)

    def _me_advance(self, t, h):
        n = max(1, math.ceil(h / self.solver_step - 1e-9))
        dt = h / n
        x = self._state
        for i in range(n):
            tc = t + i * dt
            k1 = self._deriv(tc, x)
            k2 = self._deriv(tc + dt / 2, x + dt / 2 * k1)
            k3 = self._deriv(tc + dt / 2, x + dt / 2 * k2)
            k4 = self._deriv(tc + dt, x + dt * k3)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            self._put(tc + dt, x)
            for comp, (api, *_) in zip(self._api, self._me):
                step_event, terminate = api.completed_integrator_step()
                if terminate:
                    raise MappingError("", f"component '{comp}' asked to terminate the simulation at "
                                       f"t={tc + dt:.6g}")
        self._state = x

    def _read(self, h):
        previous = self._pose[:2].copy()
        for index, link, comp, ref, factor, offset in self._output_plan:
            self._api[comp].get_reals(ref, 1, self._one)
            self._pose[index] = link.scale * (factor * self._one[0] + offset) + link.offset
        if "vx" in self.derived:
            self._pose[3] = 0.0 if h is None else (self._pose[0] - previous[0]) / h
        if "vy" in self.derived:
            self._pose[4] = 0.0 if h is None else (self._pose[1] - previous[1]) / h
        return self._pose.copy()

    def outputs(self):
        return self._pose.copy()

    def native_handle(self):
        return None                        # a system is stepped through fmpy, component by component

    def close(self):
        if self._instantiated:
            self._instantiated = False
            apis, self._api = list(self._api.values()), None
            _close_all(apis, self._status)


def _close_all(apis, status):
    """Close every instance, the later ones also when an earlier close raises."""
    if apis:
        try:
            apis[0].close(status)
        finally:
            _close_all(apis[1:], status)


def open_system(spec, t0=0.0):
    """The SystemAgent of an AgentSpec with a `system`."""
    system = dict(spec.system)
    return SystemAgent(system, f"agent{spec.id}", spec.parameters, t0, mapping=spec.mapping,
                       coupling=system.get("coupling") or COUPLINGS[0])
