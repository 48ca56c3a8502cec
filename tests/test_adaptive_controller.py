"""AdaptiveController on the real geometry and density modules (exact cells and moments)."""

import numpy as np
import pytest

from hetcov.control.adaptive import AdaptiveController
from hetcov.control.euclidean import EuclideanController
from hetcov.density import make_density
from hetcov.geometry.region import Region
from hetcov.scenario.schema import Density

C1 = [1.6666666666666667, 5.0, 8.333333333333334]
SPEC = {"kind": "basis", "sigma": 1.8, "centers": [[x, y] for x in C1 for y in C1],
        "weights": [1000, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1000], "constant": 2.1727e-06,
        "normalise": True}
RANDOM = np.array([[0.3, 8.6], [9.2, 8.9], [7.0, 0.2], [1.9, 0.6], [8.7, 1.5], [4.2, 7.2]])


def poses_of(P, V=None):
    out = np.zeros((len(P), 5))
    out[:, :2] = P
    if V is not None:
        out[:, 3:5] = V
    return out


@pytest.fixture(scope="module")
def setup():
    region = Region.from_preset("square")
    density = make_density(Density.parse(SPEC), region)
    unit = float(np.sum(SPEC["weights"]) / np.sum(density.a))
    return region, density, unit


def test_knowing_a_gives_the_known_density_controller(setup):
    region, density, unit = setup
    n = len(RANDOM)
    ctl = AdaptiveController(region, density, n, a_hat0=np.asarray(density.a) * unit, unit=unit)
    alive = np.ones(n, bool)
    got = ctl.step(0.0, poses_of(RANDOM), alive)
    ref = EuclideanController(region, density).step(0.0, poses_of(RANDOM), alive)
    np.testing.assert_allclose(got.centroids, ref.centroids, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.masses, ref.masses, rtol=1e-9)
    assert got.H == pytest.approx(ref.H, rel=1e-12)
    assert got.extras["param_error"] == pytest.approx(0.0, abs=1e-9)


def test_initial_estimate_steers_differently_and_reports_true_cost(setup):
    region, density, unit = setup
    n = len(RANDOM)
    ctl = AdaptiveController(region, density, n, unit=unit)          # a_hat0 = a_min everywhere
    alive = np.ones(n, bool)
    got = ctl.step(0.0, poses_of(RANDOM), alive)
    ref = EuclideanController(region, density).step(0.0, poses_of(RANDOM), alive)
    assert np.abs(got.centroids - ref.centroids).max() > 0.1        # steered by phi_hat, not phi
    assert got.H == pytest.approx(ref.H, rel=1e-12)                 # cost under the true phi
    a_err = np.linalg.norm(np.full(9, 0.1) - np.asarray(SPEC["weights"]))
    assert got.extras["param_error"] == pytest.approx(a_err, rel=1e-9)
    assert got.extras["a_hat"].shape == (n, 9)


def test_lost_agent_gets_no_cell_and_is_frozen(setup):
    region, density, unit = setup
    n = len(RANDOM)
    ctl = AdaptiveController(region, density, n, unit=unit, Gamma=4.0)
    alive = np.ones(n, bool)
    alive[2] = False
    d = ctl.step(0.0, poses_of(RANDOM), alive)
    assert np.isnan(d.centroids[2]).all() and d.masses[2] == 0
    np.testing.assert_array_equal(d.setpoints[2], RANDOM[2])
    before = ctl.est.a_hat[2].copy()
    ctl.observe(0.05, 0.05, poses_of(RANDOM, np.ones((n, 2))), alive)
    np.testing.assert_array_equal(ctl.est.a_hat[2], before)


def test_lyapunov_non_increasing_with_exact_geometry(setup):
    """Eq. (4.17) for single integrators, outer period = comm step, the master's call order."""
    region, density, unit = setup
    n, h, k = len(RANDOM), 0.01, 1.0
    ctl = AdaptiveController(region, density, n, unit=unit, gamma_a=20.0, Gamma=4.0,
                             a_hat0=np.asarray(density.a) * unit * 0.5 + 0.1)
    P = RANDOM.copy()
    alive = np.ones(n, bool)
    V = []
    for step in range(150):
        d = ctl.step(step * h, poses_of(P), alive)
        V.append(d.H + ctl.est.estimation_energy(ctl.a_true))
        vel = -k * (P - d.setpoints)
        P = P + h * vel
        ctl.observe((step + 1) * h, h, poses_of(P, vel), alive)
    dV = np.diff(V)
    assert V[-1] < V[0]
    assert dV.max() <= 1e-6 * abs(V[0]), dV.max()


