"""Distance to a region's boundary: the boundary as segments, the exact distance from points to them,
and the exact integrals of that distance over cells.

D(q) = min over the boundary segments (exterior and holes) of the Euclidean distance from q to the
segment: exact, vectorised in numpy. Region.boundary_distance and Region.distance_outside, the
non-convex heuristic's D moments and the excursion figures all use `segment_distance`.

Moments of D over cells (`boundary_distance_moments`), exact up to rounding. For q in Q the nearest
boundary point is either the foot of the perpendicular on an edge e (then D = f_e(q) = n_e.(q - a_e),
linear, n_e the inward unit normal, q in e's slab) or a reflex vertex v (then D = g_v(q) = |q - v|);
a convex vertex is never the only nearest point of an interior point. Every cell is cut into convex
pieces (the cell itself when convex, else its constrained Delaunay triangles) and each piece into the
parts where one feature is nearest:
- the candidates are the features that can be nearest somewhere on the piece (their distance from the
  piece is below the least upper bound of D over it, min_e max_vertices dist(vertex, e));
- a piece straddling the slab boundary of a candidate edge is cut along it, so that every candidate
  edge is linear on the piece or not a candidate there;
- the lower envelope of the linear candidates is cut out exactly by half-planes {f_i <= f_j}, that of
  the reflex candidates by the perpendicular bisectors {|q - v| <= |q - w|};
- on a part where D = min(f_e, g_v) the two meet on a parabola (focus v, directrix the line of e);
  the part {g_v < f_e} is the convex region between the piece's edges and the parabola, integrated by
  Green's theorem along its straight pieces and parabolic arcs.
Every integral is then closed-form: polynomial moments as edge sums, |q - v| and |q - v| (q - v) through
Green's theorem with the fields (q - v)|q - v|/3 and (q - v)|q - v|(q - v)_x/4, whose fluxes are
closed forms (sqrt, asinh) along straight pieces and polynomials along the parabola (whose points are
as far from v as from the directrix), integrated exactly by 4-point Gauss-Legendre.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import shapely

__all__ = ["boundary_segments", "segment_distance", "reflex_vertices", "boundary_distance_moments"]

_CHUNK = 1 << 19            # points x segments per temporary array (4 MB of float64)
_MAX_DEPTH = 40             # slab cuts of one piece (a few in practice)


def boundary_segments(polygon):
    """(B, 4) [x0, y0, x1, y1]: every boundary segment of a polygon (exterior, then the holes), in
    ring order, zero-length ones dropped. For an oriented polygon (exterior counter-clockwise, holes
    clockwise) the interior is on the left of every segment."""
    segs = []
    for ring in [polygon.exterior, *polygon.interiors]:
        c = np.asarray(ring.coords, dtype=float)
        segs.append(np.hstack([c[:-1], c[1:]]))
    segs = np.vstack(segs)
    keep = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]) > 0
    return np.ascontiguousarray(segs[keep])


def segment_distance(points, segments):
    """min over `segments` (B, 4) of the Euclidean distance from each point (k, 2) to the segment: (k,).

    Exact up to rounding; a zero-length segment counts as its point."""
    q = np.asarray(points, dtype=float).reshape(-1, 2)
    ax, ay = segments[:, 0], segments[:, 1]
    bx, by = segments[:, 2] - ax, segments[:, 3] - ay
    dd = np.maximum(bx * bx + by * by, 1e-300)
    best = np.empty(len(q))
    step = max(1, _CHUNK // max(len(segments), 1))
    for start in range(0, len(q), step):
        px = q[start:start + step, 0, None] - ax
        py = q[start:start + step, 1, None] - ay
        s = np.clip((px * bx + py * by) / dd, 0.0, 1.0)
        px -= s * bx
        py -= s * by
        best[start:start + step] = np.sqrt((px * px + py * py).min(1))
    return best


def _pair_distance(points, segments):
    """(k, B): the distance from every point to every segment."""
    q = np.asarray(points, float).reshape(-1, 2)
    a = segments[:, :2]
    d = segments[:, 2:] - a
    w = q[:, None, :] - a[None]
    s = np.clip((w * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
    r = w - s[..., None] * d
    return np.sqrt((r * r).sum(-1))


def reflex_vertices(polygon):
    """(R, 2): the vertices of an oriented polygon (interior on the left of every ring) where the
    boundary turns right, i.e. whose interior angle exceeds pi."""
    out = []
    for ring in [polygon.exterior, *polygon.interiors]:
        c = np.asarray(ring.coords, float)[:-1]
        d_in = c - np.roll(c, 1, axis=0)
        d_out = np.roll(c, -1, axis=0) - c
        cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
        scale = np.hypot(*d_in.T) * np.hypot(*d_out.T)
        out.append(c[cross < -1e-12 * scale])
    return np.concatenate(out) if out else np.zeros((0, 2))


# ---- the region's boundary features --------------------------------------------------------------

@dataclass(frozen=True)
class _Features:
    segments: np.ndarray    # (B, 4)
    a: np.ndarray           # (B, 2) start points
    u: np.ndarray           # (B, 2) unit directions
    length: np.ndarray      # (B,)
    n: np.ndarray           # (B, 2) inward unit normals (left of the direction)
    c: np.ndarray           # (B,) f_e(q) = n_e . q - c_e
    reflex: np.ndarray      # (R, 2)
    end_index: np.ndarray   # (B,) the start point a[end_index[e]] that is edge e's end point
    reflex_index: np.ndarray    # (R,) reflex[r] = a[reflex_index[r]]
    tol: float              # length below which two positions are one


_FEATURES = weakref.WeakKeyDictionary()


def _features(region):
    feats = _FEATURES.get(region)
    if feats is None:
        segs = region.segments
        a = segs[:, :2].copy()
        d = segs[:, 2:] - a
        length = np.hypot(d[:, 0], d[:, 1])
        u = d / length[:, None]
        n = np.stack([-u[:, 1], u[:, 0]], axis=1)
        reflex = reflex_vertices(region.polygon)
        # every vertex starts one segment (rings are closed), so vertices are indexed by segment
        nearest = lambda pts: np.argmin(((pts[:, None, :] - a[None]) ** 2).sum(-1), axis=1)
        feats = _Features(segs, a, u, length, n, np.einsum("ij,ij->i", n, a), reflex,
                          nearest(segs[:, 2:]), nearest(reflex), 1e-12 * region.diameter)
        _FEATURES[region] = feats
    return feats


# ---- convex polygons ((k, 2) arrays, counter-clockwise) ------------------------------------------

def _next(P):
    """The polygon's vertices shifted by one: P[i + 1] (cyclic)."""
    return np.concatenate((P[1:], P[:1]))


