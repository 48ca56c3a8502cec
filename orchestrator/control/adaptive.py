"""Adaptive coverage (thesis Chapter 4): every agent learns its own estimate of the
density and steers by it.

The true density is a `Basis` phi = K(q)^T a + c (c a known constant offset, possibly 0). Agent i
holds a_hat_i and uses phi_hat_i = K^T a_hat_i + c for its own cell's mass and centroid; the cost H,
H_centroid is reported under the TRUE phi. The estimator (orchestrator.control.estimator) is
integrated after every communication step from the agent's measured pose, real velocity (FMU outputs
vx, vy) and the sensor reading phi(p_i) (+ optional Gaussian noise).

Units. The density is normalised over Q, phi = (K^T w + c_raw) / Z with w the scenario's
`weights`. The estimator works in the units of what the sensor measures (the normalised phi): the
true parameter is a = w / Z, and the scenario's `a_min` and `a_hat0` (given in the units of
`weights`, as in thesis Table 4.1) are divided by the same Z. Everything reported (a_hat, a_true,
param_error, spread) is multiplied back by Z, i.e. in the scenario's weight units.

Between outer steps an agent's cell is the one of the last partition; Phi_i = int_{V_i} K (q - p_i)^T
uses that cell's component moments with the agent's current position (exact when outer_period ==
comm_step). Consensus (zeta > 0) runs over the Voronoi neighbours of the last partition, l_ij = 1.
The master calls observe(t, h, poses, alive) with the poses at the end of the step, time t; the
sensor is read there and the laws advance over [t - h, t].

The gain Gamma depends on how the basis is scaled: K_j -> c K_j, a -> a / c leaves phi unchanged and
is the same law with Gamma -> c^2 Gamma. Our K_j carries 1/(2 pi sigma^2) (a normal pdf); on a basis
of unit peak Table 4.1's 1e-2 corresponds to 1e-2 (2 pi sigma^2)^2 = 4.1 here.
"""

import time

import numpy as np

from .base import OuterController, OuterDecision, scatter_alive
from .estimator import AdaptiveEstimator, Weighting
from .outer import outer_step

TINY_MASS = 1e-300


