"""Single and double integrator FMUs against closed forms (Co-Simulation RK4 and Model Exchange CVode)."""

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.linalg import expm

from fmu_support import Slave, fmu

K, K1, K2 = 6.0, 3.0, 2.0


def single_exact(t, p0, c, k=K):
    return c + (np.asarray(p0) - c) * np.exp(-k * np.asarray(t))[..., None]


def double_exact(t, p0, v0, c, mass=1.0, k1=K1, k2=K2):
    """p'' + k2 p' + k1 M p = k1 M C, per coordinate, by the matrix exponential of its 2x2 system."""
    a = np.array([[0.0, 1.0], [-k1 * mass, -k2]])
    e = expm(a[None] * np.atleast_1d(t)[:, None, None])          # (k, 2, 2)
    z = np.stack([np.subtract(p0, c), np.asarray(v0, float)])   # rows: position error, velocity
    zt = np.einsum("kij,jd->kid", e, z)                           # (k, 2, 2 coordinates)
    return np.column_stack([c[0] + zt[:, 0, 0], c[1] + zt[:, 0, 1], zt[:, 1, 0], zt[:, 1, 1]])


def test_outputs_valid_before_first_step():
    s = Slave("single_integrator", {"x0": 2.0, "y0": -1.0, "heading0": 0.7}, {"x_ref": 5.0, "y_ref": 3.0})
    x, y, heading, vx, vy = s.outputs()
    assert (x, y) == (2.0, -1.0)
    assert (vx, vy) == (-K * (2.0 - 5.0), -K * (-1.0 - 3.0))
    assert heading == pytest.approx(np.arctan2(vy, vx))
    s = Slave("double_integrator", {"x0": 1.0, "y0": 2.0, "vx0": 0.0, "vy0": 0.0, "heading0": -2.0},
              {"x_ref": 5.0, "y_ref": 3.0})
    assert list(s.outputs()) == [1.0, 2.0, -2.0, 0.0, 0.0]  # at rest: heading0


def test_single_integrator_closed_form():
    p0, c = np.array([1.0, 9.0]), np.array([7.5, 2.25])
    s = Slave("single_integrator", {"x0": p0[0], "y0": p0[1], "solver_step": 1e-3}, {"x_ref": c[0], "y_ref": c[1]})
    t, out = s.run(0.05, 40)
    exact = single_exact(t, p0, c)
    assert np.max(np.abs(out[:, :2] - exact)) < 1e-8
    assert np.max(np.abs(out[:, 3:5] - (-K) * (exact - c))) < 1e-7
    assert s.fmu_time() == pytest.approx(2.0, abs=1e-15)


def test_rk4_is_fourth_order():
    """Halving solver_step divides the error by ~16: the FMU really integrates with RK4."""
    p0, c = np.array([0.0, 0.0]), np.array([4.0, -3.0])
    errors = []
    for step in (0.04, 0.02):
        s = Slave("single_integrator", {"solver_step": step}, {"x_ref": c[0], "y_ref": c[1]})
        s.step(0.4)
        errors.append(np.max(np.abs(s.outputs()[:2] - single_exact(0.4, p0, c))))
    assert 14.0 < errors[0] / errors[1] < 18.0


@pytest.mark.parametrize("mass, v0", [(1.0, (0.0, 0.0)), (0.37, (1.5, -2.0)), (0.0, (1.0, 0.5))])
def test_double_integrator_closed_form(mass, v0):
    p0, c = np.array([8.0, 1.0]), np.array([2.0, 6.0])
    s = Slave("double_integrator", {"x0": p0[0], "y0": p0[1], "vx0": v0[0], "vy0": v0[1], "solver_step": 1e-3},
              {"x_ref": c[0], "y_ref": c[1], "mass": mass})
    t, out = s.run(0.1, 50)
    exact = double_exact(t, p0, v0, c, mass)
    assert np.max(np.abs(out[:, [0, 1, 3, 4]] - exact)) < 1e-8


