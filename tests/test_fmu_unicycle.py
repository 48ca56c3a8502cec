"""Unicycle FMU: convergence, saturation, Lyapunov function of the polar law, robustness, ME vs CS."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_support import Slave, fmu

GOAL = np.array([5.0, 5.0])
STARTS = [(x, y) for x in (0.5, 5.0, 9.5) for y in (0.5, 5.0, 9.5) if (x, y) != (5.0, 5.0)]
HEADINGS = np.linspace(-np.pi, np.pi, 8, endpoint=False)
POLAR, PROJECTION = 0, 1


def polar_coordinates(out, goal=GOAL):
    fx, fy = goal[0] - out[:, 0], goal[1] - out[:, 1]
    rho = np.hypot(fx, fy)
    theta = np.arctan2(fy, fx)
    alpha = np.angle(np.exp(1j * (theta - out[:, 2])))
    return rho, theta, alpha


def run(parameters, goal=GOAL, h=0.05, n=200):
    s = Slave("unicycle", parameters, {"x_ref": goal[0], "y_ref": goal[1]})
    return s.run(h, n, extra=("omega", "v", "phi"))


def test_polar_reaches_goal_from_grid():
    for x0, y0 in STARTS:
        for heading in HEADINGS:
            t, out = run({"x0": x0, "y0": y0, "heading0": heading, "controller": POLAR}, n=200)
            rho, _, _ = polar_coordinates(out)
            assert rho[-1] < 1e-6, (x0, y0, heading)
            assert np.all(np.isfinite(out))


def test_projection_reaches_goal_from_grid():
    """The projection law (thesis eq. 3.5-3.6) gets close fast but then creeps: on its slow manifold
    cos(alpha) = rho the distance obeys rho' = -rho^3, so 1/rho^2 grows at rate exactly 2."""
    for x0, y0 in STARTS:
        for heading in HEADINGS:
            t, out = run({"x0": x0, "y0": y0, "heading0": heading, "controller": PROJECTION}, h=0.1, n=400)
            rho, _, alpha = polar_coordinates(out)
            assert rho[200] < 0.05, (x0, y0, heading)
            assert np.all(np.diff(rho) <= 1e-12)
            if rho[200] > 1e-3:  # on the slow manifold
                assert np.cos(alpha[-1]) == pytest.approx(rho[-1], rel=1e-2)
                rate = (rho[-1] ** -2 - rho[200] ** -2) / (t[-1] - t[200])
                assert rate == pytest.approx(2.0, rel=1e-2)


@pytest.mark.parametrize("controller", [POLAR, PROJECTION])
def test_turn_rate_and_speed_limits_hold_at_every_sample(controller):
    omega_max, v_max, h = 0.8, 1.5, 0.05
    peak = 0.0
    for x0, y0 in STARTS[::2]:
        for heading in HEADINGS[::3]:
            t, out = run({"x0": x0, "y0": y0, "heading0": heading, "controller": controller,
                          "omega_max": omega_max, "v_max": v_max}, h=h, n=100)
            omega, v, phi = out[:, 5], out[:, 6], out[:, 7]
            assert np.max(np.abs(omega)) <= omega_max
            assert np.max(np.abs(v)) <= v_max
            assert np.max(np.hypot(out[:, 3], out[:, 4])) <= v_max * (1 + 1e-15)
            # between samples too: RK4 averages clipped stage rates, so |dphi| <= omega_max h
            assert np.max(np.abs(np.diff(phi))) <= omega_max * h * (1 + 1e-12)
            peak = max(peak, np.max(np.abs(omega)))
    assert peak == pytest.approx(omega_max)  # the limit was active


def test_default_turn_rate_limit_is_pi():
    t, out = run({"x0": 9.0, "y0": 1.0, "heading0": 2.0}, n=40)
    assert np.max(np.abs(out[:, 5])) == pytest.approx(np.pi)
    assert np.max(np.abs(np.diff(out[:, 7]))) <= np.pi * 0.05 * (1 + 1e-12)


