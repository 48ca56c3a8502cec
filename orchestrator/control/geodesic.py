"""Geodesic coverage of a non-convex region: geodesic Voronoi cells and setpoints that keep every agent
inside the region (beyond the thesis, whose Chapter 5 clips Euclidean cells).

Distances, cells and their integrals are geometry.geodesic's; this module turns them into setpoints.
- Target. The gradient of H_geo = 1/2 sum_i ∫_{G_i} d_geo(q, p_i)^2 phi with respect to p_i
  is -∫_{G_i} d_geo(q, p_i) u_i(q) phi dq, u_i(q) the unit vector of the first leg of the shortest path
  from p_i to q. The target is T_i = p_i + g_i with g_i = (1/M_i) ∫ d_geo u_i phi (the mean of the
  log map): in a convex cell this is exactly the Euclidean centroid, and its fixed points are exactly
  the stationary points of H_geo (centroidal geodesic Voronoi configurations). One distance evaluation
  per agent per outer step, instead of one per candidate point for an argmin of ∫ d_geo(q, x)^2 phi.
  While every clipped Euclidean cell is star-shaped from its agent the exact Euclidean figures are used
  (the geodesic cells are then the Euclidean ones); otherwise the exact geodesic cells
  (geometry.geodesic_cells), or with `cells="grid"` the grid of geometry.geodesic.
- Steering. The setpoint is the candidate nearest to T_i whose predicted path stays inside Q.
  Candidates: T_i, its projection onto Q, p_i + a R(b) g_i for a in {1, 1/2, 1/4, 1/10} and rotations b
  up to +-120 deg, the previous setpoint and the agent's own position. For single integrators the path
  is the straight segment (line of sight); for double integrators (momentum) and unicycles (curved
  paths, reversing) the agents' own inner laws (each unicycle's controller and limits) are simulated
  forward with the setpoint held, integrated as the FMUs integrate them (`InnerModel`: RK4 at the
  agent's solver_step, horizon 3 s, every step a sample). Keeping the previous setpoint among the
  candidates makes the choice recursively feasible. A unicycle needs no prediction when the disc about
  the candidate through its position lies in Q (5 % margin): its laws never increase |p - C|. For single integrators the chosen setpoint is a
  descent direction for H_geo. A user's own FMU is predicted by the laws of its kind.
- An agent outside Q (possible only with another controller) gets its nearest point in Q as setpoint.

Grid resolution (cells="grid", and agents outside Q): controller default 0.1, 0.05 for the final
cost (summary).
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from ..contracts import GAIN_DEFAULTS
from ..contracts import KINDS as _KIND_NAMES
from ..density import constant_value
from ..geometry.geodesic import field_for, star_shaped_edges
from ..geometry.geodesic_cells import geodesic_cells
from .base import OuterDecision
from .excursions import ExcursionMonitor, MonitoredController

__all__ = ["GeodesicController", "InnerModel", "safe_setpoints"]

KINDS = {kind: i for i, kind in enumerate(_KIND_NAMES)}     # agent kind -> InnerModel kind code


class InnerModel:
    """The agents' inner control laws with a held setpoint C, vectorised over a batch of
    (agent, candidate setpoint) pairs; used to predict whether a setpoint keeps an agent inside Q.

    The laws and their integration are those of hetcov's agent FMUs (fmus/<kind>/model.c): single
    integrator p' = -k (p - C); double integrator p'' = -k1 M (p - C) - k2 p' (M = the cell mass, or 1
    with `mass_one`); unicycle with its own `controller`: polar (eq. 3.7, alpha wrapped), projection
    (eq. 3.5-3.6) or simulink (the thesis' Simulink chart: 2 k3 alpha, alpha unwrapped, turning on the
    spot at the goal), then |omega| <= omega_max and |v| <= v_max where positive; v = omega = 0 within
    1e-9 of the goal (polar, projection). Classic RK4 with each agent's `solver_step`, as the FMUs
    integrate inside a communication step, over `horizon` seconds; every step's position is a sample.
    States are [x, y, phi, vx, vy] with phi the UNWRAPPED heading (the simulink law depends on it)."""

    REST_RADIUS = 1e-9

    def __init__(self, kinds, parameters=None, mass_one=True, horizon=3.0):
        self.kinds = np.asarray(kinds, int)
        n = len(self.kinds)
        params = parameters or [{} for _ in range(n)]
        g = {**GAIN_DEFAULTS, "controller": 0, "solver_step": 0.01, "heading0": 0.0}
        self.g = {key: np.array([float(params[i].get(key, default)) for i in range(n)])
                  for key, default in g.items()}
        self.mass_one, self.horizon = mass_one, float(horizon)

    def subset(self, idx):
        """The model of the agents idx (in that order)."""
        sub = InnerModel.__new__(InnerModel)
        sub.kinds = self.kinds[idx]
        sub.g = {k: v[idx] for k, v in self.g.items()}
        sub.mass_one, sub.horizon = self.mass_one, self.horizon
        return sub

    def paths(self, states, agent, setpoints, masses):
        """Positions (S, B, 2) along the predicted closed-loop paths from `states` (B, 5), one sample
        per RK4 step (S = horizon / the smallest solver_step of the batch; shorter paths repeat their
        last position)."""
        x = np.asarray(states, float)
        sp = np.asarray(setpoints, float)
        agent = np.asarray(agent, int)
        kind = self.kinds[agent]
        g = {key: val[agent] for key, val in self.g.items()}
        mass = np.ones(len(x)) if self.mass_one else np.asarray(masses, float)
        steps = np.rint(self.horizon / g["solver_step"]).astype(int)
        out = np.empty((int(steps.max(initial=0)), len(x), 2))
        groups = {}
        for r in range(len(x)):
            key = (int(kind[r]), float(g["solver_step"][r]),
                   int(g["controller"][r]) if kind[r] == 2 else 0)
            groups.setdefault(key, []).append(r)
        for (k, h, law), rows in groups.items():
            rows = np.array(rows)
            n_steps = int(steps[rows[0]])
            if k == 2:
                rk4 = _unicycle_rk4_rows if len(rows) <= _SCALAR_ROWS else _unicycle_rk4
                pos = rk4(x[rows], sp[rows], {key: v[rows] for key, v in g.items()}, law, h, n_steps,
                          self.REST_RADIUS)
            else:
                pos = _linear_rk4(x[rows], sp[rows], {key: v[rows] for key, v in g.items()}, k,
                                  mass[rows], h, n_steps)
            out[:n_steps, rows] = pos
            out[n_steps:, rows] = pos[-1] if n_steps else x[rows, :2]
        return out


def _rk4_matrix(A, h):
    """The RK4 step of x' = A x (batch (B, d, d)): I + hA + (hA)^2/2 + (hA)^3/6 + (hA)^4/24."""
    hA = h * A
    eye = np.broadcast_to(np.eye(A.shape[-1]), A.shape)
    hA2 = hA @ hA
    return eye + hA + hA2 / 2 + hA2 @ hA / 6 + hA2 @ hA2 / 24


