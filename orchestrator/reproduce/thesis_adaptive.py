"""The thesis' discrete adaptive Lloyd iteration (Chapter 4), run as its script ran it.

The thesis' Chapter 4 reductions (51.6 % from the random start, 94.2 % from the unit square) come
from its MATLAB script `lloyd_wtd_heterogeneous_adaptive.m`, not from its agents' dynamics. What it
does every iteration k = 1..100, on the 101 x 101 nodes of [0, 10]^2 (MATLAB `meshgrid(0:.1:10)`):

- the density M = sum_j a_j K_j per node, not normalised: 9 Gaussians exp(-r^2 / (2 sigma^2)) /
  (sqrt(2 pi) sigma), sigma 1.8, on {10/6, 5, 50/6}^2, plus a constant basis 1/10201 per node;
  a = [1000, 0.1 x 7, 1000, 0.1] (Table 4.1: the last 0.1 is the constant's, which is estimated too);
- cells: the bounded Voronoi polygons of the goals, tested with `inpolygon`, which puts a node on a
  cell edge into both cells (here: nodes within 1e-9 m^2 of a tie);
- for every agent whose goal changed in both coordinates, its Simulink model draws the path from the
  previous goal and `update_lambda` adds every path sample s on a node:
  Lambda_i <- (1 - alpha) Lambda_i + K(s) K(s)^T, lambda_i <- (1 - alpha) lambda_i + K(s) M(s) with
  alpha = 1, so only the last sample counts. Every model settles on its goal well within its stop
  time, so that sample is the goal rounded to the grid;
- per cell: centroid C_i under the agent's ESTIMATE phi_i = K^T a_i (node sums), cost 1/2 sum over
  the cell's nodes ||q - C_i||^2 M(q) (the true M at the estimated centroid, before the jump), one
  Euler step a_i <- a_i + Gamma b with
  b = -F (p_n - p_n,prev) - gamma (Lambda_i a_i - lambda_i), F = sum_{q in V_i} K(q) (q - p_n,prev)^T,
  b_j = 0 unless a_ij > a_min or (a_ij == a_min and b_j >= 0); Gamma = 1e-2 I, gamma = 20;
- every agent then jumps to its centroid, clamped to the square.

It reproduces the thesis only with the script's bugs kept, which this module keeps (and can switch
off, to show what they do):
- Lambda/lambda are read at the sample with x and y swapped (`kappa(xcord, ycord, :)` with xcord a
  column index): `swap=False` reads them at the sample;
- F uses the last agent's (n = 15's) previous goal and move for every agent (`Current_coordinates`
  and `Target_coordinates` are globals last set by the plot loop): `own_move=True` uses each agent's;
- the step does not clamp, so a_i can fall below a_min, even below 0, and then stays there.
The committed script is in another state (uniform density, the L-shaped region, centroids from the
true M); the thesis' Chapter 4 text (square, bimodal, eq. 4.3 with phi_hat) is the configuration
above (`centroid="true"` gives the committed line 424 instead). The agents are numbered as in the
script: 1-5 unicycles, 6-10 double integrators, 11-15 single integrators (with alpha = 1 the kinds
do not change the iteration).

`units="ours"` runs the same iteration in hetcov's units (normalised phi, normal-pdf Gaussians,
constant 1/|Q|, integrals = node area x node sums) with the gains of `thesis_gains`, derived in
hetcov.control.adaptive: it gives the same costs, which checks that derivation.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .thesis_grid import RANDOM_X, RANDOM_Y

SIGMA = 1.8
GAMMA_CODE = 1e-2               # Table 4.1's Gamma (times I)
GAMMA_A_CODE = 20.0             # Table 4.1's gamma_adaptive
A_MIN_CODE = 0.1
ITERATIONS = 100
NODE_AREA = 0.01
SIDE = 10.0


@dataclass(frozen=True)
class AdaptiveCase:
    name: str
    start: str              # "random" | "unit"
    reduction: float        # the thesis' cost reduction in %
    scenario: str           # the configs/thesis scenario of the exact co-simulation


CASES = (AdaptiveCase("adaptive_random", "random", 51.6, "ch4_adaptive_random"),
         AdaptiveCase("adaptive_unit", "unit", 94.2, "ch4_adaptive_unit"))


def matlab_colon(a, d, b):
    """The values of MATLAB's a:d:b (built from both ends, as MATLAB does)."""
    n = int(np.floor((b - a) / d + 1e-10))
    k = np.arange(n + 1, dtype=float)
    half = n // 2
    out = np.empty(n + 1)
    out[:half + 1] = a + k[:half + 1] * d
    out[half + 1:] = b - (n - k[half + 1:]) * d
    return out