def test_polar_lyapunov_function_non_increasing():
    """V = rho^2/2 + (alpha^2 + h theta^2)/2 (thesis eq. 3.8 for one unicycle, point goal): its derivative
    -gamma cos^2(alpha) rho^2 - k3 alpha^2 (eq. 3.13) is <= 0 without turn-rate saturation. Checked away
    from the rest radius, where the law is switched off on purpose."""
    for h_gain in (1.0, 2.5):
        for x0, y0 in STARTS:
            for heading in HEADINGS:
                t, out = run({"x0": x0, "y0": y0, "heading0": heading, "omega_max": 0.0, "h": h_gain}, n=120)
                rho, theta, alpha = polar_coordinates(out)
                lyap = 0.5 * rho**2 + 0.5 * (alpha**2 + h_gain * theta**2)
                active = (rho[:-1] > 1e-6) & (rho[1:] > 1e-6)
                assert np.all(np.diff(lyap)[active] <= 1e-12 * lyap[0]), (x0, y0, heading)
                assert lyap[-1] < lyap[0]


def test_polar_alpha_zero_and_pi_and_at_goal():
    cases = [
        ({"x0": 0.0, "y0": 5.0, "heading0": 0.0}, "alpha = 0"),          # goal straight ahead
        ({"x0": 10.0, "y0": 5.0, "heading0": 0.0}, "alpha = pi"),        # goal straight behind
        ({"x0": 0.0, "y0": 5.0, "heading0": np.pi}, "alpha = -pi"),
        ({"x0": 5.0, "y0": 5.0, "heading0": 1.0}, "at the goal"),
    ]
    for controller in (POLAR, PROJECTION):
        for params, label in cases:
            t, out = run({**params, "controller": controller}, n=200)
            assert np.all(np.isfinite(out)), label
            assert np.hypot(*(out[-1, :2] - GOAL)) < 1e-6 or controller == PROJECTION, label
    t, out = run({"x0": 5.0, "y0": 5.0, "heading0": 1.0}, n=10)
    assert np.all(out[:, 3:7] == 0.0) and np.all(out[:, 2] == 1.0)  # at the goal: at rest, heading kept


@pytest.mark.parametrize("controller", [POLAR, PROJECTION])
def test_huge_distances_stay_finite(controller):
    for goal in (np.array([1e9, -1e9]), np.array([-3e12, 2e12])):
        t, out = run({"x0": 0.0, "y0": 0.0, "heading0": 0.3, "controller": controller}, goal=goal, n=200)
        assert np.all(np.isfinite(out))
        rho, _, _ = polar_coordinates(out, goal)
        assert rho[-1] < rho[0]


def test_heading_output_is_wrapped_phi():
    t, out = run({"x0": 9.0, "y0": 9.0, "heading0": 7.0}, n=50)
    assert np.all(out[:, 2] > -np.pi) and np.all(out[:, 2] <= np.pi)
    assert np.allclose(np.exp(1j * out[:, 2]), np.exp(1j * out[:, 7]))
    assert out[0, 7] == 7.0


@pytest.mark.slow
@pytest.mark.parametrize("controller", [POLAR, PROJECTION])
def test_model_exchange_cvode_matches_co_simulation(controller):
    params = {"x0": 8.0, "y0": 2.0, "heading0": 2.0, "controller": controller}
    r = simulate_fmu(str(fmu("unicycle")), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10,
                     start_values={**params, "x_ref": GOAL[0], "y_ref": GOAL[1]}, stop_time=4.0,
                     output_interval=0.1, output=["x", "y", "phi"])
    s = Slave("unicycle", {**params, "solver_step": 1e-3}, {"x_ref": GOAL[0], "y_ref": GOAL[1]})
    t, out = s.run(0.1, 40, extra=("phi",))
    me = np.column_stack([r["x"], r["y"], r["phi"]])
    assert np.max(np.abs(me - out[:, [0, 1, 5]])) < 1e-6


