"""Exact geodesic Voronoi cells and their integrals, from the shortest path map of the agents.

Sources: the agents p_i (weight 0) and the reflex vertices r of Q (holes' corners included) with
weight w_r = min_i d_geo(p_i, r) (exact, visibility graph) and owner the argmin. A point q belongs to
the source s that sees q and minimises w_s + |q - s|: its agent is s's owner, d_geo(q) = w_s + |q - s|,
and for a reflex source the first leg of the shortest path, u_i, is the same over the whole subcell.
Each subcell is star-shaped from its source (a point of the segment s -> q reached more cheaply
otherwise would give q a cheaper path), so it is integrated in polar coordinates about s, rho from 0
to R(theta). Every constraint on R has the form rho = L / (A + B cos theta + C sin theta):
- a boundary edge's line (A = 0), valid where the ray meets the edge;
- the tie with another source t, w_s + rho = w_t + |x - t|: L = (D^2 - delta^2) / 2, A = delta,
  (B, C) = t - s, with D = |t - s| and delta = w_s - w_t (a hyperbola branch about t; the bisector when
  delta = 0), counted where the tie point is seen from t and lies in t's wedge (below).
R(theta) is the lowest valid constraint. Between two constraints the breakpoints solve
alpha + beta cos theta + gamma sin theta = 0 in closed form; between consecutive breakpoints one
constraint is the lowest, found at the midpoint.
- A source t with delta >= D (it reaches s itself at least as cheaply) beats s wherever it is seen.
  When t sees s that leaves s only t's shadow behind s, the wedge between the extension of t -> s and
  the boundary edge at s on that side (the predecessor on s's own shortest path is such a t); s's
  directions are limited to the intersection of these wedges. When t does not see s, t's shadow
  boundaries are rays from t past reflex vertices r', and at such a boundary r' ties t, so r' (a
  constraint of its own) cuts the ray first: t need not be a constraint. A tie that goes out of t's
  sight or wedge along the hyperbola does so where another source ties t, a breakpoint already.
- Integration: Gauss-Legendre in theta on every piece, the piece split until the Bernstein ellipse
  of its nearest pole (a zero of A + B cos + C sin, known in closed form) has parameter at least
  ELLIPSE; in rho the closed forms for a uniform density or a density's own (`ray_moments`: a
  Gaussian mixture's erf forms), else Gauss-Legendre in rho (RHO_ORDER nodes).
  With THETA_ORDER nodes and ELLIPSE 4 the theta rule's error is of the order of 4^-40 of the
  integrand's size on the ellipse: at the rounding level. A density with a length scale (a Gaussian's
  standard deviation) also splits every piece to at most ARC of it along its farthest arc.
Outputs are those of `GeodesicField.evaluate`: mass M_i, H_geo = 1/2 sum ∫_{G_i} d_geo^2 phi and
g_i = (1/M_i) ∫_{G_i} d_geo u_i phi. Agents must lie inside Q (the caller falls back to the grid).
"""

from __future__ import annotations

import ctypes
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import native

__all__ = ["GeodesicCells", "geodesic_cells"]

THETA_ORDER = 20
RHO_ORDER = 24
ELLIPSE = 4.0
ARC = 2.0                   # a piece spans at most this many of the density's length scales, farthest out
MERGE = 1e-8                # agents closer than this (relative to the region's diameter) count as one
EDGE_EPS = 1e-14            # a source this close to an edge's line (relative) is on it
TIE_EPS = 1e-12             # |w_s - w_t| within this of |s - t| (relative): t reaches s as cheaply
NUMPY_GROUP = 16            # sources per numpy pass (without the C pass)
NEAREST = 24                # ties tried first per source (all of them for smaller teams)
CERTIFY = 1e-11             # relative excess of the total mass that sends the step to all ties
TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class GeodesicCells:
    """Integrals over the exact geodesic cells. mass (n,), H (the geodesic cost), g (n, 2) (NaN rows
    for empty cells), first (n, 2) = M_i g_i; pieces: one row per angular piece of a subcell
    (source, theta0, theta1, L, A, B, C, the other source of a tie or -1 for an edge: the piece is
    rho < L / (A + B cos theta + C sin theta) about the source), sources (S, 2) with their weights
    w (S,) and owners (S,)."""

    def boundaries(self, spacing):
        """The boundaries between different agents' cells as polylines ((P, 2) arrays), sampled at
        about `spacing` along the curves (exact points on the hyperbola arcs and segments)."""
        out = []
        for s, t0, t1, L, A, B, C, t in self.pieces:
            if t < 0 or not self.owners[int(s)] < self.owners[int(t)]:
                continue
            th = np.linspace(t0, t1, 2)
            r = L / (A + B * np.cos(th) + C * np.sin(th))
            k = 2 if A == 0 else max(2, int(np.ceil(float(r.max()) * (t1 - t0) / spacing)) + 1)
            th = np.linspace(t0, t1, k)
            r = L / (A + B * np.cos(th) + C * np.sin(th))
            out.append(self.sources[int(s)] + r[:, None] * np.stack([np.cos(th), np.sin(th)], 1))
        return out
    mass: np.ndarray
    H: float
    g: np.ndarray
    first: np.ndarray
    sources: np.ndarray
    weights: np.ndarray
    owners: np.ndarray
    pieces: np.ndarray


