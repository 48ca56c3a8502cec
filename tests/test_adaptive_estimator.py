"""The Chapter 4 estimator laws (orchestrator.control.estimator), pure numerics.

Cells and their moments come from a discrete Voronoi partition of a fine node grid built here (nearest
node -> agent), independent of the geometry module: every integral (cost, Phi_i, cell moments) is the
same node sum, so the continuous-time identities of the stability proof hold for it exactly."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from hetcov.control.estimator import AdaptiveEstimator, Weighting

CENTERS = np.array([[2.5, 2.5], [7.5, 2.5], [2.5, 7.5], [7.5, 7.5]])
SIGMA = 2.0


def features(q, centers=CENTERS, sigma=SIGMA):
    d2 = ((np.atleast_2d(q)[:, None, :] - centers[None]) ** 2).sum(-1)
    return np.exp(-d2 / (2 * sigma**2)) / (2 * np.pi * sigma**2)


class Grid:
    """Midpoint node grid on [0, 10]^2 with the discrete Voronoi partition."""

    def __init__(self, nodes=80, centers=CENTERS, sigma=SIGMA):
        x = (np.arange(nodes) + 0.5) * 10.0 / nodes
        X, Y = np.meshgrid(x, x)
        self.q = np.column_stack([X.ravel(), Y.ravel()])
        self.dA = (10.0 / nodes) ** 2
        self.K = features(self.q, centers, sigma)                   # (N, m)

    def owner(self, P):
        return np.argmin(((self.q[:, None, :] - P[None]) ** 2).sum(-1), axis=1)

    def moments(self, P):
        """Component moments (n, m), (n, m, 2) and the Voronoi neighbour pairs of the grid cells."""
        n, m = len(P), self.K.shape[1]
        own = self.owner(P)
        mass = np.zeros((n, m))
        first = np.zeros((n, m, 2))
        np.add.at(mass, own, self.K * self.dA)
        np.add.at(first, own, self.K[:, :, None] * self.q[:, None, :] * self.dA)
        return own, mass, first

    def cost(self, P, a):
        own = self.owner(P)
        return 0.5 * np.sum(((self.q - P[own]) ** 2).sum(1) * (self.K @ a)) * self.dA


def test_held_still_converges_to_box_constrained_least_squares():
    rng = np.random.default_rng(3)
    n, m, h = 3, 4, 0.05
    a_true = np.array([3.0, 0.5, 1.0, 0.5])
    a_min = 0.5
    dwell = 20                                              # steps per point
    sites = [rng.uniform(0.5, 9.5, (6, 2)) for _ in range(n)]
    t_data = 6 * dwell * h
    est = AdaptiveEstimator(n, m, a0=a_min, a_min=a_min, gamma_a=1.0, Gamma=5000.0,
                            weighting=Weighting("constant", until=t_data - 1e-9))
    samples = [[] for _ in range(n)]
    zero_phi, zero_v = np.zeros((n, m, 2)), np.zeros((n, 2))
    k = 0
    for s in range(6):
        P = np.array([sites[i][s] for i in range(n)])
        K = features(P)
        for _ in range(dwell):
            phi = K @ a_true + rng.normal(0, 0.002, n)       # noisy sensor
            est.step(k * h, h, K, phi, zero_phi, zero_v)
            for i in range(n):
                samples[i].append((K[i], phi[i]))
            k += 1
    for _ in range(4000):                                   # data frozen (w = 0), held still
        est.step(k * h, h, K, phi, zero_phi, zero_v)
        k += 1
    for i in range(n):
        A = np.array([s[0] for s in samples[i]])
        b = np.array([s[1] for s in samples[i]])
        ref = lsq_linear(A, b, bounds=(a_min, np.inf), method="bvls", tol=1e-15).x
        np.testing.assert_allclose(est.a_hat[i], ref, rtol=1e-6, atol=1e-8)
        assert np.all(est.a_hat[i] >= a_min)
    # the noise makes the least-squares answer differ from the truth: the test sees the data, not a
    assert np.abs(est.a_hat - a_true).max() > 1e-3


def test_projection_keeps_every_component_at_or_above_a_min():
    rng = np.random.default_rng(7)
    n, m, a_min = 5, 4, 0.1
    est = AdaptiveEstimator(n, m, a0=rng.uniform(0.1, 2.0, (n, m)), a_min=a_min, gamma_a=20.0,
                            Gamma=0.5, zeta=0.3)
    pairs = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [0, 4]])
    pinned_seen = 0
    for k in range(500):
        P = rng.uniform(0, 10, (n, 2))
        Phi = rng.normal(0, 5.0, (n, m, 2))                 # large, random drive terms
        v = rng.normal(0, 5.0, (n, 2))
        phi = features(P) @ np.full(m, a_min) + rng.normal(0, 0.05, n)   # noise, even negative
        before = est.a_hat.copy()
        est.step(k * 0.05, 0.05, features(P), phi, Phi, v, pairs)
        assert est.a_hat.min() >= a_min                     # exactly, no tolerance
        pinned = (before == a_min) & (est.a_hat == a_min)
        pinned_seen += pinned.sum()
    assert pinned_seen > 100                                # the bound was really hit and held


def _team_run(zeta, steps):
    """Agents circling in their own quadrant; velocity known, Phi from their grid cells."""
    grid = Grid(nodes=40)
    n, m, h = 4, 4, 0.05
    a_true = np.array([2.0, 0.2, 0.2, 1.0])
    # a prescribed path is not the coverage law, so -Phi p' is a disturbance here: a large gamma_a
    # makes the least-squares term dominate it
    est = AdaptiveEstimator(n, m, a0=0.2, a_min=0.2, gamma_a=1e4, Gamma=1.0, zeta=zeta)
    pairs = np.array([[0, 1], [0, 2], [1, 3], [2, 3]])
    centres = CENTERS
    radius = 1.5
    for k in range(steps):
        t = k * h
        ang = 0.6 * t + np.arange(n)
        P = centres + radius * np.column_stack([np.cos(ang), np.sin(ang)])
        V = radius * 0.6 * np.column_stack([-np.sin(ang), np.cos(ang)])
        _, mass, first = grid.moments(P)
        Phi = first - mass[:, :, None] * P[:, None, :]
        est.step(t, h, features(P), features(P) @ a_true, Phi, V, pairs)
    return est, a_true


@pytest.mark.slow
def test_rich_paths_with_consensus_converge_to_true_a():
    est, a_true = _team_run(zeta=2.0, steps=1000)
    alone, _ = _team_run(zeta=0.0, steps=1000)
    err = np.linalg.norm(est.a_hat - a_true, axis=1) / np.linalg.norm(a_true)
    err_alone = np.linalg.norm(alone.a_hat - a_true, axis=1) / np.linalg.norm(a_true)
    assert err.max() < 0.03, err
    assert est.spread() < 0.03 * np.linalg.norm(a_true)
    assert err_alone.max() > 5 * err.max()                  # consensus is what made it converge


def test_lyapunov_function_non_increasing_single_integrators():
    """Thesis eq. (4.17), single integrators p' = -k (p - C_hat), outer period = step."""
    grid = Grid(nodes=60)
    rng = np.random.default_rng(11)
    n, m, h, kgain = 5, 4, 0.01, 1.0
    a_true = np.array([2.0, 0.5, 0.5, 1.0])
    a_min = 0.5
    Gamma = 0.5
    est = AdaptiveEstimator(n, m, a0=a_min, a_min=a_min, gamma_a=5.0, Gamma=Gamma)
    P = rng.uniform(0.5, 4.0, (n, 2))
    V = []
    for k in range(400):
        own, mass, first = grid.moments(P)
        m_hat = np.einsum("im,im->i", mass, est.a_hat)
        C_hat = np.einsum("imk,im->ik", first, est.a_hat) / m_hat[:, None]
        vel = -kgain * (P - C_hat)
        V.append(grid.cost(P, a_true) + est.estimation_energy(a_true))
        Phi = first - mass[:, :, None] * P[:, None, :]
        est.step(k * h, h, features(P), features(P) @ a_true, Phi, vel)
        P = P + h * vel
    V = np.array(V)
    dV = np.diff(V)
    assert V[-1] < 0.9 * V[0]
    assert dV.max() <= 1e-9 * V[0], dV.max()