def _linear_rk4(x, sp, g, kind, mass, h, n_steps):
    """RK4 of the (linear) integrator laws as their FMUs step them: (n_steps, B, 2) positions."""
    B = len(x)
    if kind == 0:                                            # e' = -k e
        A = -g["k"][:, None, None] * np.ones((B, 1, 1))
        z = (x[:, :2] - sp)[:, None, :]                      # (B, 1, 2): [e] per coordinate
    else:                                                    # [e, v]' = [[0, 1], [-k1 M, -k2]] [e, v]
        A = np.zeros((B, 2, 2))
        A[:, 0, 1] = 1.0
        A[:, 1, 0] = -g["k1"] * mass
        A[:, 1, 1] = -g["k2"]
        z = np.stack([x[:, :2] - sp, x[:, 3:5]], axis=1)    # (B, 2, 2): rows e, v; columns x, y
    R = _rk4_matrix(A, h)
    out = np.empty((n_steps, B, 2))
    for i in range(n_steps):
        z = R @ z
        out[i] = z[:, 0, :] + sp
    return out


_SCALAR_ROWS = 8          # up to this many unicycles per batch: plain floats beat numpy's per-call cost


def _unicycle_rk4_rows(x, sp, g, law, h, n_steps, rest):
    """`_unicycle_rk4` row by row on Python floats (small batches): the same operations in the same
    order (libm's functions; numpy's may differ from them in the last bit)."""
    cos, sin, atan2, hypot, pi = math.cos, math.sin, math.atan2, math.hypot, math.pi
    two_pi = 2.0 * pi
    out = np.empty((n_steps, len(x), 2))
    half, sixth = 0.5 * h, h / 6
    for r in range(len(x)):
        gam, k3, hh = float(g["gamma"][r]), float(g["k3"][r]), float(g["h"][r])
        vmax, wmax = float(g["v_max"][r]), float(g["omega_max"][r])
        k3_eff = 2.0 * k3 if law == 2 else k3
        sx, sy = float(sp[r, 0]), float(sp[r, 1])

        def rhs(px, py, phi):
            fx, fy = sx - px, sy - py
            rho = hypot(fx, fy)
            away = rho > rest
            c, s = cos(phi), sin(phi)
            if law == 1:
                v, w = (c * fx + s * fy, c * fy - s * fx) if away else (0.0, 0.0)
            else:
                theta = atan2(fy, fx) if away else 0.0
                alpha = theta - phi
                if law == 0:
                    alpha = alpha - two_pi * round(alpha / two_pi)
                    if alpha <= -pi:
                        alpha += two_pi
                ca = cos(alpha)
                sinc = 1.0 if alpha == 0.0 else sin(alpha) / alpha
                v = gam * ca * rho
                w = k3_eff * alpha + gam * ca * sinc * (alpha + hh * theta)
                if not away:
                    v = 0.0
                    if law == 0:
                        w = 0.0
            if vmax > 0:
                v = min(max(v, -vmax), vmax)
            if wmax > 0:
                w = min(max(w, -wmax), wmax)
            return v * c, v * s, w

        px, py, phi = float(x[r, 0]), float(x[r, 1]), float(x[r, 2])
        col = out[:, r]
        for i in range(n_steps):
            a1 = rhs(px, py, phi)
            a2 = rhs(px + half * a1[0], py + half * a1[1], phi + half * a1[2])
            a3 = rhs(px + half * a2[0], py + half * a2[1], phi + half * a2[2])
            a4 = rhs(px + h * a3[0], py + h * a3[1], phi + h * a3[2])
            px = px + sixth * (a1[0] + 2 * a2[0] + 2 * a3[0] + a4[0])
            py = py + sixth * (a1[1] + 2 * a2[1] + 2 * a3[1] + a4[1])
            phi = phi + sixth * (a1[2] + 2 * a2[2] + 2 * a3[2] + a4[2])
            col[i, 0], col[i, 1] = px, py
    return out