class _Frame:
    """What depends on the region only: edges with their normals, reflex vertices with their ring
    neighbours (the exterior cone at each), which reflex vertices see each other."""

    def __init__(self, field):
        e = np.asarray(field.edges, float)
        self.a, self.b = e[:, :2], e[:, 2:]
        d = self.b - self.a
        self.normal = np.stack([-d[:, 1], d[:, 0]], 1) / np.hypot(d[:, 0], d[:, 1])[:, None]  # into Q
        R = np.asarray(field.reflex, float).reshape(-1, 2)
        self.reflex = R
        k = len(R)
        # ring neighbours: the edge ending at r (from `prev`) and the edge starting at r (to `next`)
        self.prev, self.next = np.empty((k, 2)), np.empty((k, 2))
        for j in range(k):
            end = np.flatnonzero(np.all(np.isclose(self.b, R[j], rtol=0, atol=1e-12), axis=1))
            start = np.flatnonzero(np.all(np.isclose(self.a, R[j], rtol=0, atol=1e-12), axis=1))
            self.prev[j], self.next[j] = self.a[end[0]], self.b[start[0]]
        self.ext_lo = np.arctan2(self.prev[:, 1] - R[:, 1], self.prev[:, 0] - R[:, 0])
        ext_hi = np.arctan2(self.next[:, 1] - R[:, 1], self.next[:, 0] - R[:, 0])
        self.ext_size = np.mod(ext_hi - self.ext_lo, TWO_PI)            # exterior cone, CCW, < pi
        seen = np.eye(k, dtype=bool)
        for i in range(k):
            for j in range(i + 1, k):
                seen[i, j] = seen[j, i] = field.segment_inside(R[i], R[j])
        self.reflex_seen = seen
        self.diameter = float(field.region.diameter)


_FRAMES = weakref.WeakKeyDictionary()


def _frame(field):
    fr = _FRAMES.get(field)
    if fr is None:
        fr = _FRAMES[field] = _Frame(field)
    return fr


def _wedge(theta_in, j, fr):
    """The shadow wedge behind reflex vertex j of a source seen from direction theta_in (the angle of
    s - t): (lo, size), or None when the obstacle at j casts no shadow from there."""
    lo, E = fr.ext_lo[j], fr.ext_size[j]
    if np.mod(theta_in - lo, TWO_PI) <= E:
        return None                                     # heads into the obstacle: no shadow
    g1 = np.mod(lo - theta_in, TWO_PI)                  # CCW from theta_in to the cone
    g2 = np.mod(theta_in - (lo + E), TWO_PI)            # CW from theta_in to the cone
    if g1 + E < np.pi + 1e-12:                          # = pi: the predecessor along an edge at j
        return float(theta_in), float(g1)
    if g2 + E < np.pi + 1e-12:
        return float(theta_in - g2), float(g2)
    return None


def _intersect(arc, other):
    """Intersection of two angular arcs (lo, size), sizes below pi (or a full turn for the first)."""
    if arc is None or other is None:
        return None
    lo1, s1 = arc
    lo2 = lo1 + np.mod(other[0] - lo1 + np.pi, TWO_PI) - np.pi
    lo, hi = max(lo1, lo2), min(lo1 + s1, lo2 + other[1])
    if s1 >= TWO_PI:                                    # a full turn: the other arc itself
        return other
    return (float(lo), float(hi - lo)) if hi > lo else None


def _on_boundary(fr, P):
    """(n, E) bool: point i lies on edge e (within EDGE_EPS of the region's size)."""
    eps = EDGE_EPS * max(fr.diameter, 1.0)
    d = fr.b - fr.a
    rel = P[:, None] - fr.a[None]
    l = np.einsum("ej,iej->ie", fr.normal, rel)
    t = np.einsum("ej,iej->ie", d, rel) / np.einsum("ij,ij->i", d, d)[None]
    return (np.abs(l) <= eps) & (t >= -eps) & (t <= 1 + eps)


def _inward(fr, p, on):
    """The directions from p into Q: a full turn inside, the interior side of the edge p lies on, the
    interior cone at the vertex p lies at (lo, size); `on`: the edges p lies on."""
    eps = EDGE_EPS * max(fr.diameter, 1.0)
    d = fr.b - fr.a
    on = np.flatnonzero(on)
    if not len(on):
        return (-np.pi, TWO_PI)
    start = [e for e in on if np.hypot(*(fr.a[e] - p)) <= eps]
    end = [e for e in on if np.hypot(*(fr.b[e] - p)) <= eps]
    if start and end:                                   # at a vertex: from the next edge to the previous
        a0 = float(np.arctan2(*(fr.b[start[0]] - p)[::-1]))
        a1 = float(np.arctan2(*(fr.a[end[0]] - p)[::-1]))
        return (a0, float(np.mod(a1 - a0, TWO_PI)))
    e = on[0]
    return (float(np.arctan2(d[e, 1], d[e, 0])), float(np.pi))


def _see_reflex(field, fr, P):
    """(n, k) bool: the segment from P[i] to reflex vertex j lies in Q (`segments_inside`, decided by
    orientation tests where they are clear: the segment leaves j into Q, not into its exterior cone,
    and crosses no other edge; shapely decides the rest)."""
    R = fr.reflex
    d = P[:, None] - R[None]                                                # (n, k, 2)
    rel = np.mod(np.arctan2(d[..., 1], d[..., 0]) - fr.ext_lo[None], TWO_PI)
    margin = 1e-9
    into = (rel > fr.ext_size[None] + margin) & (rel < TWO_PI - margin)
    unsure = ~into & ~((rel < fr.ext_size[None] - margin) & (rel > margin))
    a, b = fr.a, fr.b
    incident = (np.all(a[None] == R[:, None], axis=2) | np.all(b[None] == R[:, None], axis=2))    # (k, E)
    px, py = P[:, None, None, 0], P[:, None, None, 1]
    qx, qy = R[None, :, None, 0], R[None, :, None, 1]
    ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
    o1, o2 = _orient(px, py, qx, qy, ax, ay), _orient(px, py, qx, qy, bx, by)
    o3, o4 = _orient(ax, ay, bx, by, px, py), _orient(ax, ay, bx, by, qx, qy)
    extent = max(float(np.abs(a).max()), float(np.abs(P).max()), 1e-300)
    tol = 1e-12 * (2.0 * extent) ** 2
    other = ~incident[None]
    near = ((np.abs(o1) <= tol) | (np.abs(o2) <= tol) | (np.abs(o3) <= tol) | (np.abs(o4) <= tol)) & other
    cross = ((o1 * o2 < 0) & (o3 * o4 < 0) & ~near & other).any(axis=2)
    out = into & ~cross
    ask = np.nonzero((unsure | (near.any(axis=2) & ~cross)) & (into | unsure))
    if len(ask[0]):
        out[ask] = field.segments_inside(P[ask[0]], R[ask[1]])
    return out