def test_weighting_kinds():
    w = Weighting("constant", until=2.0)
    assert w(1.9) == 1.0 and w(2.1) == 0.0
    e = Weighting("exponential", rate=0.5)
    assert e(0.0) == 1.0 and abs(e(2.0) - np.exp(-1.0)) < 1e-15


def test_memory_forms_against_their_closed_forms():
    """Lambda' = -beta Lambda + w K K^T: with K held, Lambda(t) = (1 - e^-beta t)/beta K K^T (forgetting);
    beta -> inf: Lambda = K K^T of the latest sample (instantaneous, the thesis code's alpha = 1);
    beta = 0: t K K^T (integral). lambda alike, so lambda = Lambda a for a noise-free sensor."""
    rng = np.random.default_rng(11)
    n, m, h, steps, beta = 2, 4, 0.05, 40, 0.7
    a_true = np.array([2.0, 0.2, 0.5, 1.0])
    ests = {mem: AdaptiveEstimator(n, m, 0.2, 0.2, gamma_a=1.0, Gamma=1e-9, memory=mem, forgetting=beta)
            for mem in ("integral", "forgetting", "instantaneous")}
    P = rng.uniform(1, 9, (n, 2))
    K = features(P)
    for k in range(steps):
        for est in ests.values():
            est.step((k + 1) * h, h, K, K @ a_true, np.zeros((n, m, 2)), np.zeros((n, 2)))
    T = steps * h
    KK = K[:, :, None] * K[:, None, :]
    np.testing.assert_allclose(ests["integral"].Lam, T * KK, rtol=1e-12)
    np.testing.assert_allclose(ests["forgetting"].Lam, -np.expm1(-beta * T) / beta * KK, rtol=1e-12)
    np.testing.assert_allclose(ests["instantaneous"].Lam, KK, rtol=1e-15)
    for est in ests.values():
        np.testing.assert_allclose(est.lam, np.einsum("imj,j->im", est.Lam, a_true), rtol=1e-12)
    # a new sample replaces the old one entirely in the instantaneous form
    Q = rng.uniform(1, 9, (n, 2))
    ests["instantaneous"].step(T + h, h, features(Q), features(Q) @ a_true, np.zeros((n, m, 2)), np.zeros((n, 2)))
    np.testing.assert_allclose(ests["instantaneous"].Lam, features(Q)[:, :, None] * features(Q)[:, None, :])
    with pytest.raises(ValueError):
        AdaptiveEstimator(n, m, 0.2, 0.2, memory="forgetting")          # needs a rate


def test_per_parameter_gains_and_bounds():
    """A diagonal Gamma scales each component's rate; each component has its own bound."""
    n, m = 1, 3
    a_min = np.array([0.1, 0.2, 0.3])
    est = AdaptiveEstimator(n, m, 1.0, a_min, gamma_a=0.0, Gamma=np.array([1.0, 2.0, 1e-6]))
    Phi = np.zeros((n, m, 2))
    Phi[0, :, 0] = 1.0                                           # drive -Phi p' = -v_x on every component
    est.step(0.0, 0.1, np.zeros((n, m)), np.zeros(n), Phi, np.array([[1.0, 0.0]]))
    np.testing.assert_allclose(est.a_hat[0], [1.0 - 0.1, 1.0 - 0.2, 1.0 - 1e-7], rtol=1e-12)
    for _ in range(100):
        est.step(0.0, 0.1, np.zeros((n, m)), np.zeros(n), Phi, np.array([[1.0, 0.0]]))
    assert est.a_hat[0].tolist() == [0.1, 0.2, pytest.approx(1.0 - 101e-7)]
