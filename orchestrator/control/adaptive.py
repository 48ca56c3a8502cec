"""Adaptive coverage (thesis Chapter 4): every agent learns its own estimate of the density and
steers by it.

The true density is a `Basis` phi = K(q)^T a + c: Gaussian basis functions K_j (each the pdf of
N(c_j, sigma^2 I)) and a constant c. Agent i holds a_hat_i and steers to the centroid of its cell
under phi_hat_i = K^T a_hat_i + c. With `estimate_constant` the constant is estimated too, as the
weight of one more basis function K_0 = 1/|Q| (the thesis code's m + 1 parameters); otherwise it is
known. The estimator (control.estimator) is integrated after every communication step from the
agent's measured pose, real velocity (FMU outputs vx, vy) and the sensor reading phi(p_i) (+ optional
Gaussian noise). Costs are under the TRUE phi: H, H_centroid, and H_estimated = 1/2 sum_i
int_{V_i} |q - C_hat_i|^2 phi at the agents' estimated centroids, the figure the thesis plotted.

Units. The density is normalised over Q, phi = (K^T w + c_raw) / Z with w the scenario's `weights`
and c_raw its `constant`. The estimator works in the units of what the sensor measures (the normalised
phi): the true parameter is a = w / Z (the constant's a_0 = c_raw |Q| / Z). The scenario's `a_min`
and `a_hat0` are given in the units of `weights` (the constant's in those of c_raw |Q|), as in thesis
Table 4.1, and divided by the same Z; `Gamma` and `gamma_a` act on the normalised units. Everything
reported (a_hat, a_true, param_error, spread) is multiplied back by Z.

Between outer steps an agent's cell is the one of the last partition; Phi_i = int_{V_i} K (q - p_i)^T
uses that cell's component moments with the agent's current position (exact when outer_period ==
comm_step). Consensus (zeta > 0) runs over the Voronoi neighbours of the last partition, l_ij = 1.
The master calls observe(t, h, poses, alive) with the poses at the end of the step, time t; the
sensor is read there and the laws advance over [t - h, t].

Gains equivalent to the thesis' code (the Chapter 4 configs). Its script (`lloyd_wtd_heterogeneous_
adaptive.m`) works on the 101 x 101 nodes q_k of [0, 10]^2, spacing 0.1, node area dA = 0.01:
  K_code,j = exp(-|q - c_j|^2 / (2 sigma^2)) / (sqrt(2 pi) sigma) = c_j K_j, c_j = sqrt(2 pi) sigma,
  K_code,0 = 1/N per node (N = 10201)            = c_0 K_0,  c_0 = |Q| / N,
  M = sum_j a_code,j K_code,j (not normalised); our phi = M / Z, Z = int_Q M = 6111.0 (exact), so
  a_j = c_j a_code,j / Z. Its integrals are node sums, about 1/dA times ours: F_code = C Phi / dA,
  C = diag(c_j). Per Lloyd iteration (one jump, period T in our time) it takes one Euler step
      a_code <- a_code + Gamma_code (-F_code dp - gamma_code (Lambda_code a_code - lambda_code))
  with Lambda_code = K_code(s) K_code(s)^T, lambda_code = K_code(s) M(s) of the last path sample s
  (forgetting factor alpha = 1).
- The F term: C (Gamma_code (-F_code dp)) / Z = -(Gamma_code C^2 / (dA Z)) Phi dp, and ours integrates
  to -Gamma Phi dp over the same move, for any path. Hence
      Gamma_j = Gamma_code c_j^2 / (dA Z):  3.331e-3 for the Gaussians, 1.573e-8 for the constant.
  No single scalar does: the gains differ by c_j^2. (The same factor maps the code's Lyapunov
  function onto ours, V_code = (Z / dA) V.)
- The sensor term: Lambda_code a_code - lambda_code = Z C K(s) (K(s)^T a - phi(s)), so the code's step
  is -Gamma_code gamma_code C^2 K (K^T a - phi) in our units; ours with instantaneous memory gives
  -T Gamma gamma_a K (K^T a - phi) over a period T spent at s. Hence
      gamma_a = gamma_code dA Z / T = 1222.2 / T  (122.2 for T = 10 s).
  With integral memory no constant gain is equivalent: its Lambda grows with time.
- The bounds: a_min,j = c_j a_min,code / Z in our units, i.e. 0.1 in the units of the weights for
  the Gaussians and 0.1 / (N c) * |Q| = 2.1727e-4 for the constant (whose true weight is also
  a_min, Table 4.1's last 0.1).
reproduce.thesis_adaptive runs the script's iteration in both unit systems with these gains and gets
the same costs (tests/test_thesis_adaptive.py). Table 4.1's Gamma = 1e-2 is thus 3.3e-3 here,
not the 4.1 a unit-peak basis argument gives.
"""

