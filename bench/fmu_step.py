"""Per-step cost of each agent FMU (comm_step 0.05 s, solver_step 0.01 s: 5 RK4 substeps per step).

Methods: fmpy's FMU2Slave high-level calls (setReal + doStep + getReal), the same three FMI calls with
preallocated ctypes arrays (what agents/fmu_agent.py does), and libcosimpy (one step with the inputs
overridden and the outputs read back, and a plain step). The `error` column of the libcosim rows is the
largest difference of its trajectory from fmpy's."""

import sys

import numpy as np

from hetcov.bench.common import median_ms, row
from hetcov.fmus.build import fmu_path
from hetcov.fmus.cache import unzipped

KINDS = ("single_integrator", "double_integrator", "unicycle")
COMM_STEP = 0.05
START = {"x0": 1.0, "y0": 2.0, "heading0": 0.3}
GOAL = (6.0, 7.0, 0.8)
OUTPUTS = ("x", "y", "heading", "vx", "vy")


class _Fmpy:
    def __init__(self, path):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.setReal([vr[n] for n in START], list(START.values()))
        self.fmu.exitInitializationMode()
        self.vin = [vr[n] for n in ("x_ref", "y_ref", "mass")]
        self.vout = [vr[n] for n in OUTPUTS]
        self.cin = (fmi2ValueReference * 3)(*self.vin)
        self.cout = (fmi2ValueReference * 5)(*self.vout)
        self.cval = (fmi2Real * 3)(*GOAL)
        self.cres = (fmi2Real * 5)()
        self.t = 0.0

    def step_highlevel(self):
        self.fmu.setReal(self.vin, GOAL)
        self.fmu.doStep(self.t, COMM_STEP)
        self.t += COMM_STEP
        return self.fmu.getReal(self.vout)

    def step_ctypes(self):
        f, c = self.fmu, self.fmu.component
        f.fmi2SetReal(c, self.cin, 3, self.cval)
        f.fmi2DoStep(c, self.t, COMM_STEP, 1)
        self.t += COMM_STEP
        f.fmi2GetReal(c, self.cout, 5, self.cres)

    def substep_us(self, repeat, min_time):
        """Cost of one RK4 substep inside the FMU: doStep over 201 vs 1 substeps, differenced."""
        f, c = self.fmu, self.fmu.component

        def steps(h):
            def go():
                f.fmi2DoStep(c, self.t, h, 1)
                self.t += h
            return median_ms(go, repeat=repeat, min_time=min_time)
        return (steps(2.01) - steps(0.01)) / 200 * 1e3

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


class _Libcosim:
    def __init__(self, path):
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimManipulator import CosimManipulator
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave

        log_output_level(CosimLogLevel.ERROR)
        self.ex = CosimExecution.from_step_size(step_size=int(round(COMM_STEP * 1e9)))
        self.i = self.ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="bench"))
        vr = {v.name.decode(): v.reference for v in self.ex.slave_variables(self.i)}
        self.obs = CosimObserver.create_last_value()
        self.ex.add_observer(self.obs)
        self.man = CosimManipulator.create_override()
        self.ex.add_manipulator(self.man)
        for name, value in START.items():
            self.ex.real_initial_value(self.i, vr[name], value)
        self.vin = [vr[n] for n in ("x_ref", "y_ref", "mass")]
        self.vout = [vr[n] for n in OUTPUTS]
        for ref, value in zip(self.vin, GOAL):
            self.ex.real_initial_value(self.i, ref, value)

    def step_io(self):
        self.man.slave_real_values(self.i, self.vin, list(GOAL))
        self.ex.step(1)
        return self.obs.last_real_values(self.i, self.vout)

    def step_plain(self):
        self.ex.step(1)


def _trajectory_difference(path, steps=200):
    a, b = _Fmpy(path), _Libcosim(path)
    try:
        ta = np.array([a.step_highlevel() for _ in range(steps)])
        tb = np.array([b.step_io() for _ in range(steps)])
    finally:
        a.close()
    return float(np.max(np.abs(ta - tb)))


def run(quick=False):

    repeat, min_time = (3, 0.02) if quick else (7, 0.1)
    rows = []
    for kind in KINDS:
        path = fmu_path(kind)
        name = f"fmu_step/{kind.split('_')[0]}"
        f = _Fmpy(path)
        try:
            for method, fn in (("fmpy set+doStep+get", f.step_highlevel),
                               ("fmpy ctypes (FmuAgent path)", f.step_ctypes)):
                ms = median_ms(fn, repeat=repeat, min_time=min_time)
                rows.append(row(name, 1, method, ms, kind=kind, us_per_step=ms * 1e3))
            us = f.substep_us(repeat, min_time)
            rows.append(row(name, 1, "one RK4 substep inside the FMU", us * 1e-3, kind=kind, us_per_step=us))
        finally:
            f.close()
        try:
            lc = _Libcosim(path)
        except ImportError:
            continue
        err = _trajectory_difference(path, steps=50 if quick else 200)
        for method, fn in (("libcosim set+step+get", lc.step_io), ("libcosim step", lc.step_plain)):
            ms = median_ms(fn, repeat=repeat, min_time=min_time)
            rows.append(row(name, 1, method, ms, err, kind=kind, us_per_step=ms * 1e3))
    return rows


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    for r in run(quick=quick):
        err = "" if r["error"] is None else f"  max |libcosim - fmpy| = {r['error']:.1e}"
        print(f"{r['kind']:<18} {r['method']:<32} {r['us_per_step']:8.2f} us{err}")