def test_zero_order_hold_moving_setpoint():
    """Inputs set between steps are held over the step: piecewise closed form, segment by segment."""
    rng = np.random.default_rng(3)
    setpoints = rng.uniform(0, 10, size=(12, 2))
    p = np.array([5.0, 5.0])
    s = Slave("single_integrator", {"x0": p[0], "y0": p[1], "solver_step": 1e-3})
    d = Slave("double_integrator", {"x0": p[0], "y0": p[1], "solver_step": 1e-3})
    pv = np.array([5.0, 5.0, 0.0, 0.0])
    h = 0.25
    for c in setpoints:
        out = s.step(h, x_ref=c[0], y_ref=c[1])
        p = single_exact(h, p, c)
        assert np.max(np.abs(out[:2] - p)) < 1e-8
        out = d.step(h, x_ref=c[0], y_ref=c[1])
        pv = double_exact(h, pv[:2], pv[2:], c)[0]
        assert np.max(np.abs(out[[0, 1, 3, 4]] - pv)) < 1e-8


@pytest.mark.parametrize("h", [0.0237, 0.015, 0.1 + 1e-7, 0.003])
def test_step_not_multiple_of_solver_step(h):
    """The last substep is shortened: the state is exact at t + h and the FMU time is t + h."""
    c = np.array([3.0, 4.0])
    s = Slave("single_integrator", {"solver_step": 0.005}, {"x_ref": c[0], "y_ref": c[1]})
    for i in range(20):
        s.step(h)
        assert s.fmu_time() == s.t
    assert np.max(np.abs(s.outputs()[:2] - single_exact(s.t, [0.0, 0.0], c))) < 1e-8


def test_no_time_drift_over_many_steps():
    c = np.array([1.0, 2.0])
    s = Slave("double_integrator", {"solver_step": 0.01}, {"x_ref": c[0], "y_ref": c[1], "mass": 0.2})
    t, out = s.run(0.1, 300)
    assert s.fmu_time() == pytest.approx(30.0, abs=1e-12)
    exact = double_exact([30.0], [0.0, 0.0], [0.0, 0.0], c, 0.2)[0]
    assert np.max(np.abs(out[-1, [0, 1, 3, 4]] - exact)) < 1e-8


def test_heading_is_direction_of_travel_and_held_at_rest():
    s = Slave("single_integrator", {"heading0": 1.0})
    assert s.outputs()[2] == 1.0                        # at rest at the setpoint: heading0
    out = s.step(0.05, x_ref=-3.0, y_ref=-3.0)
    assert out[2] == pytest.approx(np.arctan2(out[4], out[3]))
    assert out[2] == pytest.approx(-3 * np.pi / 4)
    for _ in range(200):
        out = s.step(0.05)
    assert np.hypot(out[3], out[4]) < 1e-9
    assert out[2] == pytest.approx(-3 * np.pi / 4)      # arrived: the last direction is held


@pytest.mark.parametrize("kind", ["single_integrator", "double_integrator"])
@pytest.mark.parametrize("start, goal", [((5.0, 5.0), (5.0, 5.0)), ((1e9, -1e9), (0.0, 0.0)),
                                         ((0.0, 0.0), (-1e12, 3e11))])
def test_finite_for_extreme_starts(kind, start, goal):
    s = Slave(kind, {"x0": start[0], "y0": start[1]}, {"x_ref": goal[0], "y_ref": goal[1]})
    _, out = s.run(0.05, 200)
    assert np.all(np.isfinite(out))
    t = np.arange(201) * 0.05
    if kind == "single_integrator":
        exact = single_exact(t, start, np.array(goal))
    else:
        exact = double_exact(t, start, (0.0, 0.0), goal)[:, :2]
    scale = max(1.0, np.hypot(*np.subtract(start, goal)))
    assert np.max(np.abs(out[:, :2] - exact)) < 1e-6 * scale  # RK4 at the default solver_step


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["single_integrator", "double_integrator"])
def test_model_exchange_cvode_matches_closed_form(kind):
    p0, c = (1.0, 9.0), (7.0, 2.0)
    start = {"x0": p0[0], "y0": p0[1], "x_ref": c[0], "y_ref": c[1]}
    if kind == "double_integrator":
        start |= {"vx0": 0.5, "vy0": -1.0, "mass": 0.6}
    r = simulate_fmu(str(fmu(kind)), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10,
                     start_values=start, stop_time=5.0, output_interval=0.1, output=["x", "y", "vx", "vy"])
    got = np.column_stack([r["x"], r["y"], r["vx"], r["vy"]])
    if kind == "single_integrator":
        pos = single_exact(r["time"], p0, np.array(c))
        exact = np.column_stack([pos, -K * (pos - c)])
    else:
        exact = double_exact(r["time"], p0, (0.5, -1.0), c, 0.6)
    assert np.max(np.abs(got - exact)) < 1e-6
