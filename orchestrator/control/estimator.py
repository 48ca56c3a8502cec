"""Per-agent adaptive density estimator (Schwager, Rus and Slotine 2009; thesis ch. 4).

Pure numerics, no geometry: the caller supplies, for every agent, the basis features at its position
K(p_i) (n, m), the measurement phi(p_i) (n,), the cell term Phi_i = int_{V_i} K(q) (q - p_i)^T dq
(n, m, 2), the real velocity p_i' (n, 2) and the Voronoi neighbour pairs.

Continuous laws (per agent i):
    Lambda_i' = -beta Lambda_i + w(t) K_i K_i^T,   lambda_i' = -beta lambda_i + w(t) K_i phi_i
    a_pre_i'  = -Phi_i p_i' - gamma_a (Lambda_i a_i - lambda_i) - zeta sum_j l_ij (a_i - a_j)
    a_i'      = Gamma (a_pre_i' - I_proj a_pre_i')

`memory` chooses the data term: "integral" (beta = 0, the thesis' eqs. 4.9-4.10), "forgetting"
(beta > 0: old data fade with rate beta) or "instantaneous" (the limit beta -> infinity: Lambda_i =
w K_i K_i^T and lambda_i = w K_i phi_i of the latest sample only; the thesis code's alpha = 1).
In all three lambda_i = Lambda_i a for a noise-free sensor, so the Lyapunov function of eq. 4.17
decreases as in the thesis' proof. Its convergence argument needs Lambda_i bounded: w integrable
for "integral", any bounded w with forgetting or instantaneously.

Discrete step over [t, t + h] (what `AdaptiveEstimator.step` does):
  1. integral: Lambda_i += h w K_i K_i^T, lambda_i += h w K_i phi_i (rectangle rule at the
     measurement time); forgetting: the exact solution over h with K_i, phi_i held,
     Lambda_i <- e^(-beta h) Lambda_i + (1 - e^(-beta h)) / beta w K_i K_i^T (and lambda_i alike);
     instantaneous: Lambda_i = w K_i K_i^T, lambda_i = w K_i phi_i;
  2. projected explicit Euler on a_hat with K, phi, Phi, p' held over the step:
        a_i <- max(a_i + h_s Gamma a_pre_i', a_min)  componentwise, repeated s times, h_s = h / s,
     with s the smallest count keeping h_s * (gamma_a tr(Gamma Lambda_i) + 2 zeta max(Gamma) deg)
     <= 1 (a bound on the stiffest rate), so that the step is stable and monotone for any gains and
     any amount of data. With normalised densities and the Table 4.1 gains s = 1.
Gamma is diagonal (a scalar or one gain per parameter) and a_min a scalar or one bound per parameter.
The max(., a_min) is the Euclidean projection onto the box {a >= a_min}; with a diagonal Gamma it is
also the projection in the Gamma^-1 metric of the Lyapunov function (eq. 4.17), and as the true a
lies in the box, it never increases ||a_hat - a||_{Gamma^-1} (projection onto a convex set is
non-expansive). It is the discrete form of I_proj: a component at a_min with a_pre' < 0 stays at
a_min, and no component is ever below a_min after a step (exactly). Its fixed points with frozen
data are exactly the box-constrained least-squares solutions (projected gradient descent).
l_ij = 1 for Voronoi neighbours (the graph from the last partition).
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Weighting:
    """w(t) of the Lambda/lambda integrals: "constant" (1 up to `until`, then 0) or "exponential"
    (exp(-rate t)). Both are integrable when `until` is finite / rate > 0."""

    kind: str = "constant"
    until: float = float("inf")
    rate: float = 0.0

    def __call__(self, t):
        if self.kind == "constant":
            return 1.0 if t <= self.until else 0.0
        if self.kind == "exponential":
            return float(np.exp(-self.rate * t))
        raise ValueError(f"unknown weighting kind {self.kind!r}")


MEMORY = ("integral", "forgetting", "instantaneous")


class AdaptiveEstimator:
    """State a_hat (n, m), Lambda (n, m, m), lambda (n, m) for a team of n agents."""

    def __init__(self, n, m, a0, a_min, gamma_a=20.0, Gamma=1e-2, zeta=0.0, weighting=Weighting(),
                 memory="integral", forgetting=0.0):
        self.n, self.m = int(n), int(m)
        self.a_min = np.broadcast_to(np.asarray(a_min, float), (self.m,)).copy()
        if memory not in MEMORY:
            raise ValueError(f"memory must be one of {', '.join(MEMORY)}, got {memory!r}")
        if memory == "forgetting" and not forgetting > 0:
            raise ValueError("memory 'forgetting' needs a positive forgetting rate")
        self.memory, self.forgetting = memory, float(forgetting)
        self.gamma_a = float(gamma_a)
        gamma_diag = np.broadcast_to(np.asarray(Gamma, float), (self.m,)).copy()
        if np.any(gamma_diag <= 0):
            raise ValueError("Gamma must be positive")
        self.Gamma = gamma_diag                       # diagonal of the gain matrix
        self.zeta = float(zeta)
        self.weighting = weighting
        a0 = np.broadcast_to(np.asarray(a0, float), (self.n, self.m))
        self.a_hat = np.maximum(a0, self.a_min[None]).copy()
        self.Lam = np.zeros((self.n, self.m, self.m))
        self.lam = np.zeros((self.n, self.m))

    def step(self, t, h, K, phi, Phi, vel, neighbours=None, active=None, heard=None):
        """Advance every active agent over one step of length h; K, phi measured at time t.
        Consensus over `neighbours` (pairs) uses the neighbours' current estimates; over
        `heard` = (W (n, n), A (n, n, m)) agent i uses the estimates A[i, j] it heard from the
        agents j with W[i, j] = l_ij > 0, held over the step (a decentralised team)."""
        active = np.ones(self.n, bool) if active is None else np.asarray(active, bool)
        w = self.weighting(t)
        K = np.asarray(K, float)
        phi = np.asarray(phi, float)
        Ka = K[active]
        if self.memory == "instantaneous":
            self.Lam[active] = w * Ka[:, :, None] * Ka[:, None, :]
            self.lam[active] = w * Ka * phi[active, None]
        else:
            keep, gain = 1.0, h * w
            if self.memory == "forgetting":
                keep = np.exp(-self.forgetting * h)
                gain = -np.expm1(-self.forgetting * h) / self.forgetting * w
            if keep != 1.0:
                self.Lam[active] *= keep
                self.lam[active] *= keep
            if gain > 0.0:
                self.Lam[active] += gain * Ka[:, :, None] * Ka[:, None, :]
                self.lam[active] += gain * Ka * phi[active, None]

        drive = -np.einsum("imk,ik->im", np.asarray(Phi, float), np.asarray(vel, float))
        drive += self.gamma_a * self.lam
        pairs = None
        if self.zeta > 0.0 and neighbours is not None and len(neighbours):
            pairs = np.asarray(neighbours, int).reshape(-1, 2)
            pairs = pairs[active[pairs[:, 0]] & active[pairs[:, 1]]]
        g = self.Gamma
        diag = np.diagonal(self.Lam[active], axis1=1, axis2=2)       # tr(Gamma Lambda) bounds the rate
        rate = self.gamma_a * (diag @ g).max(initial=0.0)
        if pairs is not None and len(pairs):
            rate += 2.0 * self.zeta * g.max() * np.bincount(pairs.ravel(), minlength=self.n).max()
        deg = pull = None
        if self.zeta > 0.0 and heard is not None:
            W = np.asarray(heard[0], float) * active[:, None]
            deg = W.sum(axis=1)
            pull = np.einsum("ij,ijm->im", W, np.nan_to_num(np.asarray(heard[1], float))) \
                if deg.any() else 0.0
            rate += 2.0 * self.zeta * g.max() * deg.max(initial=0.0)
        substeps = max(1, int(np.ceil(h * rate)))
        hs = h / substeps
        lap = self.laplacian(pairs) if pairs is not None and len(pairs) else None
        for _ in range(substeps):
            a_pre = drive - self.gamma_a * np.einsum("imj,ij->im", self.Lam, self.a_hat)
            if lap is not None:
                a_pre -= self.zeta * (lap @ self.a_hat)
            if deg is not None:
                a_pre -= self.zeta * (deg[:, None] * self.a_hat - pull)
            new = np.maximum(self.a_hat + hs * g * a_pre, self.a_min[None])
            self.a_hat[active] = new[active]
        return substeps

    def laplacian(self, pairs):
        """Graph Laplacian L (n, n) of the neighbour pairs, l_ij = 1: (L a)_i = sum_j (a_i - a_j)."""
        lap = np.zeros((self.n, self.n))
        np.add.at(lap, (pairs[:, 0], pairs[:, 1]), -1.0)
        np.add.at(lap, (pairs[:, 1], pairs[:, 0]), -1.0)
        lap[np.diag_indices(self.n)] = -lap.sum(axis=1)
        return lap

    def parameter_error(self, a_true, active=None):
        """(1/n) sum_i ||a_hat_i - a|| over the active agents."""
        err = np.linalg.norm(self.a_hat - np.asarray(a_true, float)[None, :], axis=1)
        return float(err.mean() if active is None else err[np.asarray(active, bool)].mean())

    def spread(self, active=None):
        """Largest distance of an agent's estimate from the team's mean estimate."""
        a = self.a_hat if active is None else self.a_hat[np.asarray(active, bool)]
        return float(np.linalg.norm(a - a.mean(axis=0), axis=1).max())

    def estimation_energy(self, a_true):
        """1/2 sum_i a~_i^T Gamma^-1 a~_i, the estimator's part of the Lyapunov function (eq. 4.17)."""
        e = self.a_hat - np.asarray(a_true, float)[None, :]
        return float(0.5 * np.sum(e * e / self.Gamma[None, :]))