def mround(x, digits=1):
    """MATLAB round(x, digits): half away from zero."""
    s = 10.0 ** digits
    x = np.asarray(x, float)
    return np.sign(x) * np.floor(np.abs(x) * s + 0.5) / s


@functools.lru_cache(maxsize=None)
def _grid():
    g = matlab_colon(0.0, 0.1, SIDE)
    X, Y = np.meshgrid(g, g)                    # X[r, c] = g[c], Y[r, c] = g[r]
    return g, X, Y


@functools.lru_cache(maxsize=None)
def basis_centers(m=9):
    """The script's centres, column-major: a_1 at (10/6, 10/6), a_9 at (50/6, 50/6)."""
    sq = math.sqrt(m)
    v = matlab_colon(SIDE / (2 * sq), SIDE / sq, (2 * sq * SIDE - SIDE) / (2 * sq))
    xx, yy = np.meshgrid(v, v)
    return np.stack([xx.ravel(order="F"), yy.ravel(order="F")], axis=1)


def true_weights_code():
    """a_true of the script: 1000 at the first and ninth Gaussian, 0.1 elsewhere and for the constant."""
    a = np.full(10, A_MIN_CODE)
    a[0] = a[8] = 1000.0
    return a


def code_basis():
    """(10, 101, 101): the script's basis per node, Gaussians then the constant."""
    _, X, Y = _grid()
    K = [np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / (2 * SIGMA * SIGMA)) / (math.sqrt(2 * math.pi) * SIGMA)
         for cx, cy in basis_centers()]
    K.append(np.ones_like(X) / X.size)
    return np.stack(K, 0)


def scale_factors():
    """c_j = K_code,j / K_hetcov,j: sqrt(2 pi) sigma for the Gaussians (normal pdf in hetcov),
    |Q| / N for the constant (1/|Q| in hetcov)."""
    return np.r_[np.full(9, math.sqrt(2 * math.pi) * SIGMA), SIDE * SIDE / _grid()[1].size]


def exact_total():
    """Z = the exact integral over the square of the script's M(q) as a continuous function."""
    a = true_weights_code()
    P = lambda mu: 0.5 * (math.erf((SIDE - mu) / (math.sqrt(2) * SIGMA)) + math.erf(mu / (math.sqrt(2) * SIGMA)))
    z = sum(a[j] * 2 * math.pi * SIGMA ** 2 / (math.sqrt(2 * math.pi) * SIGMA) * P(cx) * P(cy)
            for j, (cx, cy) in enumerate(basis_centers()))
    return z + a[9] * SIDE * SIDE / _grid()[1].size


def thesis_gains(period):
    """The gains of hetcov's continuous law equivalent to the script's, for one script iteration per
    `period` seconds (derivation: hetcov.control.adaptive). Gamma, a_min: per parameter (Gaussians,
    then the constant); a_min in the scenario's weight units."""
    c = scale_factors()
    Z = exact_total()
    unit = Z / c[0]                               # scenario weight units per hetcov unit
    return {"Gamma": GAMMA_CODE * c ** 2 / (NODE_AREA * Z),
            "gamma_a": GAMMA_A_CODE * NODE_AREA * Z / period,
            "a_min": c * A_MIN_CODE / Z * unit,
            "Z": Z}


def unit_square_start(n=15):
    i = np.arange(1, n + 1)
    return 0.01 * np.mod(i, math.ceil(math.sqrt(n))) * SIDE, 0.01 * np.floor(i / math.sqrt(n)) * SIDE


def start(name):
    if name == "random":
        return np.array(RANDOM_X, float), np.array(RANDOM_Y, float)
    if name == "unit":
        return unit_square_start()
    raise ValueError(f"unknown start {name!r}")


@dataclass
class AdaptiveResult:
    costs: np.ndarray           # (K,) the reported cost of every iteration (the run's units)
    param_error: np.ndarray     # (K,) (1/n) sum_i ||a_true - a_i|| before every iteration (code units)
    a_hat: np.ndarray           # (10, n) final estimates (code units)
    below_a_min: int            # final estimates below a_min (the unclamped step)
    total: float = 1.0          # the density's total in the run's units (code: sum over the nodes of M)

    @property
    def normalised_costs(self):
        """The costs for a density of total 1 (the code's M / sum(M)), comparable with hetcov's."""
        return self.costs / self.total

    @property
    def reduction(self):
        """Cost reduction in %, first to last iteration."""
        return 100.0 * (1.0 - self.costs[-1] / self.costs[0])


def _cells(px, py, tie):
    _, X, Y = _grid()
    d2 = (X[None] - px[:, None, None]) ** 2 + (Y[None] - py[:, None, None]) ** 2
    if tie is None:
        return np.argmin(d2, 0)[None] == np.arange(len(px))[:, None, None]
    return d2 <= d2.min(0)[None] + tie