def _edges(P):
    """(k, 4): the polygon's edges [x0, y0, x1, y1]."""
    return np.hstack((P, _next(P)))


def _clip(P, a, b):
    """P ∩ {q : a.q <= b}, or None when (nearly) empty."""
    d = P @ a - b
    inside = d <= 0.0
    if inside.all():
        return P
    if not inside.any():
        return None
    out = []
    k = len(P)
    for i in range(k):
        j = i + 1 if i + 1 < k else 0
        if inside[i]:
            out.append(P[i])
        if inside[i] != inside[j]:
            out.append(P[i] + (d[i] / (d[i] - d[j])) * (P[j] - P[i]))
    return np.array(out) if len(out) >= 3 else None


def _split(P, a, b):
    """The two sides {a.q <= b} and {a.q >= b} of P (either may be None)."""
    return _clip(P, a, b), _clip(P, -a, -b)


# Straight boundary piece X -> Y in coordinates w about a point v: the contributions to
# [∫1, ∫w_x, ∫w_y, ∫w_x^2, ∫w_x w_y, ∫w_y^2] (the polygon edge sums) and to ∫|w|, ∫|w| w.

def _straight_poly(X, Y):
    """(S, 2) starts and ends -> (S, 6) polygon-moment contributions (Green, field m(w) w / (deg + 2))."""
    cr = X[:, 0] * Y[:, 1] - X[:, 1] * Y[:, 0]
    x0, y0, x1, y1 = X[:, 0], X[:, 1], Y[:, 0], Y[:, 1]
    return np.stack([cr / 2, (x0 + x1) * cr / 6, (y0 + y1) * cr / 6,
                     (x0 * x0 + x0 * x1 + x1 * x1) * cr / 12,
                     (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0) * cr / 24,
                     (y0 * y0 + y0 * y1 + y1 * y1) * cr / 12], axis=1)