import time

import numpy as np

from ..density.base import cell_moments
from ..density.uniform import Uniform
from .base import OuterController, OuterDecision
from .estimator import AdaptiveEstimator, Weighting
from .euclidean import NetworkFigures
from .hearing import Perfect
from .local import local_cells
from .outer import costs, outer_step

TINY_MASS = 1e-300
_AREA = Uniform()                 # density 1: cell areas and their first moments


class AdaptiveController(OuterController):
    def __init__(self, region, density, n, *, gamma_a=20.0, Gamma=1e-2, a_min=0.1, a_hat0=None,
                 zeta=0.0, weighting=Weighting(), noise_std=0.0, seed=0, unit=1.0,
                 estimate_constant=False, memory="integral", forgetting=0.0, hearing=None,
                 comm_step=1.0, radius=None):
        """`density`: the true Basis density; `unit` = Z, scenario weight units per density unit
        (a_min, a_hat0 are in scenario units, scalars or one per parameter); noise_std in the
        units of phi. With estimate_constant the parameters are [a_1..a_m, a_0], a_0 the weight
        of K_0 = 1/|Q|. `hearing`: None (centralised) or a control.hearing.Network: every agent
        computes its own cell from the poses it heard, and its consensus term from the estimates
        it heard from its own Voronoi neighbours. `radius`: the limited-range cells' radius (None:
        unlimited)."""
        self.radius = radius
        self.decentralised = hearing is not None
        self.hearing = Perfect() if hearing is None else hearing
        self.h, self.last_sent = float(comm_step), None
        self.heard_from = np.zeros((int(n), int(n)))
        self.figures = NetworkFigures()
        self.region, self.density, self.n = region, density, int(n)
        self.unit = float(unit)
        self.estimate_constant = bool(estimate_constant)
        self.constant = float(getattr(density, "constant", 0.0) or 0.0)
        a_true = np.asarray(density.a, float)
        if self.estimate_constant:
            a_true = np.append(a_true, self.constant * region.area)
        self.a_true = a_true
        self.m = self.a_true.size
        self.known_constant = 0.0 if self.estimate_constant else self.constant
        a_min_d = np.broadcast_to(np.asarray(a_min, float), (self.m,)) / self.unit
        a0 = a_min_d if a_hat0 is None else np.asarray(a_hat0, float) / self.unit
        if np.any(self.a_true < a_min_d * (1 - 1e-12)):
            raise ValueError("a_min is above a true weight (Assumption 2 fails)")
        self.est = AdaptiveEstimator(self.n, self.m, a0, a_min_d, gamma_a=gamma_a, Gamma=Gamma,
                                     zeta=zeta, weighting=weighting, memory=memory,
                                     forgetting=forgetting)
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(seed)
        self.comp_mass = np.zeros((self.n, self.m))       # last partition's feature moments
        self.comp_first = np.zeros((self.n, self.m, 2))
        self.const_mass = np.zeros(self.n)                # the known constant's, c * area, c * int q
        self.const_first = np.zeros((self.n, 2))
        self.neighbours = np.zeros((0, 2), int)
        self.error_initial = None
        self.cost_estimated = []
        self.estimator_time_s = 0.0
        self.estimator_calls = 0
        self.step_time_s = 0.0                            # adaptive share of step(): moments + estimate
        self.step_calls = 0

    @classmethod
    def from_scenario(cls, scenario, **hearing):
        """The scenario's `adaptive` section on its basis density (the loader checked both)."""
        cfg, density = scenario.adaptive, scenario.density
        spec = scenario.spec.density
        raw = float(np.sum(spec.weights)) + float(spec.constant) * scenario.region.area
        norm = float(np.sum(density.a)) + float(density.constant) * scenario.region.area
        unit = raw / norm if norm > 0 else 1.0
        w = cfg.weighting
        weighting = Weighting(kind=w.kind, until=float("inf") if w.until is None else float(w.until),
                              rate=float(w.rate))
        return cls(scenario.region, density, len(scenario.agents), gamma_a=cfg.gamma_a,
                   Gamma=np.asarray(cfg.Gamma, float), a_min=np.asarray(cfg.a_min, float),
                   a_hat0=cfg.a_hat0, zeta=cfg.zeta, weighting=weighting, noise_std=cfg.noise.std,
                   seed=cfg.noise.seed, unit=unit, estimate_constant=cfg.estimate_constant,
                   memory=cfg.memory, forgetting=cfg.forgetting, **hearing)

    def features(self, p):
        """The estimated parameters' basis functions at points p: (k, m)."""
        K = self.density.features(p)
        if self.estimate_constant:
            K = np.hstack([K, np.full((len(K), 1), 1.0 / self.region.area)])
        return K

    # -- the outer step ------------------------------------------------------------------------
    def _cell_terms(self, cells, mom):
        """Per cell of one diagram: the estimated parameters' moments (k, m), (k, m, 2) and those of
        the known constant (k,), (k, 2), from the cells and their true moments."""
        mass_c, first_c = self.density.component_moments(cells)     # (k, m), (k, m, 2)
        gauss_mass, gauss_first = mass_c @ self.density.a, np.einsum("imk,m->ik", first_c,
                                                                      self.density.a)
        const_mass = mom.mass - gauss_mass                           # the constant's share
        centroid = np.where(np.isfinite(mom.centroid), mom.centroid, 0.0)
        const_first = mom.mass[:, None] * centroid - gauss_first
        if self.estimate_constant:
            area = cell_moments(_AREA, cells)
            mass_c = np.hstack([mass_c, area.mass[:, None] / self.region.area])
            first_c = np.concatenate([first_c, area.first[:, None, :] / self.region.area], axis=1)
            const_mass, const_first = 0 * const_mass, 0 * const_first
        elif not self.constant:
            const_mass, const_first = 0 * const_mass, 0 * const_first
        return mass_c, first_c, const_mass, const_first

    def send(self, t, poses, alive):
        k = int(round(t / self.h))
        if self.last_sent != k or not self.decentralised:
            self.hearing.send(k, t, poses, alive, self.est.a_hat)
            self.last_sent = k

    def step(self, t, poses, alive):
        alive = np.asarray(alive, bool)
        points = np.ascontiguousarray(poses[alive, :2])
        ids = np.flatnonzero(alive)
        self.send(t, poses, alive)
        views = self.hearing.views(t)
        loc = local_cells(views, alive, self.region, self.density, self.radius)
        true = loc.shared(ids, points) if self.radius is None else None
        if true is not None:
            true_cells, true_mom = true.cells, true.moments
            H, Hc = costs(points, true_mom)
        else:
            st = outer_step(points, self.region, self.density)             # true phi: H, H_centroid
            true_cells, true_mom, H, Hc = st.cells, st.moments, st.H, st.H_centroid
        tick = time.perf_counter()
        self.take_cells(loc)
        if not self.decentralised:
            self.neighbours = ids[np.asarray(true_cells.neighbours, int).reshape(-1, 2)]
        a_hat = self.est.a_hat
        mass_hat, centroids = self.estimated_centroids(alive)
        setpoints = np.where(np.isfinite(centroids), centroids, poses[:, :2])
        H_est = self._cost_at(true_mom, centroids[alive], points)
        self.cost_estimated.append(H_est)
        err = self.est.parameter_error(self.a_true, alive) * self.unit
        if self.error_initial is None:
            self.error_initial = err
        extras = {"param_error": err, "H_estimated": H_est, "a_hat": a_hat * self.unit}
        if self.decentralised:
            true_centroid = np.where(np.isfinite(true_mom.centroid), true_mom.centroid, points)
            extras.update(self.figures.add(views, alive, loc.centroid, true_centroid))
        self.step_time_s += time.perf_counter() - tick
        self.step_calls += 1
        return OuterDecision(setpoints=setpoints, masses=np.where(alive, mass_hat, 0.0),
                             centroids=centroids, H=H, H_centroid=Hc, cells=true_cells,
                             extras=extras)

    def take_cells(self, loc):
        """Every agent's cell terms from the diagram it computed (control.local.LocalCells); in a
        decentralised team also the neighbours it found there (its consensus partners)."""
        self.comp_mass = np.zeros((self.n, self.m))
        self.comp_first = np.zeros((self.n, self.m, 2))
        self.const_mass = np.zeros(self.n)
        self.const_first = np.zeros((self.n, 2))
        for d in loc.diagrams:
            terms = self._cell_terms(d.cells, d.moments)
            rows = np.searchsorted(d.ids, d.agents)
            for target, value in zip((self.comp_mass, self.comp_first, self.const_mass,
                                      self.const_first), terms):
                target[d.agents] = value[rows]
        if self.decentralised:
            self.heard_from = np.zeros((self.n, self.n))
            for d in loc.diagrams:
                for i in d.agents:
                    self.heard_from[i, d.neighbours(i)] = 1.0

    def estimated_centroids(self, alive):
        """(n,) cell masses and (n, 2) centroids under every agent's own estimate (NaN: none)."""
        a_hat = self.est.a_hat
        mass_hat = np.einsum("im,im->i", self.comp_mass, a_hat) + self.const_mass
        first_hat = np.einsum("imk,im->ik", self.comp_first, a_hat) + self.const_first
        ok = alive & (mass_hat > TINY_MASS)
        centroids = np.full((self.n, 2), np.nan)
        centroids[ok] = first_hat[ok] / mass_hat[ok, None]
        return mass_hat, centroids

    @staticmethod
    def _cost_at(mom, targets, points):
        """1/2 sum_i int_{V_i} |q - x_i|^2 phi with x_i the estimated centroid (the agent's position
        where it has none), from the true moments about the origin."""
        x = np.where(np.isfinite(targets), targets, points)
        trS = mom.second[:, 0, 0] + mom.second[:, 1, 1]
        return 0.5 * float(np.sum(trS - 2.0 * np.einsum("ij,ij->i", x, mom.first)
                                  + np.einsum("ij,ij->i", x, x) * mom.mass))

    # -- the estimator, every communication step ------------------------------------------------
    def observe(self, t, h, poses, alive):
        tick = time.perf_counter()
        alive = np.asarray(alive, bool)
        if self.decentralised:
            self.send(t, poses, alive)          # the estimate of the last step goes with the pose
            self.estimate_heard(t, h, poses, alive, self.hearing.views(t))
        else:
            K, phi, Phi = self._measure(poses)
            pairs = self.neighbours
            if len(pairs):
                pairs = pairs[alive[pairs[:, 0]] & alive[pairs[:, 1]]]
            self.est.step(t, h, K, phi - self.known_constant, Phi, poses[:, 3:5], pairs, alive)
        self.estimator_time_s += time.perf_counter() - tick
        self.estimator_calls += 1

    def _measure(self, poses):
        """The features K(p_i), the sensor readings phi(p_i) (with noise) and Phi_i of every agent."""
        p = poses[:, :2]
        K = self.features(p)
        phi = np.asarray(self.density(p), float)          # the sensor: the true phi(p_i)
        if self.noise_std > 0:
            phi = phi + self.rng.normal(0.0, self.noise_std, phi.shape)
        Phi = self.comp_first - self.comp_mass[:, :, None] * p[:, None, :]
        return K, phi, Phi

    def estimate_heard(self, t, h, poses, active, views):
        """The estimator step of the `active` agents of a decentralised team, consensus over the
        estimates each heard (`views`, control.hearing) from the neighbours of its own cell."""
        K, phi, Phi = self._measure(poses)
        weights = self.heard_from * views.known
        self.est.step(t, h, K, phi - self.known_constant, Phi, poses[:, 3:5], active=active,
                      heard=(weights, views.payload))

    # -- reporting -------------------------------------------------------------------------------
    def summary(self):
        est = self.cost_estimated
        return {
            "parameter_error_initial": self.error_initial,
            "parameter_error_final": self.est.parameter_error(self.a_true) * self.unit,
            "estimate_spread_final": self.est.spread() * self.unit,
            "cost_estimated_initial": est[0] if est else None,
            "cost_estimated_final": est[-1] if est else None,
            "estimator_ms_per_comm_step": 1e3 * self.estimator_time_s / max(1, self.estimator_calls),
            "adaptive_ms_per_outer_step": 1e3 * self.step_time_s / max(1, self.step_calls),
            **(self.figures.summary(self.hearing) if self.decentralised else {}),
        }

    def artifacts(self):
        return {"final_estimates.npz": {
            "a_hat": self.est.a_hat * self.unit, "a_true": self.a_true * self.unit,
            "centers": np.asarray(self.density.centers, float),
            "sigma": np.asarray(float(self.density.sigma)),
            "constant": np.asarray(self.known_constant * self.unit),
            "constant_basis": np.asarray(1.0 / self.region.area if self.estimate_constant else 0.0),
            "unit": np.asarray(self.unit)}}
