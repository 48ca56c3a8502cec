"""The FMI calls on one FMU instance, one adapter per FMI version (fmpy's FMU2Slave / FMU2Model,
FMU3Slave / FMU3Model) with the same method names, so that a host (FmuAgent, SystemAgent) is written
once for FMI 2.0 and 3.0, Co-Simulation and Model Exchange."""

import ctypes

from hetcov.agents.mapping import MappingError


def vrs(variables):
    """The value references of `variables` as a ctypes array (at least one element)."""
    return (ctypes.c_uint32 * max(1, len(variables)))(*[v.valueReference for v in variables])


class Fmi2Calls:
    """FMI 2.0 calls on one instance (fmpy FMU2Slave / FMU2Model)."""

    def __init__(self, md, unzipdir, identifier, name, me):
        from fmpy.fmi2 import FMU2Model, FMU2Slave
        cls = FMU2Model if me else FMU2Slave
        self.me = me
        self.fmu = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=identifier,
                       instanceName=name)

    def native(self):
        """(fmi2SetReal, fmi2DoStep, fmi2GetReal, component) as addresses, for stepping this
        Co-Simulation instance from native code (hetcov.agents.batch); None where the calls must
        go through fmpy (Model Exchange, an FMI call logger attached, not instantiated)."""
        fmu = self.fmu
        if self.me or fmu.fmiCallLogger is not None or not fmu.component:
            return None
        address = [ctypes.cast(getattr(fmu.dll, name), ctypes.c_void_p).value
                   for name in ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")]
        return (*address, int(fmu.component))

    def instantiate(self, t0):
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=t0)

    def enter_init(self, t0):
        self.fmu.enterInitializationMode()

    def exit_init(self):
        self.fmu.exitInitializationMode()

    def set_start(self, var, value):
        fmu, vr = self.fmu, [var.valueReference]
        if var.type == "Real":
            fmu.setReal(vr, [value])
        elif var.type in ("Integer", "Enumeration"):
            fmu.setInteger(vr, [value])
        elif var.type == "Boolean":
            fmu.setBoolean(vr, [value])
        else:
            fmu.setString(vr, [value])

    def get_reals(self, vrs, n, out):
        self.fmu.fmi2GetReal(self.fmu.component, vrs, n, out)

    def set_reals(self, vrs, n, values):
        self.fmu.fmi2SetReal(self.fmu.component, vrs, n, values)

    def do_step(self, t, h):
        self.fmu.fmi2DoStep(self.fmu.component, t, h, 1)

    # model exchange (fmpy gives FMU2Model and FMU3Model the same names for these)
    def enter_event_mode(self):
        self.fmu.enterEventMode()

    def enter_continuous_time_mode(self):
        self.fmu.enterContinuousTimeMode()

    def update_discrete(self):
        needed, terminate, _, changed, defined, next_time = self.fmu.newDiscreteStates()
        return needed, terminate, changed, defined, next_time

    def set_time(self, t):
        self.fmu.setTime(t)

    def get_states(self, x, nx):
        self.fmu.getContinuousStates(x, nx)

    def set_states(self, x, nx):
        self.fmu.setContinuousStates(x, nx)

    def derivatives(self, dx, nx):
        self.fmu.getDerivatives(dx, nx)

    def event_indicators(self, z, nz):
        self.fmu.getEventIndicators(z, nz)

    def completed_integrator_step(self):
        """(enter event mode, terminate simulation)"""
        step_event, terminate = self.fmu.completedIntegratorStep()
        return step_event, terminate

    def close(self, status=0):
        """FMI 2.0/3.0: after Error only freeInstance is allowed, after Fatal no call at all (the
        instance is left to the process exit; PythonFMU crashes the process otherwise)."""
        if status >= 4:
            return
        try:
            if status < 3:
                self.fmu.terminate()
        finally:
            self.fmu.freeInstance()


class Fmi3Calls(Fmi2Calls):
    """FMI 3.0 calls on one instance (fmpy FMU3Slave / FMU3Model)."""

    SETTERS = {"Float64": "setFloat64", "Float32": "setFloat32", "Int8": "setInt8",
               "UInt8": "setUInt8", "Int16": "setInt16", "UInt16": "setUInt16", "Int32": "setInt32",
               "UInt32": "setUInt32", "Int64": "setInt64", "UInt64": "setUInt64",
               "Enumeration": "setInt64", "Boolean": "setBoolean", "String": "setString"}

    def __init__(self, md, unzipdir, identifier, name, me):
        from fmpy.fmi3 import FMU3Model, FMU3Slave
        cls = FMU3Model if me else FMU3Slave
        self.me = me
        self.fmu = cls(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=identifier,
                       instanceName=name)

    def native(self):
        return None                      # FMI 3.0 instances are stepped through fmpy

    def instantiate(self, t0):
        self.fmu.instantiate()

    def enter_init(self, t0):
        self.fmu.enterInitializationMode(startTime=t0)

    def set_start(self, var, value):
        getattr(self.fmu, self.SETTERS[var.type])([var.valueReference], [value])

    def get_reals(self, vrs, n, out):
        self.fmu.fmi3GetFloat64(self.fmu.component, vrs, n, out, n)

    def set_reals(self, vrs, n, values):
        self.fmu.fmi3SetFloat64(self.fmu.component, vrs, n, values, n)

    def do_step(self, t, h):
        _, terminate, _, _ = self.fmu.doStep(t, h)
        if terminate:
            raise MappingError("", f"FMU asked to terminate the simulation at t={t + h:.6g}")

    def update_discrete(self):
        needed, terminate, _, changed, defined, next_time = self.fmu.updateDiscreteStates()
        return needed, terminate, changed, defined, next_time

    def derivatives(self, dx, nx):
        self.fmu.getContinuousStateDerivatives(dx, nx)


def make_calls(fmi_version, md, unzipdir, identifier, name, me):
    """The adapter of one new instance: FMI "2.0" or "3.0", Model Exchange (me) or Co-Simulation."""
    return (Fmi3Calls if fmi_version == "3.0" else Fmi2Calls)(md, unzipdir, identifier, name, me)