def _straight_radial(X, Y):
    """(S, 2) starts and ends (relative to v) -> (S, 3) contributions to ∫|w|, ∫|w| w_x, ∫|w| w_y."""
    e = Y - X
    length = np.hypot(e[:, 0], e[:, 1])
    keep = length > 0
    out = np.zeros((len(X), 3))
    if not keep.any():
        return out
    X, e, length = X[keep], e[keep], length[keep]
    u = e / length[:, None]
    nu = np.stack([u[:, 1], -u[:, 0]], axis=1)            # outward normal of a ccw boundary
    h = np.einsum("ij,ij->i", X, nu)
    t0 = np.einsum("ij,ij->i", X, u)
    t1 = t0 + length
    ah = np.abs(h)
    r0, r1 = np.hypot(h, t0), np.hypot(h, t1)
    with np.errstate(divide="ignore", invalid="ignore"):
        asinh = np.where(ah > 0, np.arcsinh(t1 / np.where(ah > 0, ah, 1.0))
                         - np.arcsinh(t0 / np.where(ah > 0, ah, 1.0)), 0.0)
    i0 = 0.5 * (t1 * r1 - t0 * r0 + h * h * asinh)        # ∫ sqrt(h^2 + t^2) dt
    i1 = (r1 ** 3 - r0 ** 3) / 3.0                         # ∫ t sqrt(h^2 + t^2) dt
    out[keep, 0] = h * i0 / 3.0
    out[keep, 1:] = (h / 4.0)[:, None] * (h[:, None] * nu * i0[:, None] + u * i1[:, None])
    return out


_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)          # exact for degree 7


def _arc_integrals(n, p, t0, t1):
    """Green contributions of the parabola arc w(t) = t u + (t^2/(4p) - p) n, t0 -> t1 (w about the
    focus; its points are as far from the focus as from the directrix, |w| = t^2/(4p) + p, and
    w x w' = |w|): polynomial moments (6,) and ∫|w|, ∫|w| w (3,)."""
    u = np.array([n[1], -n[0]])
    t = 0.5 * (t1 + t0) + 0.5 * (t1 - t0) * _GL_X
    wt = 0.5 * (t1 - t0) * _GL_W
    g = t * t / (4 * p) + p
    w = t[:, None] * u + (g - 2 * p)[:, None] * n
    x, y = w[:, 0], w[:, 1]
    cr = g                                                 # w x w'
    poly = np.array([np.sum(wt * cr) / 2, np.sum(wt * x * cr) / 3, np.sum(wt * y * cr) / 3,
                     np.sum(wt * x * x * cr) / 4, np.sum(wt * x * y * cr) / 4,
                     np.sum(wt * y * y * cr) / 4])
    rad = np.array([np.sum(wt * g * cr) / 3, np.sum(wt * g * x * cr) / 4, np.sum(wt * g * y * cr) / 4])
    return poly, rad


def _polygon_poly(W):
    """Polygon moments (6,) of a ccw polygon given relative to the point of interest."""
    return _straight_poly(W, _next(W)).sum(0)


def _linear_moments(P, n, c):
    """∫_P f and ∫_P f q for f(q) = n.q - c over a convex polygon P."""
    o = P[0]
    m = _polygon_poly(P - o)
    area, S, II = m[0], m[1:3], np.array([[m[3], m[4]], [m[4], m[5]]])
    c0 = n @ o - c                                          # f = n.w + c0, w = q - o
    mass = n @ S + c0 * area
    first = o * mass + II @ n + c0 * S
    return mass, first


def _radial_moments(P, v):
    """∫_P |q - v| and ∫_P |q - v| q over a convex polygon P."""
    W = P - v
    r = _straight_radial(W, _next(W)).sum(0)
    return r[0], r[1:] + v * r[0]