SIMULINK = 2
V_WHEEL = 0.1 * np.pi       # the Simulink block: wheel radius 0.1 m x wheel-speed range pi rad/s


def simulink_chart(t_end, start, heading0, goal, v_max=V_WHEEL):
    """The thesis' Simulink unicycle written out from its charts, integrated by scipy (an independent
    method): alpha = -phi + atan2(.) unwrapped, v = gamma cos(alpha) rho, omega = 2 k alpha + gamma
    cos(alpha) sin(alpha) (alpha + h theta) / alpha with [k; gamma; h] = [1; 3; 1], v clipped through
    the wheel speed."""
    from scipy.integrate import solve_ivp

    def f(t, z):
        x, y, ph = z
        rho = np.hypot(goal[0] - x, goal[1] - y)
        th = np.arctan2(goal[1] - y, goal[0] - x)
        al = -ph + th
        v = float(np.clip(3 * np.cos(al) * rho, -v_max, v_max))
        w = 2 * 1 * al + 3 * np.cos(al) * np.sin(al) * (al + 1 * th) / al
        return [v * np.cos(ph), v * np.sin(ph), w]

    def near(t, z):                     # the chart is rough where the bearing of the goal is noise
        return np.hypot(goal[0] - z[0], goal[1] - z[1]) - 1e-3
    near.terminal = True
    return solve_ivp(f, (0, t_end), [start[0], start[1], heading0], rtol=1e-10, atol=1e-12,
                     dense_output=True, events=near)


@pytest.mark.parametrize("start, heading0", [((1.0, 2.0), 0.3), ((8.0, 8.5), 2.0 * np.pi + 0.4),
                                             ((5.2, 4.1), -4.0), ((0.5, 9.0), np.pi - 0.1)])
def test_simulink_law_matches_the_thesis_chart(start, heading0):
    params = {"x0": start[0], "y0": start[1], "heading0": heading0, "controller": SIMULINK,
              "omega_max": 0.0, "v_max": V_WHEEL, "solver_step": 1e-3}
    t, out = run(params, h=0.1, n=300, goal=GOAL)
    sol = simulink_chart(30.0, start, heading0, GOAL)
    upto = t <= sol.t[-1]
    ref = sol.sol(t[upto])
    assert np.max(np.abs(out[upto, :2] - ref[:2].T)) < 1e-5    # RK4 across the kinks of the clip
    assert np.max(np.abs(out[upto, 7] - ref[2])) < 1e-5       # phi, unwrapped as in the chart
    assert np.max(np.abs(out[:, 6])) <= V_WHEEL * (1 + 1e-15)  # |v| <= 0.314 m/s
    assert np.hypot(*(out[-1, :2] - GOAL)) < 1e-3


def test_simulink_law_differs_from_eq_3_7():
    """Unwrapped alpha: from heading 2 pi the chart turns a full circle back; eq. 3.7 (wrapped) does not.
    And the turn rate is not limited."""
    common = {"x0": 2.0, "y0": 5.0, "heading0": 2 * np.pi, "omega_max": 0.0, "v_max": V_WHEEL}
    _, sim = run({**common, "controller": SIMULINK}, h=0.05, n=400)
    _, pol = run({**common, "controller": POLAR}, h=0.05, n=400)
    assert abs(sim[-1, 7]) < 0.1 and abs(pol[-1, 7] - 2 * np.pi) < 0.1
    assert np.max(np.abs(sim[:, 5])) > np.pi                   # omega beyond Table 3.1's pi


def test_simulink_law_turns_on_the_spot_at_the_goal():
    t, out = run({"x0": 5.0, "y0": 5.0, "heading0": 1.0, "controller": SIMULINK}, n=200)
    assert np.all(out[:, :2] == GOAL) and np.all(np.isfinite(out))
    assert abs(out[-1, 2]) < 1e-6                               # atan2(0, 0) = 0: heading -> 0