def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _sources(field, fr, P):
    """Agents and reachable reflex vertices: positions, weights, owners, first-leg unit vectors
    (zero for agents), angular ranges (lo, size) and the agent-reflex visibility."""
    n, R = len(P), fr.reflex
    k = len(R)
    tol = MERGE * fr.diameter
    pos, w, owner, u, arcs, kinds = [], [], [], [], [], []
    near = np.hypot(*(P[:, None] - P[None]).transpose(2, 0, 1)) <= tol
    dup = np.tril(near, -1).any(axis=1)                 # a lower index already has the cell
    on = _on_boundary(fr, P)
    edge = on.any(axis=1)
    for i in range(n):
        pos.append(P[i]); w.append(0.0); owner.append(i); u.append((0.0, 0.0)); kinds.append(-1)
        arcs.append(None if dup[i] else _inward(fr, P[i], on[i]) if edge[i] else (-np.pi, TWO_PI))
    vis = np.zeros((n, k), bool)
    if k:
        vis = _see_reflex(field, fr, P)
        d0 = np.where(vis, np.linalg.norm(P[:, None] - R[None], axis=2), np.inf)   # (n, l)
        via = d0[:, :, None] + field.reflex_dist[None]                              # (n, l, r)
        first = np.argmin(via, axis=1)
        dist = np.take_along_axis(via, first[:, None, :], axis=1)[:, 0]            # (n, r)
        dist[dup] = np.inf                                  # twins own nothing
        own = np.argmin(dist, axis=0)
        for j in range(k):
            i = int(own[j])
            wj = float(dist[i, j])
            if not wj > 0 or not np.isfinite(wj):         # unreachable, or an agent stands on it
                continue
            hop = R[first[i, j]]
            v = hop - P[i]
            nv = float(np.hypot(*v))
            pos.append(R[j]); w.append(wj); owner.append(i); kinds.append(j)
            u.append(tuple(v / nv) if nv > 0 else (0.0, 0.0))
            arcs.append(None)
    pos, w = np.array(pos, float).reshape(-1, 2), np.array(w, float)
    owner, kinds, u = np.array(owner, int), np.array(kinds, int), np.array(u, float).reshape(-1, 2)
    # a reflex source's directions: the intersection of the shadow wedges of every source that sees it
    # and reaches it at least as cheaply (its predecessor among them)
    eps = TIE_EPS * max(fr.diameter, 1.0)
    alive = np.array([a is not None for a in arcs]) | (kinds >= 0)
    for s in np.flatnonzero(kinds >= 0):
        j = kinds[s]
        arc = (-np.pi, TWO_PI)
        D = np.hypot(*(pos - pos[s]).T)
        sees = np.where(kinds < 0, np.pad(vis[:, j], (0, len(pos) - n)),
                        fr.reflex_seen[np.maximum(kinds, 0), j])
        dominators = np.flatnonzero((w[s] - w >= D - eps) & sees & alive)
        for t in dominators:
            if t == s:
                continue
            arc = _intersect(arc, _wedge(np.arctan2(pos[s, 1] - pos[t, 1], pos[s, 0] - pos[t, 0]), j, fr))
            if arc is None:
                break
        arcs[s] = arc if arc is None or arc[1] < TWO_PI else None
    return pos, w, owner, u, arcs, kinds, vis


TANGENT = 1e-8             # relative margin within which a near-double root counts as a breakpoint


def _angles_of(a, b, c):
    """theta with a + b cos theta + c sin theta = 0: (m, 2), NaN where none. Roots that are nearly
    double count (curves that touch: a source and the reflex vertex that ties it along its shadow
    boundary give tangent ties); a spurious breakpoint only splits a piece."""
    r = np.hypot(b, c)
    with np.errstate(invalid="ignore", divide="ignore"):
        ac = np.arccos(np.clip(-a / r, -1.0, 1.0))
        near = np.abs(1 - np.abs(a) / r) < TANGENT            # a double root: exactly at phi
    ac = np.where(near, np.where(a < 0, 0.0, np.pi), np.where(r > np.abs(a), ac, np.nan))
    phi = np.arctan2(c, b)
    return np.stack([phi + ac, phi - ac], axis=-1)


def _in_arc(th, lo, size):
    return np.mod(th - lo, TWO_PI) <= size


def _pair_cuts(L, A, B, C, mask):
    """Breakpoints between every pair of constraints of each source (rows): (S, m(m-1)) angles,
    NaN where a pair has none or a member is masked."""
    iu, ju = np.triu_indices(L.shape[1], 1)
    al = L[:, iu] * A[:, ju] - L[:, ju] * A[:, iu]
    be = L[:, iu] * B[:, ju] - L[:, ju] * B[:, iu]
    ga = L[:, iu] * C[:, ju] - L[:, ju] * C[:, iu]
    ang = _angles_of(al, be, ga)                                   # (S, pairs, 2)
    ang[~(mask[:, iu] & mask[:, ju])] = np.nan
    return ang.reshape(len(L), -1)


