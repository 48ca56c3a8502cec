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
  (the geodesic cells are then the Euclidean ones).
- Steering. The setpoint is the candidate nearest to T_i whose predicted path stays inside Q.
  Candidates: T_i, its projection onto Q, p_i + a R(b) g_i for a in {1, 1/2, 1/4, 1/10} and rotations b
  up to +-120 deg, the previous setpoint and the agent's own position. For single integrators the path
  is the straight segment (line of sight); for double integrators (momentum) and unicycles (curved
  paths, reversing) the agents' inner control laws are simulated forward with the setpoint held
  (`InnerModel`, RK4, horizon 3 s). Keeping the previous setpoint among the candidates makes the
  choice recursively feasible. For single integrators the chosen setpoint is a descent direction for
  H_geo.
- An agent outside Q (possible only with another controller) gets its nearest point in Q as setpoint.

Grid resolution: controller default 0.1 (the per-step figures), 0.05 for the final cost (summary).
"""

from __future__ import annotations

import numpy as np
import shapely

from ..contracts import GAIN_DEFAULTS
from ..contracts import KINDS as _KIND_NAMES
from ..geometry.geodesic import field_for, star_shaped_cells
from .base import OuterDecision
from .excursions import ExcursionMonitor, MonitoredController

__all__ = ["GeodesicController", "InnerModel", "safe_setpoints"]

KINDS = {kind: i for i, kind in enumerate(_KIND_NAMES)}     # agent kind -> InnerModel kind code


class InnerModel:
    """The agents' inner control laws with a held setpoint C, vectorised over a batch of
    (agent, candidate setpoint) pairs; used to predict whether a setpoint keeps an agent inside Q.

    The laws are those of the agent FMUs: single integrator p' = -k (p - C); double integrator
    p'' = -k1 M (p - C) - k2 p' (M = the cell mass, or 1 with `mass_one`); unicycle with the polar
    controller (v = gamma cos(alpha) rho, omega = k3 alpha + gamma cos(alpha) sinc(alpha) (alpha + h theta),
    |omega| <= omega_max, |v| <= v_max when v_max > 0). Integrated with RK4, step `dt`, over `horizon`."""

    def __init__(self, kinds, gains=None, mass_one=True, horizon=3.0, dt=0.1):
        self.kinds = np.asarray(kinds, int)
        n = len(self.kinds)
        g = GAIN_DEFAULTS
        gains = gains or [{} for _ in range(n)]
        self.g = {key: np.array([float(gains[i].get(key, g[key])) for i in range(n)]) for key in g}
        self.mass_one, self.horizon, self.dt = mass_one, float(horizon), float(dt)

    def _rhs(self, x, kind, g, sp, mass):
        d = np.zeros_like(x)
        e = x[:, :2] - sp
        si, di, un = kind == 0, kind == 1, kind == 2
        d[si, :2] = -g["k"][si, None] * e[si]
        d[di, :2] = x[di, 3:5]
        d[di, 3:5] = -(g["k1"][di] * mass[di])[:, None] * e[di] - g["k2"][di, None] * x[di, 3:5]
        if un.any():
            xu, eu = x[un], -e[un]
            rho = np.hypot(eu[:, 0], eu[:, 1])
            theta = np.arctan2(eu[:, 1], eu[:, 0])
            alpha = (theta - xu[:, 2] + np.pi) % (2 * np.pi) - np.pi
            sinc = np.where(np.abs(alpha) > 1e-9, np.sin(alpha) / np.where(alpha == 0, 1, alpha), 1.0)
            gam = g["gamma"][un]
            v = gam * np.cos(alpha) * rho
            vmax = g["v_max"][un]
            v = np.where(vmax > 0, np.clip(v, -vmax, vmax), v)
            om = g["k3"][un] * alpha + gam * np.cos(alpha) * sinc * (alpha + g["h"][un] * theta)
            om = np.clip(om, -g["omega_max"][un], g["omega_max"][un])
            stop = rho < 1e-6
            v, om = np.where(stop, 0.0, v), np.where(stop, 0.0, om)
            du = np.zeros_like(xu)
            du[:, 0], du[:, 1], du[:, 2] = v * np.cos(xu[:, 2]), v * np.sin(xu[:, 2]), om
            d[un] = du
        return d

    def paths(self, states, agent, setpoints, masses):
        """Positions (S, B, 2) along the predicted closed-loop paths (S = horizon / dt samples)."""
        x = np.asarray(states, float).copy()
        kind = self.kinds[agent]
        g = {key: val[agent] for key, val in self.g.items()}
        mass = np.ones(len(x)) if self.mass_one else np.asarray(masses, float)
        h = self.dt
        out = []
        for _ in range(int(round(self.horizon / h))):
            k1 = self._rhs(x, kind, g, setpoints, mass)
            k2 = self._rhs(x + 0.5 * h * k1, kind, g, setpoints, mass)
            k3 = self._rhs(x + 0.5 * h * k2, kind, g, setpoints, mass)
            k4 = self._rhs(x + h * k3, kind, g, setpoints, mass)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            out.append(x[:, :2].copy())
        return np.array(out)


def _candidates(field, p, g, prev, max_step):
    cands = []
    if np.all(np.isfinite(g)):
        L = float(np.linalg.norm(g))
        if max_step is not None and L > max_step:
            g, L = g * (max_step / L), max_step
        target = p + g
        cands.append(target)
        cands.append(field.project(target)[0])
        if L > 1e-12:
            base = np.arctan2(g[1], g[0])
            for b in np.deg2rad([0, 20, -20, 40, -40, 60, -60, 90, -90, 120, -120]):
                u = np.array([np.cos(base + b), np.sin(base + b)])
                for a in (1.0, 0.5, 0.25, 0.1):
                    cands.append(p + a * L * u)
    else:
        target = p.copy()
    if prev is not None and np.all(np.isfinite(prev)):
        cands.append(np.asarray(prev, float))
    cands.append(p.copy())
    return target, np.array(cands)


def safe_setpoints(field, poses, g, masses, model=None, previous=None, max_step=None):
    """Per agent, the candidate setpoint nearest to p + g whose predicted path stays inside Q."""
    poses = np.asarray(poses, float)
    n = len(poses)
    out = np.empty((n, 2))
    todo = []
    for i in range(n):
        p0, off = field.project(poses[i, :2])
        if off > 0:
            out[i] = p0                          # outside (another controller's doing): come back
            continue
        prev = None if previous is None else previous[i]
        target, cands = _candidates(field, p0, g[i], prev, max_step)
        inside = shapely.intersects_xy(field.poly, cands[:, 0], cands[:, 1])
        seg_ok = np.array([ok and field.segment_inside(p0, c) for ok, c in zip(inside, cands)])
        order = np.argsort(np.linalg.norm(cands - target, axis=1), kind="stable")
        if model is None or model.kinds[i] == 0:
            pick = next((j for j in order if seg_ok[j]), None)
            out[i] = cands[pick] if pick is not None else p0
        else:
            feasible = cands[order][seg_ok[order]]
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


def _subset_model(model, idx):
    sub = InnerModel.__new__(InnerModel)
    sub.kinds = model.kinds[idx]
    sub.g = {k: v[idx] for k, v in model.g.items()}
    sub.mass_one, sub.horizon, sub.dt = model.mass_one, model.horizon, model.dt
    return sub


class GeodesicController(MonitoredController):
    """Geodesic Voronoi cells, setpoints along line-of-sight steps of the geodesic gradient flow.

    H / H_centroid in the decision are the Euclidean figures of the same positions (comparable with
    every other method); extras['cost_geodesic'] is H_geo at the agents' positions."""

    def __init__(self, region, density, resolution=0.1, max_step=None, cost_resolution=0.05,
                 model=None):
        self.region, self.density = region, density
        self.model = model
        self.previous = None
        self.field = field_for(region, resolution)
        self.phi_nodes = np.asarray(density(self.field.nodes), float)
        self.max_step = max_step
        self.monitor = ExcursionMonitor(region)
        self.cost_geodesic_initial = None
        self.cost_resolution = cost_resolution

    @classmethod
    def from_scenario(cls, scenario):
        kinds = [KINDS.get(a.kind, 0) for a in scenario.agents]
        model = InnerModel(kinds, [dict(a.parameters or {}) for a in scenario.agents],
                           mass_one=scenario.control.mass_input == "one")
        return cls(scenario.region, scenario.density, resolution=scenario.nonconvex.resolution, model=model)

    def step(self, t, poses, alive):
        poses, alive, idx, out = self._begin(t, poses, alive)
        n, pts = len(poses), poses[:, :2]
        exact = bool(self.region.contains(pts[idx]).all()) and star_shaped_cells(
            pts[idx], out.cells.geometries(), self.region.polygon)
        if exact:                       # geodesic cells = Euclidean cells: exact figures
            mass, H_geo = np.asarray(out.mass, float), float(out.H)
            g = np.where(mass[:, None] > 0, np.asarray(out.centroid, float) - pts[idx], np.nan)
        else:
            _, mass, H_geo, g = self.field.evaluate(pts[idx], self.phi_nodes, exact=out)
        setpoints, masses, centroids = pts.copy(), np.zeros(n), pts.copy()
        masses[idx] = mass
        ok = np.all(np.isfinite(g), axis=1)
        centroids[idx[ok]] = pts[idx[ok]] + g[ok]
        model = None
        if self.model is not None:
            model = self.model if len(idx) == n else _subset_model(self.model, idx)
        prev = None if self.previous is None else self.previous[idx]
        setpoints[idx] = safe_setpoints(self.field, poses[idx], g, masses[idx], model, prev,
                                        self.max_step)
        self.previous = setpoints.copy()
        if self.cost_geodesic_initial is None:
            self.cost_geodesic_initial = H_geo
        extras = {"cost_geodesic": H_geo, "geodesic_exact": float(exact), **self.monitor.extras()}
        return OuterDecision(setpoints=setpoints, masses=masses, centroids=centroids,
                             H=float(out.H), H_centroid=float(out.H_centroid), cells=None,
                             extras=extras)

    def summary(self):
        """cost_geodesic_final: geodesic_cost of the final positions at `cost_resolution`, the same
        evaluation as for every other method (the per-step extras use the controller's resolution)."""
        return {**super().summary(), "cost_geodesic_initial": self.cost_geodesic_initial}