def _unicycle_rk4(x, sp, g, law, h, n_steps, rest):
    """RK4 of one unicycle controller as the unicycle FMU steps it: (n_steps, B, 2) positions.
    The state is one (3, B) array [x, y, phi]: the stage sums are the FMU's, elementwise."""
    gam, k3, hh = g["gamma"], g["k3"], g["h"]
    vmax, wmax = g["v_max"], g["omega_max"]
    k3_eff = 2.0 * k3 if law == 2 else k3
    two_pi = 2.0 * np.pi
    spx, spy = sp[:, 0], sp[:, 1]

    vlim = None if not np.any(vmax > 0) else np.where(vmax > 0, vmax, np.inf)
    wlim = None if not np.any(wmax > 0) else np.where(wmax > 0, wmax, np.inf)
    nvlim = None if vlim is None else -vlim
    nwlim = None if wlim is None else -wlim
    out3 = np.empty((3, len(x)))

    def rhs(X):
        px, py, phi = X
        fx, fy = spx - px, spy - py
        rho = np.hypot(fx, fy)
        away = rho > rest
        near = not away.all()
        c, s = np.cos(phi), np.sin(phi)
        if law == 1:
            v, w = c * fx + s * fy, c * fy - s * fx
            if near:
                v, w = np.where(away, v, 0.0), np.where(away, w, 0.0)
        else:
            theta = np.arctan2(fy, fx)
            if near:
                theta = np.where(away, theta, 0.0)
            alpha = theta - phi
            if law == 0:
                alpha = alpha - two_pi * np.rint(alpha / two_pi)
                alpha[alpha <= -np.pi] += two_pi
            ca = np.cos(alpha)
            zero = alpha == 0.0
            sinc = np.sin(alpha) / np.where(zero, 1.0, alpha)
            if zero.any():
                sinc[zero] = 1.0
            v = gam * ca * rho
            w = k3_eff * alpha + gam * ca * sinc * (alpha + hh * theta)
            if near:
                v = np.where(away, v, 0.0)
                if law == 0:
                    w = np.where(away, w, 0.0)
        if vlim is not None:
            v = np.minimum(np.maximum(v, nvlim), vlim)
        if wlim is not None:
            w = np.minimum(np.maximum(w, nwlim), wlim)
        K = np.empty_like(out3)
        np.multiply(v, c, out=K[0])
        np.multiply(v, s, out=K[1])
        K[2] = w
        return K

    X = np.array([x[:, 0], x[:, 1], x[:, 2]], dtype=float)
    out = np.empty((n_steps, len(x), 2))
    half, sixth = 0.5 * h, h / 6
    for i in range(n_steps):
        a1 = rhs(X)
        a2 = rhs(X + half * a1)
        a3 = rhs(X + half * a2)
        a4 = rhs(X + h * a3)
        X = X + sixth * (a1 + 2 * a2 + 2 * a3 + a4)
        out[i] = X[:2].T
    return out