def test_summary_and_artifacts(setup):
    region, density, unit = setup
    n = len(RANDOM)
    ctl = AdaptiveController(region, density, n, unit=unit, zeta=1.0, Gamma=4.0)
    alive = np.ones(n, bool)
    P = RANDOM.copy()
    for step in range(5):
        d = ctl.step(step * 0.05, poses_of(P), alive)
        vel = -6 * (P - d.setpoints)
        P = P + 0.05 * vel
        ctl.observe((step + 1) * 0.05, 0.05, poses_of(P, vel), alive)
    s = ctl.summary()
    assert s["parameter_error_final"] < s["parameter_error_initial"]
    assert s["estimate_spread_final"] >= 0
    art = ctl.artifacts()["final_estimates.npz"]
    assert art["a_hat"].shape == (n, 9) and art["centers"].shape == (9, 2)
    np.testing.assert_allclose(art["a_true"], SPEC["weights"], rtol=1e-9)


def test_estimated_constant_is_one_more_basis_function(setup):
    """estimate_constant: parameters [a_1..a_9, a_0], a_0 the weight of 1/|Q| (constant x area);
    knowing them all is the known-density controller, the sensor's phi includes the constant, and
    H_estimated is the true cost at the estimated centroids."""
    region, density, unit = setup
    n = len(RANDOM)
    a_full = np.append(np.asarray(density.a), density.constant * region.area) * unit
    ctl = AdaptiveController(region, density, n, unit=unit, estimate_constant=True, a_hat0=a_full,
                             a_min=np.append(np.full(9, 0.1), 2.1727e-4), memory="instantaneous")
    assert ctl.m == 10 and ctl.a_true[9] * unit == pytest.approx(2.1727e-06 * 100)
    alive = np.ones(n, bool)
    got = ctl.step(0.0, poses_of(RANDOM), alive)
    ref = EuclideanController(region, density).step(0.0, poses_of(RANDOM), alive)
    np.testing.assert_allclose(got.centroids, ref.centroids, rtol=0, atol=1e-9)
    assert got.extras["H_estimated"] == pytest.approx(ref.H_centroid, rel=1e-9)
    K = ctl.features(RANDOM)
    assert K.shape == (n, 10) and np.allclose(K[:, 9], 1 / region.area)
    np.testing.assert_allclose(K @ ctl.a_true, density(RANDOM), rtol=1e-12)
    # the true phi measured at rest: a_hat stays at the truth
    ctl.observe(0.05, 0.05, poses_of(RANDOM), alive)
    np.testing.assert_allclose(ctl.est.a_hat, np.tile(ctl.a_true, (n, 1)), rtol=1e-12)
    # from a_min the steering estimate differs, and H_estimated is the cost at those centroids
    low = AdaptiveController(region, density, n, unit=unit, estimate_constant=True,
                             a_min=np.append(np.full(9, 0.1), 2.1727e-4))
    d = low.step(0.0, poses_of(RANDOM), alive)
    H_at = sum(0.5 * _cost_of(region, density, c, RANDOM, i) for i, c in enumerate(d.centroids))
    assert d.extras["H_estimated"] == pytest.approx(H_at, rel=1e-4) and d.extras["H_estimated"] > ref.H_centroid


def _cost_of(region, density, x, points, i):
    """int over agent i's cell of |q - x|^2 phi by midpoint sums on a fine grid (independent)."""
    g = (np.arange(400) + 0.5) * 10 / 400
    X, Y = np.meshgrid(g, g)
    q = np.column_stack([X.ravel(), Y.ravel()])
    own = np.argmin(((q[:, None, :] - points[None]) ** 2).sum(-1), axis=1) == i
    return float(np.sum(((q[own] - x) ** 2).sum(1) * density(q[own])) * (10 / 400) ** 2)
