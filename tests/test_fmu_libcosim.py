"""The same FMUs stepped by libcosimpy (libcosim: an independent FMI master) give fmpy's trajectory."""

import numpy as np
import pytest
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from fmu_support import OUTPUTS, Slave, fmu  # noqa: E402

H = 0.05
STEPS = 120
CASES = {
    "single_integrator": {"x0": 1.0, "y0": 8.0, "heading0": 0.5},
    "double_integrator": {"x0": 9.0, "y0": 2.0, "vx0": -1.0, "vy0": 0.5, "k1": 2.5},
    "unicycle": {"x0": 8.0, "y0": 1.0, "heading0": 2.5, "controller": 0},
    "unicycle_projection": {"x0": 2.0, "y0": 2.0, "heading0": -1.0, "controller": 1},
}


def setpoints(k):
    """A moving setpoint: a new (x_ref, y_ref, mass) every 20 steps."""
    j = k // 20
    return 5.0 + 3.0 * np.cos(j), 5.0 + 3.0 * np.sin(j), 0.5 + 0.1 * j


def run_libcosim(kind, parameters):
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu(kind)), instance_name=kind))
    variables = {v.name.decode(): v for v in execution.slave_variables(index)}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator)
    for name, value in parameters.items():
        if variables[name].type == 1:  # Integer
            assert execution.integer_initial_value(index, variables[name].reference, int(value))
        else:
            assert execution.real_initial_value(index, variables[name].reference, float(value))
    inputs = [variables[n].reference for n in ("x_ref", "y_ref", "mass")]
    outputs = [variables[n].reference for n in OUTPUTS]
    for ref, value in zip(inputs, setpoints(0)):
        assert execution.real_initial_value(index, ref, value)
    rows = []
    for k in range(STEPS):
        if k > 0:
            assert manipulator.slave_real_values(index, inputs, list(setpoints(k)))
        assert execution.step(1)
        rows.append(observer.last_real_values(index, outputs))
    return np.array(rows)


def run_fmpy(kind, parameters, libcosim_clock=False):
    """libcosim keeps time in integer nanoseconds and passes h = t[k+1] - t[k] of the times in seconds,
    which differs from H in the last bits; with libcosim_clock fmpy is given exactly those steps."""
    x_ref, y_ref, mass = setpoints(0)
    s = Slave(kind, parameters, {"x_ref": x_ref, "y_ref": y_ref, "mass": mass})
    ns = int(round(H * 1e9))
    rows = []
    for k in range(STEPS):
        s.set(**dict(zip(("x_ref", "y_ref", "mass"), setpoints(k))))
        t0, t1 = (k * ns / 1e9, (k + 1) * ns / 1e9) if libcosim_clock else (k * H, (k + 1) * H)
        s.fmu.doStep(currentCommunicationPoint=t0, communicationStepSize=t1 - t0)
        rows.append(s.outputs())
    s.close()
    return np.array(rows)


@pytest.mark.parametrize("case", list(CASES))
def test_libcosim_trajectory_equals_fmpy(case):
    kind = case.removesuffix("_projection")
    a = run_libcosim(kind, CASES[case])
    assert a.shape == (STEPS, 5) and np.all(np.isfinite(a))
    assert np.array_equal(a, run_fmpy(kind, CASES[case], libcosim_clock=True))  # bit for bit
    np.testing.assert_allclose(a, run_fmpy(kind, CASES[case]), rtol=0, atol=1e-11)
    assert np.ptp(a[:, 0]) > 1.0  # the agent really moved, following the setpoints