def run(start_name="random", iterations=ITERATIONS, *, swap=True, own_move=False, centroid="estimate",
        tie=1e-9, units="code"):
    """The script's iteration from a start ("random" | "unit"); see the module docstring."""
    g, X, Y = _grid()
    Kc = code_basis()
    a_code = true_weights_code()
    M = np.tensordot(a_code, Kc, 1)
    if units == "code":
        K, rho, gain, gamma_dt, a_min, a_true = Kc, M, np.full(10, GAMMA_CODE), GAMMA_A_CODE, \
            np.full(10, A_MIN_CODE), a_code
        integral = 1.0                                    # node sums
    elif units == "ours":
        c = scale_factors()
        Z = exact_total()
        K, rho = Kc / c[:, None, None], M / Z              # normal-pdf basis, normalised density
        tg = thesis_gains(period=1.0)
        gain, gamma_dt = tg["Gamma"], tg["gamma_a"] * 1.0  # one iteration of length 1 s
        a_min, a_true = c * A_MIN_CODE / Z, c * a_code / Z
        integral = NODE_AREA                               # integrals = node area x node sums
    else:
        raise ValueError(f"units must be 'code' or 'ours', got {units!r}")
    px, py = start(start_name)
    px, py = px.astype(float).copy(), py.astype(float).copy()
    n, m = len(px), K.shape[0]
    prev_x, prev_y = px.copy(), py.copy()
    A = np.tile(a_min[:, None], (1, n))
    Lam = np.zeros((m, m, n))
    lam = np.zeros((m, n))
    Kr = K.reshape(m, -1)
    Xr, Yr = mround(X.ravel()), mround(Y.ravel())
    gr = mround(g)
    costs, errs = [], []
    for _ in range(iterations):
        errs.append(np.linalg.norm(a_true[:, None] - A, axis=0).sum() / n)
        inside = _cells(px, py, tie)
        for i in range(n):                                # the plot loop: the paths' last samples
            if prev_x[i] != px[i] and prev_y[i] != py[i]:
                sx, sy = mround(px[i]), mround(py[i])
                if 0 <= sx <= SIDE and 0 <= sy <= SIDE:
                    col = int(np.argmin(np.abs(gr - sx)))
                    row = int(np.argmin(np.abs(gr - sy)))
                    r, cidx = (col, row) if swap else (row, col)
                    k, mv = K[:, r, cidx], rho[r, cidx]
                    Lam[:, :, i] = np.outer(k, k)
                    lam[:, i] = k * mv
        cur_n, tgt_n = np.array([prev_x[-1], prev_y[-1]]), np.array([px[-1], py[-1]])
        cost = 0.0
        nx, ny, npx, npy = px.copy(), py.copy(), prev_x.copy(), prev_y.copy()
        for i in range(n):
            weights = (np.tensordot(A[:, i], K, 1) if centroid == "estimate" else rho) * inside[i]
            cx = (weights * X).sum() / weights.sum()
            cy = (weights * Y).sum() / weights.sum()
            cost += 0.5 * integral * ((((X - cx) ** 2 + (Y - cy) ** 2) * rho) * inside[i]).sum()
            cx, cy = min(SIDE, max(0.0, cx)), min(SIDE, max(0.0, cy))
            cur, tgt = (np.array([prev_x[i], prev_y[i]]), np.array([px[i], py[i]])) if own_move \
                else (cur_n, tgt_n)
            sel = inside[i].ravel()
            F = integral * np.stack([(Kr[:, sel] * (Xr[sel] - mround(cur[0]))).sum(1),
                                     (Kr[:, sel] * (Yr[sel] - mround(cur[1]))).sum(1)], 1)
            b = -F @ (tgt - cur) - gamma_dt * (Lam[:, :, i] @ A[:, i] - lam[:, i])
            a = A[:, i]
            b = np.where((a > a_min) | ((a == a_min) & (b >= 0)), b, 0.0)
            A[:, i] = a + gain * b
            if not np.isnan(cx):                          # the square: inpolygon is always true
                npx[i], npy[i], nx[i], ny[i] = px[i], py[i], cx, cy
        px, py, prev_x, prev_y = nx, ny, npx, npy
        costs.append(cost)
    total = float(M.sum()) if units == "code" else 1.0
    return AdaptiveResult(np.array(costs), np.array(errs), A, int((A < a_min[:, None]).sum()), total)


@functools.lru_cache(maxsize=None)
def run_case(name):
    """One thesis case by the script's conventions (cached: pure and fixed)."""
    case = next(c for c in CASES if c.name == name)
    return run(case.start)