_TURNS = np.deg2rad([0, 20, -20, 40, -40, 60, -60, 90, -90, 120, -120])
_STEPS = np.array([1.0, 0.5, 0.25, 0.1])


def _step(g, max_step):
    """The gradient step g, shortened to max_step, and its length (NaN: no step)."""
    if not np.all(np.isfinite(g)):
        return g, float("nan")
    L = float(np.linalg.norm(g))
    if max_step is not None and L > max_step:
        g, L = g * (max_step / L), max_step
    return g, L


def _candidates(p, g, L, projected, prev):
    """The candidate setpoints of an agent at p stepping g (length L; `projected`: p + g projected
    onto Q), nearest-first order decided later."""
    cands = []
    if np.isfinite(L):
        target = p + g
        cands.append(target[None])
        cands.append(np.asarray(projected, float)[None])
        if L > 1e-12:
            turn = np.arctan2(g[1], g[0]) + _TURNS
            u = np.stack([np.cos(turn), np.sin(turn)], axis=1)                 # (11, 2)
            cands.append((p + (_STEPS * L)[None, :, None] * u[:, None, :]).reshape(-1, 2))
    else:
        target = p.copy()
    if prev is not None and np.all(np.isfinite(prev)):
        cands.append(np.asarray(prev, float)[None])
    cands.append(p[None])
    return target, np.concatenate(cands)


DISC_MARGIN = 1.05