class AdaptiveController(OuterController):
    def __init__(self, region, density, n, *, gamma_a=20.0, Gamma=1e-2, a_min=0.1, a_hat0=None,
                 zeta=0.0, weighting=Weighting(), noise_std=0.0, seed=0, unit=1.0):
        """`density`: the true Basis density; `unit` = Z, scenario weight units per density unit
        (a_min, a_hat0 are in scenario units); noise_std in the units of phi."""
        self.region, self.density, self.n = region, density, int(n)
        self.unit = float(unit)
        self.a_true = np.asarray(density.a, float)
        self.m = self.a_true.size
        self.constant = float(getattr(density, "constant", 0.0) or 0.0)
        a_min_d = float(a_min) / self.unit
        a0 = a_min_d if a_hat0 is None else np.asarray(a_hat0, float) / self.unit
        if np.any(self.a_true < a_min_d * (1 - 1e-12)):
            raise ValueError("a_min is above a true weight (Assumption 2 fails)")
        self.est = AdaptiveEstimator(self.n, self.m, a0, a_min_d, gamma_a=gamma_a, Gamma=Gamma,
                                     zeta=zeta, weighting=weighting)
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(seed)
        self.comp_mass = np.zeros((self.n, self.m))       # last partition's component moments
        self.comp_first = np.zeros((self.n, self.m, 2))
        self.const_mass = np.zeros(self.n)                # c * area, c * int q over each cell
        self.const_first = np.zeros((self.n, 2))
        self.neighbours = np.zeros((0, 2), int)
        self.error_initial = None
        self.estimator_time_s = 0.0
        self.estimator_calls = 0
        self.step_time_s = 0.0                            # adaptive share of step(): moments + estimate
        self.step_calls = 0

    @classmethod
    def from_scenario(cls, scenario):
        """The scenario's `adaptive` section on its basis density (the loader checked both)."""
        cfg, density = scenario.adaptive, scenario.density
        weights = np.asarray(scenario.spec.density.weights, float)
        a = np.asarray(density.a, float)
        unit = float(weights.sum() / a.sum()) if a.sum() > 0 else 1.0
        w = cfg.weighting
        weighting = Weighting(kind=w.kind, until=float("inf") if w.until is None else float(w.until),
                              rate=float(w.rate))
        return cls(scenario.region, density, len(scenario.agents), gamma_a=cfg.gamma_a, Gamma=cfg.Gamma,
                   a_min=cfg.a_min, a_hat0=cfg.a_hat0, zeta=cfg.zeta, weighting=weighting,
                   noise_std=cfg.noise.std, seed=cfg.noise.seed, unit=unit)

    # -- the outer step ------------------------------------------------------------------------
    def step(self, t, poses, alive):
        alive = np.asarray(alive, bool)
        points = poses[alive, :2]
        st = outer_step(points, self.region, self.density)           # true phi: H, H_centroid
        tick = time.perf_counter()
        mass_c, first_c = self.density.component_moments(st.cells)   # (k, m), (k, m, 2)
        const_mass = st.mass - mass_c @ self.a_true                  # the known constant's share
        const_first = st.mass[:, None] * np.nan_to_num(st.centroid) - np.einsum(
            "imk,m->ik", first_c, self.a_true)
        self.comp_mass = scatter_alive(alive, mass_c, 0.0)
        self.comp_first = scatter_alive(alive, first_c, 0.0)
        self.const_mass = scatter_alive(alive, const_mass if self.constant else 0 * const_mass, 0.0)
        self.const_first = scatter_alive(alive, const_first if self.constant else 0 * const_first,
                                         0.0)
        ids = np.flatnonzero(alive)
        self.neighbours = ids[np.asarray(st.cells.neighbours, int).reshape(-1, 2)]

        a_hat = self.est.a_hat
        mass_hat = np.einsum("im,im->i", self.comp_mass, a_hat) + self.const_mass
        first_hat = np.einsum("imk,im->ik", self.comp_first, a_hat) + self.const_first
        ok = alive & (mass_hat > TINY_MASS)
        centroids = np.full((self.n, 2), np.nan)
        centroids[ok] = first_hat[ok] / mass_hat[ok, None]
        setpoints = np.where(np.isfinite(centroids), centroids, poses[:, :2])
        err = self.est.parameter_error(self.a_true, alive) * self.unit
        if self.error_initial is None:
            self.error_initial = err
        extras = {"param_error": err, "a_hat": a_hat * self.unit}
        self.step_time_s += time.perf_counter() - tick
        self.step_calls += 1
        return OuterDecision(setpoints=setpoints, masses=np.where(alive, mass_hat, 0.0),
                             centroids=centroids, H=st.H, H_centroid=st.H_centroid, cells=st.cells,
                             extras=extras)

    # -- the estimator, every communication step ------------------------------------------------
    def observe(self, t, h, poses, alive):
        tick = time.perf_counter()
        alive = np.asarray(alive, bool)
        p = poses[:, :2]
        K = self.density.features(p)
        phi = K @ self.a_true + self.constant             # the sensor: the true phi(p_i)
        if self.noise_std > 0:
            phi = phi + self.rng.normal(0.0, self.noise_std, phi.shape)
        Phi = self.comp_first - self.comp_mass[:, :, None] * p[:, None, :]
        pairs = self.neighbours
        if len(pairs):
            pairs = pairs[alive[pairs[:, 0]] & alive[pairs[:, 1]]]
        self.est.step(t, h, K, phi - self.constant, Phi, poses[:, 3:5], pairs, alive)
        self.estimator_time_s += time.perf_counter() - tick
        self.estimator_calls += 1

    # -- reporting -------------------------------------------------------------------------------
    def summary(self):
        return {
            "parameter_error_initial": self.error_initial,
            "parameter_error_final": self.est.parameter_error(self.a_true) * self.unit,
            "estimate_spread_final": self.est.spread() * self.unit,
            "estimator_ms_per_comm_step": 1e3 * self.estimator_time_s / max(1, self.estimator_calls),
            "adaptive_ms_per_outer_step": 1e3 * self.step_time_s / max(1, self.step_calls),
        }

    def artifacts(self):
        return {"final_estimates.npz": {
            "a_hat": self.est.a_hat * self.unit, "a_true": self.a_true * self.unit,
            "centers": np.asarray(self.density.centers, float),
            "sigma": np.asarray(float(self.density.sigma)),
            "constant": np.asarray(self.constant * self.unit), "unit": np.asarray(self.unit)}}
