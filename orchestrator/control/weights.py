"""Power-diagram weights that give every agent a prescribed share of the density's mass.

For positions p_i and shares s_i (sum 1) the weights w maximise the concave function

    G(w) = sum_i int_{P_i(w)} (|q - p_i|^2 - w_i) phi(q) dq + sum_i w_i s_i M,    M = int_Q phi,

whose gradient is s_i M - M_i(w) (P_i(w) the power cells): at its maximum every cell holds exactly
its share, and the power cells are the partition with those masses of least sum_i int |q - p_i|^2 phi
(Aurenhammer, Hoffmann and Aronov, "Minkowski-type theorems and least-squares clustering",
Algorithmica 20, 1998). Its Hessian is minus the weighted Laplacian L of the power cells' adjacency,
L_ij = -int_{ridge ij} phi ds / (2 |p_i - p_j|). The weights are found by the damped Newton method of
Kitagawa, Mérigot and Thibert ("Convergence of a Newton algorithm for semi-discrete optimal
transport", J. Eur. Math. Soc. 21, 2019): w <- w + tau L^+ (s M - M(w)), tau halved until every
cell keeps at least half the smallest of its start mass and its target and the mass error has
fallen by the factor 1 - tau / 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..density.base import cell_moments
from ..geometry.power import power_cells

__all__ = ["capacity_weights", "CapacityWeights", "ridge_weights"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


@dataclass
class CapacityWeights:
    weights: np.ndarray      # (n,) mean 0
    cells: object            # power cells at these weights
    moments: object          # their Moments
    error: float             # max_i |M_i - s_i M| / M
    iterations: int


def ridge_weights(cells, density):
    """(pairs (P, 2), weights (P,)): int_ridge phi ds / (2 |p_i - p_j|) summed per neighbour pair."""
    inner = cells.right >= 0
    seg = cells.segments[inner]
    if not len(seg):
        return np.zeros((0, 2), dtype=int), np.zeros(0)
    a, b = seg[:, :2], seg[:, 2:]
    x = 0.5 * (_GL_X + 1)
    q = a[:, None, :] + x[None, :, None] * (b - a)[:, None, :]
    vals = np.asarray(density(q.reshape(-1, 2)), float).reshape(len(seg), -1)
    length = np.hypot(*(b - a).T)
    line = 0.5 * length * (vals @ _GL_W)
    i, j = cells.left[inner], cells.right[inner]
    dist = np.hypot(*(cells.points[i] - cells.points[j]).T)
    return np.stack([i, j], 1), line / (2 * dist)


def _laplacian(n, pairs, wts):
    L = np.zeros((n, n))
    np.add.at(L, (pairs[:, 0], pairs[:, 1]), -wts)
    np.add.at(L, (pairs[:, 1], pairs[:, 0]), -wts)
    L[np.arange(n), np.arange(n)] = -L.sum(axis=1)
    return L


def _evaluate(points, w, region, density):
    cells = power_cells(points, w, region)
    return cells, cell_moments(density, cells)


def capacity_weights(points, shares, region, density, w0=None, tol=1e-9, max_iter=60) -> CapacityWeights:
    """The weights of `points` (n, 2) with masses `shares` (n,, sum 1) of the total, from `w0`
    (default 0, the Voronoi cells; also used when `w0` leaves a cell empty), to `tol` relative."""
    p = np.asarray(points, float).reshape(-1, 2)
    n = len(p)
    s = np.asarray(shares, float) / np.sum(shares)
    w = np.zeros(n) if w0 is None else np.asarray(w0, float) - np.mean(w0)
    cells, mom = _evaluate(p, w, region, density)
    if w0 is not None and np.any(mom.mass <= 0):
        w = np.zeros(n)
        cells, mom = _evaluate(p, w, region, density)
    total = float(mom.mass.sum())
    target = s * total
    eps = 0.5 * min(float(mom.mass.min()), float(target.min()))
    g = target - mom.mass
    err = float(np.abs(g).max()) / total
    it = 0
    while err > tol and it < max_iter and n > 1:
        it += 1
        L = _laplacian(n, *ridge_weights(cells, density))
        mu = 1e-12 * max(float(np.trace(L)) / n, 1e-300)
        step = np.linalg.solve(L + mu * np.eye(n), g)
        step -= step.mean()
        gnorm = float(np.linalg.norm(g))
        tau = 1.0
        for _ in range(40):
            wt = w + tau * step
            ct, mt = _evaluate(p, wt, region, density)
            gt = target - mt.mass
            if mt.mass.min() >= eps and np.linalg.norm(gt) <= (1 - 0.5 * tau) * gnorm:
                break
            tau *= 0.5
        else:
            break
        w, cells, mom, g = wt, ct, mt, gt
        err = float(np.abs(g).max()) / total
    return CapacityWeights(w, cells, mom, err, it)