def _in_own_disc(field, model, i, p, c):
    """A unicycle's path to the setpoint c needs no prediction when the disc about c through p lies
    in Q with a 5 % margin: under each of its laws rho = |p - c| never grows (rho' = -v cos(alpha)
    with v = gain cos(alpha) rho, gain > 0, limited with its sign), so the path stays in that disc."""
    if model.kinds[i] != 2 or not model.g["gamma"][i] > 0:
        return False
    rho = float(np.hypot(p[0] - c[0], p[1] - c[1]))
    region = field.region
    return float(region.boundary_distance(np.asarray(c, float)[None])[0]) >= \
        DISC_MARGIN * rho + 1e-9 * region.diameter


def safe_setpoints(field, poses, g, masses, model=None, previous=None, max_step=None):
    """Per agent, the candidate setpoint nearest to p + g whose predicted path stays inside Q."""
    poses = np.asarray(poses, float)
    n = len(poses)
    out = np.empty((n, 2))
    todo = []
    listed = []
    starts, offs = field.project_all(poses[:, :2])
    steps = [_step(g[i], max_step) for i in range(n)]
    targets = np.array([starts[i] + gi if np.isfinite(L) else starts[i] for i, (gi, L) in enumerate(steps)])
    projected = field.project_all(targets)[0]
    for i in range(n):
        p0 = starts[i]
        if offs[i] > 0:
            out[i] = p0                          # outside (another controller's doing): come back
            continue
        prev = None if previous is None else previous[i]
        listed.append((i, p0) + _candidates(p0, *steps[i], projected[i], prev))
    if listed:                                   # every agent's candidates tested in one call
        allc = np.concatenate([c for *_, c in listed])
        starts = np.concatenate([np.broadcast_to(p0, c.shape) for _, p0, _, c in listed])
        inside_all = shapely.intersects_xy(field.poly, allc[:, 0], allc[:, 1])
        ok_all = inside_all.copy()
        ok_all[inside_all] = field.segments_inside(starts[inside_all], allc[inside_all])
        cuts = np.cumsum([0] + [len(c) for *_, c in listed])
    for k, (i, p0, target, cands) in enumerate(listed):
        seg_ok = ok_all[cuts[k]:cuts[k + 1]]
        order = np.argsort(np.linalg.norm(cands - target, axis=1), kind="stable")
        if model is None or model.kinds[i] == 0:
            pick = next((j for j in order if seg_ok[j]), None)
            out[i] = cands[pick] if pick is not None else p0
        else:
            feasible = cands[order][seg_ok[order]]
            if len(feasible) and _in_own_disc(field, model, i, poses[i, :2], feasible[0]):
                out[i] = feasible[0]
                continue
            todo.append((i, np.vstack([feasible, p0[None]])))   # holding position is the last resort
    start = 0
    for width in (1, 6, None):          # nearest candidates first; most agents stop at the first
        if not todo:
            break
        rows = [(i, c, j) for i, cs in todo for j, c in enumerate(cs[start:start + width]
                                                                  if width else cs[start:])]
        agent = np.array([r[0] for r in rows])
        sp = np.array([r[1] for r in rows])
        paths = model.paths(poses[agent], agent, sp, np.asarray(masses, float)[agent])
        ok = shapely.intersects_xy(field.poly, paths[..., 0], paths[..., 1]).all(axis=0)
        remaining = []
        for i, cs in todo:
            mine = np.flatnonzero((agent == i) & ok)
            if len(mine):
                out[i] = sp[mine[0]]
            elif width is None:
                out[i] = cs[-1]
            else:
                remaining.append((i, cs))
        todo = remaining
        start += width or 0
    return out