def _min_linear_radial(P, n, c, v):
    """∫_P min(f, g) and ∫_P min(f, g) q, f(q) = n.q - c, g(q) = |q - v|, with f(v) > 0: the part
    where g < f is cut off along the parabola |q - v| = f(q)."""
    mass, first = _linear_moments(P, n, c)
    p = 0.5 * (n @ v - c)
    W = P - v
    u = np.array([n[1], -n[0]])
    tt = W @ u
    ss = W @ n + p                                          # parabola coordinates about its vertex
    phi = ss - tt * tt / (4 * p)                            # > 0: inside the parabola (g < f)
    if np.all(phi <= 0):
        # the boundary misses the parabola's interior: so does P, being convex and bounded
        return mass, first
    pts, tpar = [], []
    k = len(W)
    for i in range(k):
        j = i + 1 if i + 1 < k else 0
        pts.append(W[i])
        tpar.append(tt[i])
        dt, ds = tt[j] - tt[i], ss[j] - ss[i]
        qa, qb, qc = -dt * dt / (4 * p), ds - 2 * tt[i] * dt / (4 * p), phi[i]
        roots = []
        if abs(qa) > 1e-300:
            disc = qb * qb - 4 * qa * qc
            if disc > 0:
                sq = np.sqrt(disc)
                q_ = -0.5 * (qb + np.copysign(sq, qb))
                roots = [q_ / qa, qc / q_ if q_ != 0 else np.nan]
        elif qb != 0:
            roots = [-qc / qb]
        for lam in sorted(r for r in roots if 1e-12 < r < 1 - 1e-12):
            pts.append(W[i] + lam * (W[j] - W[i]))
            tpar.append(tt[i] + lam * dt)
    pts = np.array(pts)
    tpar = np.array(tpar)
    nxt = _next(pts)
    mid = 0.5 * (pts + nxt)
    mid_phi = mid @ n + p - (mid @ u) ** 2 / (4 * p)
    inside = mid_phi > 0                                    # each sub-segment pts[i] -> pts[i+1]
    poly = _straight_poly(pts[inside], nxt[inside]).sum(0)
    rad = _straight_radial(pts[inside], nxt[inside]).sum(0)
    if not inside.all():
        m = len(pts)
        exits = [i for i in range(m) if inside[i - 1] and not inside[i]]     # leaves at pts[i]
        for i in exits:
            j = i
            while not inside[j % m]:
                j += 1
            t_exit, t_entry = tpar[i], tpar[j % m]
            ap, ar = _arc_integrals(n, p, t_exit, t_entry)
            poly, rad = poly + ap, rad + ar
    area, S, II = poly[0], poly[1:3], np.array([[poly[3], poly[4]], [poly[4], poly[5]]])
    j0 = n @ S + 2 * p * area - rad[0]                      # ∫_R (f - g), f = n.w + 2p
    j1 = II @ n + 2 * p * S - rad[1:]                        # ∫_R (f - g) w
    return mass - j0, first - (j1 + v * j0)


def _candidates(P, F):
    """Edges and reflex vertices that can be nearest somewhere on P (indices)."""
    dv = _pair_distance(P, F.segments)                      # (k, B)
    upper = dv.max(0).min() + F.tol                         # D <= d_e, d_e convex: max at a vertex
    # the distance between P and an edge: from P's vertices to the edge, or from the edge's end points
    # to P's boundary (a boundary point of Q is never inside P)
    to_p = _pair_distance(F.a, _edges(P)).min(1)            # every region vertex to P
    lower = np.minimum(dv.min(0), np.minimum(to_p, to_p[F.end_index]))
    edges = np.flatnonzero(lower <= upper)
    verts = np.flatnonzero(to_p[F.reflex_index] <= upper) if len(F.reflex) else np.zeros(0, int)
    return edges, verts


def _contains(P, pts):
    """Points (R, 2) inside the closed convex ccw polygon P."""
    e = _next(P) - P
    w = pts[:, None, :] - P[None]
    return np.all(e[None, :, 0] * w[..., 1] - e[None, :, 1] * w[..., 0] >= 0, axis=1)