def _sorted_pieces(lo, size, cuts):
    """Per row, the breakpoints inside the arc [lo, lo + size] with both ends, sorted: the pieces'
    ends th0, th1 (S, W) and which pieces are real (positive length)."""
    c = lo[:, None] + np.mod(cuts - lo[:, None], TWO_PI)
    c = np.where(c < (lo + size)[:, None], c, np.nan)              # NaN stays NaN
    th = np.sort(np.concatenate([lo[:, None], c, (lo + size)[:, None]], axis=1), axis=1)
    th = th[:, :int(np.isfinite(th).sum(axis=1).max())]                  # NaN sorts last
    th0, th1 = th[:, :-1], th[:, 1:]
    return th0, th1, np.isfinite(th1) & (th1 > th0)


def _lowest(mid, L, A, B, C, valid):
    """Lowest valid constraint at each midpoint (S, W) of constraints (S, m): index and rho."""
    cs, sn = np.cos(mid)[..., None], np.sin(mid)[..., None]
    den = A[:, None] + B[:, None] * cs + C[:, None] * sn
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(valid & (den > 0), L[:, None] / den, np.inf)
    j = np.argmin(r, axis=2)
    return j, np.take_along_axis(r, j[..., None], axis=2)[..., 0]


def _all_pieces(field, fr, pos, w, arcs, allowed, which=None):
    """The angular pieces of the subcells of the sources `which` (default: all), all at once, with
    the ties allowed[s, t]: rows (source, theta0, theta1, L, A, B, C, the other source of a tie or -1
    for an edge)."""
    act = np.array([a is not None for a in arcs])
    S_idx = np.flatnonzero(act) if which is None else np.asarray(which, int)
    if not len(S_idx):
        return np.zeros((0, 8))
    lo = np.array([arcs[s][0] for s in S_idx])
    size = np.array([arcs[s][1] for s in S_idx])
    s = pos[S_idx]                                                 # (S, 2)
    S, nE = len(S_idx), len(fr.a)
    eps = TIE_EPS * max(fr.diameter, 1.0)
    # edges seen from the inside: rho = L / (B cos + C sin)
    l = (fr.normal[None, :, 0] * (fr.a[None, :, 0] - s[:, None, 0])
         + fr.normal[None, :, 1] * (fr.a[None, :, 1] - s[:, None, 1]))          # (S, E)
    ekeep = l < -EDGE_EPS * max(fr.diameter, 1.0)
    eL, eA = -l, np.zeros((S, nE))
    eB, eC = np.broadcast_to(-fr.normal[:, 0], (S, nE)), np.broadcast_to(-fr.normal[:, 1], (S, nE))
    elo = np.arctan2(fr.a[None, :, 1] - s[:, None, 1], fr.a[None, :, 0] - s[:, None, 0])
    esz = np.mod(np.arctan2(fr.b[None, :, 1] - s[:, None, 1], fr.b[None, :, 0] - s[:, None, 0]) - elo,
                 TWO_PI)
    # 1. the visibility polygon
    cuts = np.concatenate([_pair_cuts(eL, eA, eB, eC, ekeep), np.where(ekeep, elo, np.nan),
                           np.where(ekeep, elo + esz, np.nan)], axis=1)
    th0, th1, real = _sorted_pieces(lo, size, cuts)
    mid = 0.5 * (th0 + th1)
    ok = real[..., None] & ekeep[:, None] & _in_arc(mid[..., None], elo[:, None], esz[:, None])
    je, rv = _lowest(mid, eL, eA, eB, eC, ok)
    has = real & np.isfinite(rv)
    th0, th1, je, has = _runs(th0, th1, np.where(has, je, -1), real)
    # 2. ties whose hyperbola enters the visibility polygon: on some of its pieces (edge e),
    # rho_t < rho_e, i.e. L_e A_t + (L_e (B_t, C_t) - L_t (B_e, C_e)) . u > 0
    dv = pos[None] - s[:, None]                                                  # (S, T, 2)
    D = np.hypot(dv[..., 0], dv[..., 1])
    delta = w[S_idx][:, None] - w[None]
    tL, tA, tB, tC = 0.5 * (D - delta) * (D + delta), delta, dv[..., 0], dv[..., 1]
    tkeep = (D - np.abs(delta) > eps) & act[None] & allowed[S_idx]
    Le = np.take_along_axis(eL, je, axis=1)[..., None]                          # (S, W, 1)
    Be = np.take_along_axis(eB, je, axis=1)[..., None]
    Ce = np.take_along_axis(eC, je, axis=1)[..., None]
    ga_a = Le * tA[:, None]
    ga_b = Le * tB[:, None] - tL[:, None] * Be
    ga_c = Le * tC[:, None] - tL[:, None] * Ce                                   # (S, W, T)
    g_end = np.maximum(ga_a + ga_b * np.cos(th0)[..., None] + ga_c * np.sin(th0)[..., None],
                       ga_a + ga_b * np.cos(th1)[..., None] + ga_c * np.sin(th1)[..., None])
    crit = np.arctan2(ga_c, ga_b)
    inside = np.mod(crit - th0[..., None], TWO_PI) <= (th1 - th0)[..., None]
    g_max = np.where(inside, ga_a + np.hypot(ga_b, ga_c), g_end)
    reach = ((g_max > 0) & has[..., None]).any(axis=1) & tkeep                   # (S, T)
    # 3. the subcells: R = min(R_vis, the reaching ties), ties compacted per source
    m = int(reach.sum(axis=1).max())
    order = np.argsort(~reach, axis=1, kind="stable")[:, :m]
    tmask = np.take_along_axis(reach, order, axis=1)
    L, A = np.take_along_axis(tL, order, axis=1), np.take_along_axis(tA, order, axis=1)
    B, C = np.take_along_axis(tB, order, axis=1), np.take_along_axis(tC, order, axis=1)
    # the visibility polygon's vertices, and where each tie crosses its edges
    vp_cuts = th0
    if m:
        al = Le * A[:, None] - L[:, None] * 0.0
        be = Le * B[:, None] - L[:, None] * Be
        ga = Le * C[:, None] - L[:, None] * Ce                                 # (S, W, m)
        ang = _angles_of(al, be, ga)                                           # (S, W, m, 2)
        into = np.mod(ang - th0[..., None, None], TWO_PI) < (th1 - th0)[..., None, None]
        ang = np.where(into & has[..., None, None] & tmask[:, None, :, None], ang, np.nan)
        te_cuts = ang.reshape(S, -1)
        tt_cuts = _pair_cuts(L, A, B, C, tmask)
        keys0 = _keys(lo, th0)
        r_cut = _rho_rows(tt_cuts, L, A, B, C, tmask)                          # lowest tie there
        v_cut = _vis_at(tt_cuts, lo, keys0, je, has, eL, eB, eC)
        tt_cuts = np.where(r_cut <= v_cut * (1 + 1e-9), tt_cuts, np.nan)
        cuts = np.concatenate([vp_cuts, te_cuts, tt_cuts], axis=1)
    else:
        keys0 = _keys(lo, th0)
        cuts = vp_cuts
    p0, p1, real2 = _sorted_pieces(lo, size, cuts)
    _STATS.append((S, th0.shape[1], m, cuts.shape[1], p0.shape[1]))
    mid = 0.5 * (p0 + p1)
    k_vis = _vis_index(lo, keys0, mid)
    e_mid = np.take_along_axis(je, k_vis, axis=1)
    seen = real2 & np.take_along_axis(has, k_vis, axis=1)
    cs, sn = np.cos(mid), np.sin(mid)
    with np.errstate(divide="ignore", invalid="ignore"):
        r_vis = np.take_along_axis(eL, e_mid, axis=1) / (np.take_along_axis(eB, e_mid, axis=1) * cs
                                                         + np.take_along_axis(eC, e_mid, axis=1) * sn)
    wedge_lo = np.array([a[0] if a is not None else 0.0 for a in arcs])
    wedge_sz = np.array([a[1] if a is not None else 0.0 for a in arcs])
    if m:
        den = A[:, None] + B[:, None] * cs[..., None] + C[:, None] * sn[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(seen[..., None] & tmask[:, None] & (den > 0), L[:, None] / den, np.inf)
        j = np.argmin(r, axis=2)
        rho = np.take_along_axis(r, j[..., None], axis=2)[..., 0]
    else:
        j, rho = np.zeros(mid.shape, int), np.full(mid.shape, np.inf)
    ss, ww = np.nonzero((rho < r_vis) & seen)
    while len(ss):                    # a tie counts where t sees the tie point from within its wedge
        jj = j[ss, ww]
        tt = order[ss, jj]
        x = s[ss] + rho[ss, ww, None] * np.stack([cs[ss, ww], sn[ss, ww]], 1)
        fine = field.seen_from(pos[tt], x)
        y = x - pos[tt]
        fine &= _in_arc(np.arctan2(y[:, 1], y[:, 0]), wedge_lo[tt], wedge_sz[tt])
        ss, ww, jj = ss[~fine], ww[~fine], jj[~fine]
        r[ss, ww, jj] = np.inf
        rs = r[ss, ww]
        j[ss, ww] = jn = np.argmin(rs, axis=1)
        rho[ss, ww] = rn = rs[np.arange(len(ss)), jn]
        again = rn < r_vis[ss, ww]
        ss, ww = ss[again], ww[again]
    tie = rho < r_vis
    ss, ww = np.nonzero(seen)
    jt = np.where(tie[ss, ww], j[ss, ww], -1 - e_mid[ss, ww])        # ties >= 0, edges < 0
    a0, a1 = p0[ss, ww], p1[ss, ww]
    if len(ss):                       # one piece per run of the same constraint
        start = np.flatnonzero(np.concatenate([[True], (ss[1:] != ss[:-1]) | (jt[1:] != jt[:-1])
                                               | (a0[1:] != a1[:-1])]))
        a1 = np.maximum.reduceat(a1, start)
        ss, jt, a0 = ss[start], jt[start], a0[start]
    is_tie = jt >= 0
    jj, ee = np.maximum(jt, 0), np.maximum(-1 - jt, 0)
    if m:
        tie_c = [L[ss, jj], A[ss, jj], B[ss, jj], C[ss, jj]]
    else:
        tie_c = [np.zeros(len(ss))] * 4
    edge_c = [eL[ss, ee], np.zeros(len(ss)), eB[ss, ee], eC[ss, ee]]
    cols = [np.where(is_tie, t, e) for t, e in zip(tie_c, edge_c)]
    other = np.where(is_tie, order[ss, jj], -1) if m else np.full(len(ss), -1)
    return np.column_stack([S_idx[ss], a0, a1, *cols, other.astype(float)])


def _runs(th0, th1, lab, real):
    """Merge neighbouring pieces (S, W) with the same label (-1: the ray leaves Q) into runs, padded
    with NaN angles: th0, th1, label (>= 0, 0 where none), has (label >= 0) of shape (S, V)."""
    S, W = th0.shape
    prev = np.concatenate([np.full((S, 1), -2), lab[:, :-1]], axis=1)
    start = real & ((lab != prev) | ~np.concatenate([np.zeros((S, 1), bool), real[:, :-1]], axis=1))
    rr, cc = np.nonzero(real)
    flat_start = start[rr, cc]
    pos = np.flatnonzero(flat_start)
    end = np.maximum.reduceat(th1[rr, cc], pos)
    run_row = rr[pos]
    slot = np.cumsum(flat_start)[pos] - 1 - np.concatenate([[0], np.cumsum(np.bincount(run_row, minlength=S))[:-1]])[run_row]
    V = int(slot.max()) + 1 if len(slot) else 1
    o0, o1 = np.full((S, V), np.nan), np.full((S, V), np.nan)
    ol = np.full((S, V), -1)
    o0[run_row, slot], o1[run_row, slot], ol[run_row, slot] = th0[rr[pos], cc[pos]], end, lab[rr[pos], cc[pos]]
    return o0, o1, np.maximum(ol, 0), ol >= 0


def _keys(lo, th):
    """Sort keys of angles th (S, W) in [lo, lo + 2 pi] that order rows first: row * 8 + th - lo
    (NaN: the row's end, row * 8 + 7)."""
    return (np.arange(len(lo))[:, None] * 8.0 + np.nan_to_num(th - lo[:, None], nan=7.0)).ravel()


def _vis_index(lo, keys0, th):
    """Index of the stage-1 piece holding each angle th (S, W)."""
    W1 = len(keys0) // len(lo)
    k = _keys(lo, th)
    idx = np.searchsorted(keys0, k, side="right") - 1
    idx = idx.reshape(th.shape) - np.arange(len(lo))[:, None] * W1
    return np.clip(idx, 0, W1 - 1)


def _vis_at(th, lo, keys0, je, has, eL, eB, eC):
    """R_vis at angles th (S, W): the visibility polygon's radius (0 where the ray leaves Q)."""
    ok = np.isfinite(th)
    t = lo[:, None] + np.mod(np.where(ok, th, lo[:, None]) - lo[:, None], TWO_PI)
    k = _vis_index(lo, keys0, t)
    e = np.take_along_axis(je, k, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.take_along_axis(eL, e, axis=1) / (np.take_along_axis(eB, e, axis=1) * np.cos(t)
                                                 + np.take_along_axis(eC, e, axis=1) * np.sin(t))
    return np.where(ok & np.take_along_axis(has, k, axis=1), r, 0.0)


def _rho_rows(th, L, A, B, C, mask):
    """The lowest of the constraints (S, m) at angles th (S, W), over valid ones (inf if none)."""
    t = np.nan_to_num(th)
    den = A[:, None] + B[:, None] * np.cos(t)[..., None] + C[:, None] * np.sin(t)[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(mask[:, None] & (den > 0), L[:, None] / den, np.inf)
    return np.where(np.isfinite(th), r.min(axis=2), np.inf)


SOURCE = Path(__file__).resolve().parent / "geodesic_pieces.c"
_KERNEL = {}


def kernel():
    """The C pass of `_all_pieces` (geodesic_pieces.c), compiled on first use; None without a C
    compiler (then numpy computes the same pieces)."""
    if "f" not in _KERNEL:
        _KERNEL["f"] = native.kernel_function(
            "geodesic-pieces", SOURCE, "hc_geodesic_pieces",
            [ctypes.c_long] + [ctypes.c_void_p] * 6 + [ctypes.c_long] + [ctypes.c_void_p] * 3
            + [ctypes.c_double, ctypes.c_double, ctypes.c_void_p, ctypes.c_long], ctypes.c_long,
            "compiling the geodesic cell kernel")[0]
    return _KERNEL["f"]


def _c_pieces(f, fr, pos, w, arcs, allowed):
    """`_all_pieces` by the C pass; None when its buffers do not suffice."""
    T = len(pos)
    allowed = np.ascontiguousarray(allowed, dtype=np.uint8)
    act = np.array([a is not None for a in arcs], dtype=np.int_)
    lo = np.array([a[0] if a is not None else 0.0 for a in arcs])
    size = np.array([a[1] if a is not None else 0.0 for a in arcs])
    pos = np.ascontiguousarray(pos, float)
    w = np.ascontiguousarray(w, float)
    ea, eb, en = (np.ascontiguousarray(x, float) for x in (fr.a, fr.b, fr.normal))
    cap = 8 * T * (len(ea) + T) + 64
    scale = max(fr.diameter, 1.0)
    for _ in range(3):                       # rows for every piece, or more room
        out = np.empty((cap, 8))
        n = f(T, pos.ctypes.data, w.ctypes.data, act.ctypes.data, allowed.ctypes.data, lo.ctypes.data,
              size.ctypes.data,
              len(ea), ea.ctypes.data, eb.ctypes.data, en.ctypes.data, EDGE_EPS * scale, TIE_EPS * scale,
              out.ctypes.data, cap)
        if n >= 0:
            return out[:n]
        cap *= 8
    return None


def _poles(A, B, C):
    """The zeros of A + B cos z + C sin z nearest the real axis, z = phi +- arccos(-A/r) (complex
    when |A| > r): (m, 2) complex."""
    r = np.hypot(B, C)
    phi = np.arctan2(C, B)
    ac = np.arccos((-A / r).astype(complex))
    return np.stack([phi + ac, phi - ac], 1)


def _split(pieces, ellipse):
    """Split pieces until each pole's Bernstein ellipse parameter is at least `ellipse`."""
    out = []
    todo = pieces
    for _ in range(60):
        if not len(todo):
            break
        mid = 0.5 * (todo[:, 0] + todo[:, 1])
        h = 0.5 * (todo[:, 1] - todo[:, 0])
        z = _poles(todo[:, 3], todo[:, 4], todo[:, 5])                     # (p, 2)
        z = z - TWO_PI * np.round((z.real - mid[:, None]) / TWO_PI)        # nearest copies
        zz = np.concatenate([z, z + TWO_PI, z - TWO_PI], axis=1)
        wv = (zz - mid[:, None]) / np.maximum(h, 1e-300)[:, None]
        root = np.sqrt(wv * wv - 1)
        rho_e = np.maximum(np.abs(wv + root), np.abs(wv - root)).min(axis=1)
        ok = rho_e >= ellipse
        out.append(todo[ok])
        bad = todo[~ok]
        m = 0.5 * (bad[:, 0] + bad[:, 1])
        left, right = bad.copy(), bad.copy()
        left[:, 1], right[:, 0] = m, m
        todo = np.concatenate([left, right])
    return np.concatenate(out) if out else pieces[:0]


def _split_arcs(pieces, pos, density):
    """Split pieces (rows th0, th1, L, A, B, C, kind, source) so that none spans more than ARC times
    the density's length scale (within the piece's reach of its source) along its farthest arc: the
    density seen from the source then varies over a few of the theta rule's intervals at most (a
    Gaussian of standard deviation sigma at distance d has an angular width of sigma / d, and d is
    at most the piece's largest R)."""
    if not len(pieces) or getattr(density, "length_scale", None) is None:
        return pieces
    th0, th1 = pieces[:, 0], pieces[:, 1]
    t = th0[:, None] + (th1 - th0)[:, None] * np.linspace(0.0, 1.0, 9)
    L, A, B, C = (pieces[:, k, None] for k in (2, 3, 4, 5))
    reach = np.abs(L / (A + B * np.cos(t) + C * np.sin(t))).max(axis=1)
    scale = density.length_scale(pos[pieces[:, 7].astype(int)], reach)
    if scale is None:
        return pieces
    with np.errstate(divide="ignore", invalid="ignore"):
        parts = np.nan_to_num(np.ceil((th1 - th0) * reach / (ARC * np.asarray(scale, float))), nan=1.0,
                              posinf=1.0)
    parts = np.maximum(1, parts).astype(int)
    if (parts == 1).all():
        return pieces
    rows = np.repeat(np.arange(len(pieces)), parts)
    j = np.arange(rows.size) - np.repeat(np.cumsum(parts) - parts, parts)
    width = (th1 - th0)[rows] / parts[rows]
    out = pieces[rows].copy()
    out[:, 0] = th0[rows] + j * width
    out[:, 1] = np.where(j == parts[rows] - 1, th1[rows], out[:, 0] + width)
    return out


_GL = {}
_STATS = []


def _gl(n):
    if n not in _GL:
        _GL[n] = np.polynomial.legendre.leggauss(n)
    return _GL[n]


def _line_integrals(pc, c):
    """Pieces bounded by a line (A = 0) under the uniform density c: the triangle (s, X0, X1) with
    X = s + R u. ∫ phi, ∫ rho phi, ∫ (q - s) phi, ∫ rho^2 phi over it ((p,), (p,), (p, 2), (p,))."""
    th0, th1, L, B, C = pc[:, 1], pc[:, 2], pc[:, 3], pc[:, 5], pc[:, 6]
    r = np.hypot(B, C)
    d, phi = L / r, np.arctan2(C, B)
    psi0, psi1 = th0 - phi, th1 - phi
    a = (d / np.cos(psi0))[:, None] * np.stack([np.cos(th0), np.sin(th0)], 1)
    b = (d / np.cos(psi1))[:, None] * np.stack([np.cos(th1), np.sin(th1)], 1)
    area = 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    t0, t1 = np.tan(psi0), np.tan(psi1)
    sec3 = t1 * np.sqrt(1 + t1 * t1) + np.arcsinh(t1) - t0 * np.sqrt(1 + t0 * t0) - np.arcsinh(t0)
    I1 = d ** 3 / 6 * sec3                                          # ∫ R^3 / 3 dtheta, R = d sec(psi)
    I2 = area / 6 * (np.einsum("ij,ij->i", a, a) + np.einsum("ij,ij->i", b, b) + np.einsum("ij,ij->i", a, b))
    return c * area, c * I1, c * area[:, None] * (a + b) / 3, c * I2


def _quadrature_integrals(split, pos, density, c, theta_order, rho_order):
    """`_line_integrals` of any pieces (rows th0, th1, L, A, B, C, kind, source) by Gauss-Legendre in
    theta; in rho the closed forms of the uniform density c or of a density's `ray_moments` (a
    Gaussian mixture's) unless `rho_order` is given, else Gauss-Legendre in rho (rho_order nodes,
    RHO_ORDER for densities without ray_moments)."""
    s_of = split[:, 7].astype(int)
    x, wt = _gl(theta_order)
    th0, th1 = split[:, 0], split[:, 1]
    half = 0.5 * (th1 - th0)
    th = 0.5 * (th0 + th1)[:, None] + half[:, None] * x[None]              # (p, q)
    wq = half[:, None] * wt[None]
    L, A, B, C = (split[:, k, None] for k in (2, 3, 4, 5))
    cs, sn = np.cos(th), np.sin(th)
    R = L / (A + B * cs + C * sn)
    rays = getattr(density, "ray_moments", None) if c is None and rho_order is None else None
    m = None if rays is None else rays(np.broadcast_to(pos[s_of][:, None], R.shape + (2,)).reshape(-1, 2),
                                       cs.ravel(), sn.ravel(), R.ravel())
    if c is not None:
        m0, m1, m2 = c * R ** 2 / 2, c * R ** 3 / 3, c * R ** 4 / 4       # ∫ phi rho^k rho drho
    elif m is not None:                                                   # in closed form along rays
        m = np.asarray(m, float).reshape(R.shape + (3,))
        m0, m1, m2 = m[..., 0], m[..., 1], m[..., 2]
    else:
        xr, wr = _gl(rho_order or RHO_ORDER)
        rr = 0.5 * R[..., None] * (1 + xr)                                  # (p, q, r)
        px = pos[s_of][:, None, None, 0] + rr * cs[..., None]
        py = pos[s_of][:, None, None, 1] + rr * sn[..., None]
        phi = np.asarray(density(np.stack([px.ravel(), py.ravel()], 1)), float).reshape(rr.shape)
        base = phi * rr * (0.5 * R[..., None] * wr)
        m0, m1, m2 = base.sum(-1), (base * rr).sum(-1), (base * rr * rr).sum(-1)
    return ((wq * m0).sum(1), (wq * m1).sum(1),
            np.stack([(wq * m1 * cs).sum(1), (wq * m1 * sn).sum(1)], 1), (wq * m2).sum(1))


def geodesic_cells(field, points, density, uniform=None, theta_order=THETA_ORDER, rho_order=None,
                   ellipse=ELLIPSE, use_c=True, region_total=None):
    """Exact geodesic cells of `points` (all inside Q) under `density` (a callable on (m, 2) points):
    GeodesicCells. `uniform`: the density's constant value when it is one (closed forms in rho and
    for the pieces bounded by lines). `region_total`: ∫_Q phi (known for a uniform density).

    With more than NEAREST + 1 sources each source is first tied only with its NEAREST nearest ones
    and every reflex vertex. A missing tie can only enlarge a subcell (R is the minimum over fewer
    constraints, and no other tie's validity depends on it), so the subcells then overlap and their
    masses add up to more than ∫_Q phi; when they add up to it (relative CERTIFY) none was missing,
    otherwise every source is tied with every other."""
    fr = _frame(field)
    P = np.asarray(points, float).reshape(-1, 2)
    n = len(P)
    pos, w, owner, u, arcs, kinds, _ = _sources(field, fr, P)
    f = kernel() if use_c else None
    live = np.array([a is not None for a in arcs])
    T = len(pos)
    allowed = np.ones((T, T), bool)
    if T > NEAREST + 1:                     # the nearest sources first; certified by the total mass
        d = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
        d[:, ~live] = np.inf
        near = np.argpartition(d, NEAREST, axis=1)[:, :NEAREST + 1]
        allowed[:] = False
        allowed[np.arange(T)[:, None], near] = True
        allowed[:, kinds >= 0] = True                  # every reflex vertex
        allowed |= allowed.T
    result = _integrate(field, fr, pos, w, owner, u, arcs, kinds, n, density, uniform, theta_order,
                        rho_order, ellipse, f, allowed)
    if not allowed.all():
        total = region_total if region_total is not None else \
            (None if uniform is None else float(uniform) * field.region.area)
        if total is None or not abs(result.mass.sum() - total) <= CERTIFY * abs(total):
            result = _integrate(field, fr, pos, w, owner, u, arcs, kinds, n, density, uniform,
                                theta_order, rho_order, ellipse, f, np.ones((T, T), bool))
    return result


def _integrate(field, fr, pos, w, owner, u, arcs, kinds, n, density, uniform, theta_order, rho_order,
               ellipse, f, allowed):
    """The pieces of every subcell with the ties `allowed`, and their integrals."""
    pieces = _c_pieces(f, fr, pos, w, arcs, allowed) if f is not None else None
    if pieces is None:                       # numpy: sources in groups (arrays ~ S m^3)
        live = [s for s, a in enumerate(arcs) if a is not None]
        parts = [_all_pieces(field, fr, pos, w, arcs, allowed, live[i:i + NUMPY_GROUP])
                 for i in range(0, len(live), NUMPY_GROUP)]
        pieces = np.concatenate(parts) if parts else np.zeros((0, 8))
    c = None if uniform is None else float(uniform)
    line = pieces[:, 4] == 0.0                     # edges and bisectors: closed forms (uniform phi)
    parts = []
    if c is not None and line.any():
        parts.append((pieces[line, 0].astype(int), *_line_integrals(pieces[line], c)))
    curved = pieces if c is None else pieces[~line]
    if len(curved):
        split = _split(np.column_stack([curved[:, 1:], curved[:, 0]]), ellipse)
        if c is None:
            split = _split_arcs(split, pos, density)
        parts.append((split[:, 7].astype(int),
                      *_quadrature_integrals(split, pos, density, c, theta_order, rho_order)))
    s_of = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, int)
    mass_p, I1, V1, I2 = (np.concatenate([p[k] for p in parts]) if parts else np.zeros((0,) * 1)
                          for k in range(1, 5))
    V1 = V1.reshape(-1, 2)
    ws = w[s_of]
    h_p = 0.5 * (ws ** 2 * mass_p + 2 * ws * I1 + I2)
    is_agent = kinds[s_of] < 0
    along = (ws * mass_p + I1)[:, None] * u[s_of]                      # ∫ d_geo u phi
    first_p = np.where(is_agent[:, None], V1, along)                    # agents: ∫ (q - p_i) phi
    own = owner[s_of]
    mass = np.bincount(own, mass_p, minlength=n)
    first = np.stack([np.bincount(own, first_p[:, 0], minlength=n),
                      np.bincount(own, first_p[:, 1], minlength=n)], 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = first / mass[:, None]
    g[mass <= 1e-300] = np.nan
    return GeodesicCells(mass, float(h_p.sum()), g, first, pos, w, owner, pieces)