class GeodesicController(MonitoredController):
    """Geodesic Voronoi cells, setpoints along line-of-sight steps of the geodesic gradient flow.

    H / H_centroid in the decision are the Euclidean figures of the same positions (comparable with
    every other method); extras['cost_geodesic'] is H_geo at the agents' positions."""

    def __init__(self, region, density, resolution=0.1, max_step=None, cost_resolution=0.05,
                 model=None, cells="exact"):
        if cells not in ("exact", "grid"):
            raise ValueError(f"cells must be 'exact' or 'grid', got {cells!r}")
        self.region, self.density = region, density
        self.cells = cells
        self.model = model
        self.previous = None
        self.phi = None
        self.field = field_for(region, resolution)
        self.phi_nodes = np.asarray(density(self.field.nodes), float)
        self.uniform = constant_value(density)
        self.max_step = max_step
        self.monitor = ExcursionMonitor(region)
        self.cost_geodesic_initial = None
        self.cost_resolution = cost_resolution

    @classmethod
    def from_scenario(cls, scenario):
        kinds = [KINDS.get(a.kind, 0) for a in scenario.agents]
        model = InnerModel(kinds, [dict(a.parameters or {}) for a in scenario.agents],
                           mass_one=scenario.control.mass_input == "one")
        return cls(scenario.region, scenario.density, resolution=scenario.nonconvex.resolution, model=model,
                   cells=scenario.nonconvex.cells)

    def step(self, t, poses, alive):
        poses, alive, idx, out = self._begin(t, poses, alive)
        n, pts = len(poses), poses[:, :2]
        inside = bool(self.region.contains(pts[idx]).all())
        star = star_shaped_edges(pts[idx], out.cells, self.region.polygon) if inside else None
        exact = inside and bool(star.all())
        if exact:                       # geodesic cells = Euclidean cells: exact figures
            mass, H_geo = np.asarray(out.mass, float), float(out.H)
            g = np.where(mass[:, None] > 0, np.asarray(out.centroid, float) - pts[idx], np.nan)
        elif inside and self.cells == "exact":
            cells = geodesic_cells(self.field, pts[idx], self.density, self.uniform,
                                   region_total=float(np.sum(out.mass)))
            mass, H_geo, g = cells.mass, cells.H, cells.g
            exact = True
        else:
            _, mass, H_geo, g = self.field.evaluate(pts[idx], self.phi_nodes, exact=out, star=star)
        setpoints, masses, centroids = pts.copy(), np.zeros(n), pts.copy()
        masses[idx] = mass
        ok = np.all(np.isfinite(g), axis=1)
        centroids[idx[ok]] = pts[idx[ok]] + g[ok]
        model = None
        if self.model is not None:
            model = self.model if len(idx) == n else self.model.subset(idx)
        prev = None if self.previous is None else self.previous[idx]
        states = poses.copy()
        states[:, 2] = self._unwrapped_heading(poses)
        setpoints[idx] = safe_setpoints(self.field, states[idx], g, masses[idx], model, prev,
                                        self.max_step)
        self.previous = setpoints.copy()
        if self.cost_geodesic_initial is None:
            self.cost_geodesic_initial = H_geo
        extras = {"cost_geodesic": H_geo, "geodesic_exact": float(exact), **self.monitor.extras()}
        return OuterDecision(setpoints=setpoints, masses=masses, centroids=centroids,
                             H=float(out.H), H_centroid=float(out.H_centroid), cells=None,
                             extras=extras)

    def _unwrapped_heading(self, poses):
        """The agents' unwrapped headings, followed through every communication step from the FMUs'
        heading0 (the outputs are wrapped to (-pi, pi]; the simulink law uses the unwrapped angle)."""
        heading = np.asarray(poses, float)[:, 2]
        if self.phi is None:
            self.phi = heading.copy() if self.model is None else self.model.g["heading0"].copy()
        turn = heading - self.phi
        self.phi = self.phi + turn - 2 * np.pi * np.round(turn / (2 * np.pi))
        return self.phi

    def observe(self, t, h, poses, alive):
        super().observe(t, h, poses, alive)
        self._unwrapped_heading(poses)

    def summary(self):
        """cost_geodesic_final: geodesic_cost of the final positions at `cost_resolution`, the same
        evaluation as for every other method (the per-step extras use the controller's resolution)."""
        return {**super().summary(), "cost_geodesic_initial": self.cost_geodesic_initial}