def _piece_moments(P, F, depth=0):
    """∫_P D and ∫_P D q over one convex piece P of Q."""
    edges, verts = _candidates(P, F)
    active = []
    for e in edges:
        t = (P - F.a[e]) @ F.u[e]
        for bound in (0.0, F.length[e]):
            if t.min() < bound - F.tol and t.max() > bound + F.tol and depth < _MAX_DEPTH:
                total_m, total_f = 0.0, np.zeros(2)
                for part in _split(P, F.u[e], F.u[e] @ F.a[e] + bound):
                    if part is not None:
                        m, f = _piece_moments(part, F, depth + 1)
                        total_m, total_f = total_m + m, total_f + f
                return total_m, total_f
        if t.min() >= -F.tol and t.max() <= F.length[e] + F.tol and \
                F.n[e] @ P.mean(0) - F.c[e] >= 0:
            active.append(e)
    mass, first = 0.0, np.zeros(2)
    parts = []
    for i in active:                                        # lower envelope of the linear features
        Pi = P
        for j in active:
            if j != i:
                Pi = _clip(Pi, F.n[i] - F.n[j], F.c[i] - F.c[j])
                if Pi is None:
                    break
        if Pi is not None:
            parts.append((Pi, i))
    if not active:
        parts.append((P, None))
    for Pi, i in parts:
        vs = verts
        if i is not None and len(vs):
            fmax = (Pi @ F.n[i] - F.c[i]).max()
            fv = F.reflex[vs] @ F.n[i] - F.c[i]
            near = _pair_distance(F.reflex[vs], _edges(Pi)).min(1)
            near = np.where(_contains(Pi, F.reflex[vs]), 0.0, near)
            vs = vs[(fv > 0) & (near < fmax)]
        if len(vs) == 0:
            if i is None:
                raise ValueError("a piece of the region has no nearest boundary feature")
            m, f = _linear_moments(Pi, F.n[i], F.c[i])
            mass, first = mass + m, first + f
            continue
        for v in vs:                                        # lower envelope of the reflex vertices
            Piv = Pi
            pv = F.reflex[v]
            for w in vs:
                if w != v:
                    pw = F.reflex[w]
                    Piv = _clip(Piv, 2 * (pw - pv), pw @ pw - pv @ pv)
                    if Piv is None:
                        break
            if Piv is None:
                continue
            if i is None:
                m, f = _radial_moments(Piv, pv)
            else:
                m, f = _min_linear_radial(Piv, F.n[i], F.c[i], pv)
            mass, first = mass + m, first + f
    return mass, first


def _convex_pieces(geom):
    """Convex ccw pieces of a (Multi)Polygon: each convex part as it is, the others triangulated."""
    parts = [geom] if geom.geom_type == "Polygon" else [g for g in getattr(geom, "geoms", [])
                                                        if g.geom_type == "Polygon"]
    out = []
    for g in parts:
        if g.is_empty or g.area <= 0.0:
            continue
        if not g.interiors and g.convex_hull.area - g.area <= 1e-12 * g.area:
            ring = np.asarray(shapely.orient_polygons(g).exterior.coords, float)[:-1]
            out.append(ring)
            continue
        tris = shapely.get_parts(shapely.constrained_delaunay_triangles(g))
        for t in tris:
            c = np.asarray(t.exterior.coords, float)[:3]
            if (c[1, 0] - c[0, 0]) * (c[2, 1] - c[0, 1]) - (c[1, 1] - c[0, 1]) * (c[2, 0] - c[0, 0]) < 0:
                c = c[::-1]
            out.append(c)
    return out


def boundary_distance_moments(geoms, region):
    """∫_{V_i} D and ∫_{V_i} D q for every cell V_i (shapely (Multi)Polygons inside the region; empty
    ones give 0), exact up to rounding: mass (n,), first (n, 2). D is the distance to the region's
    boundary (`segment_distance`)."""
    F = _features(region)
    mass, first = np.zeros(len(geoms)), np.zeros((len(geoms), 2))
    for k, g in enumerate(geoms):
        if g is None or g.is_empty:
            continue
        for P in _convex_pieces(g):
            m, f = _piece_moments(P, F)
            mass[k] += m
            first[k] += f
    return mass, first
