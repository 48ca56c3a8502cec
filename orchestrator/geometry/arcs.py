"""Cells bounded by straight segments and circular arcs, and their exact moments.

`ArcCells` holds every boundary piece once: straight `segments` (S, 4) with `left`/`right` owners
(as geometry.cells.Cells) and `arcs` (A, 8) = [x0, y0, x1, y1, cx, cy, radius, sweep]: from
(x0, y0) to (x1, y1) around the centre (cx, cy), counter-clockwise for sweep > 0, |sweep| <= 2 pi,
with `arc_left`/`arc_right` owners (-1: nobody). The cell on a piece's left gets its integrals added,
the one on its right subtracted.

Moments (Green's theorem, piece by piece): an arc contributes what its chord (x0, y0) -> (x1, y1)
contributes plus sign(sweep) times the integral over its cap, the circular segment between arc and
chord. So a cell's integral of any density is the density's own polygon moments over the chord cells
(`chord_cells`: the segments and the chords, closed boundaries, any density of hetcov.density) plus
the caps:
- uniform density: closed forms in the cap's chord frame (`cap_moments`; below a half-angle of 0.6
  their Taylor series, so that thin caps of huge circles keep full relative accuracy);
- any other density: tensor Gauss-Legendre quadrature on the cap (`cap_quadrature`), with panels no
  longer than a given length `h`; for a Gaussian component, 12 x 12 nodes on panels of twice its
  smallest standard deviation, only within 13 standard deviations of its mean (docs/partitions.md
  gives the error bound; tested against refined quadrature).

`cell_outlines` gives every boundary piece of any Cells or ArcCells as a polyline (arcs sampled
finely from the exact circle), for figures and viewers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .cells import Cells
from .moments import Moments

__all__ = ["ArcCells", "cap_moments", "cap_quadrature", "cell_outlines", "arc_points", "scatter_caps"]

_TWO_PI = 2.0 * np.pi
SERIES_BELOW = 0.6      # half-angles below this use the Taylor series of the cap integrals


@dataclass
class ArcCells:
    n: int
    segments: np.ndarray            # (S, 4) straight pieces
    left: np.ndarray                # (S,)
    right: np.ndarray               # (S,) -1: nobody (the region's boundary or an uncovered side)
    arcs: np.ndarray                # (A, 8) [x0, y0, x1, y1, cx, cy, radius, sweep]
    arc_left: np.ndarray            # (A,)
    arc_right: np.ndarray           # (A,)
    points: np.ndarray = None       # (n, 2) generators
    region: object = None
    _chords: Cells = None

    @property
    def chords(self):
        return self.arcs[:, :4]

    def chord_cells(self) -> Cells:
        """The cells with every arc replaced by its chord (closed polygonal boundaries)."""
        if self._chords is None:
            seg = np.concatenate([self.segments, self.chords])
            left = np.concatenate([self.left, self.arc_left])
            right = np.concatenate([self.right, self.arc_right])
            keep = (seg[:, 0] != seg[:, 2]) | (seg[:, 1] != seg[:, 3])     # full circles: no chord
            self._chords = Cells(self.n, None, None, None, self.points, seg[keep], left[keep],
                                 right[keep], self.region, None, None)
        return self._chords

    @property
    def neighbours(self):
        """(P, 2) pairs i < j sharing a boundary piece."""
        lr = np.concatenate([np.stack([self.left, self.right], 1), np.stack([self.arc_left, self.arc_right], 1)])
        lr = np.sort(lr[(lr >= 0).all(axis=1)], axis=1)
        return np.unique(lr, axis=0) if len(lr) else np.zeros((0, 2), dtype=int)


# ---- caps ---------------------------------------------------------------------------------------

_SERIES = (     # (lowest power, coefficients of beta^(p), beta^(p+2), ...), exact rationals
    (3, (2/3, -2/15, 4/315, -2/2835, 4/155925, -4/6081075, 8/638512875, -2/10854718875,
         4/1856156927625, -4/194896477400625, 8/49308808782358125)),
    (5, (2/15, -11/315, 17/3780, -461/1247400, 8303/389188800, -24911/27243216000,
         168151/5557616064000, -1513361/1900704693888000, 7913/463788509184000,
         -98065811/323150209236062208000, 2206480753/484725313854093312000000)),
    (5, (2/15, -4/63, 2/135, -68/31185, 124/552825, -8/467775, 10922/10854718875,
         -1028/21837140325, 292/162820783125, -10168/179304759208575, 243148/160789593855515625)),
    (7, (4/105, -4/315, 4/1925, -64/289575, 1208/70945875, -404/402026625, 29116/618718975875,
         -12944/7218388051875, 6904/121750145141625, -372824/246544043911790625,
         4971016/144228265688397515625)),
)


def _series(k, beta):
    p, coef = _SERIES[k]
    b2 = beta * beta
    acc = np.zeros_like(beta)
    for c in coef[::-1]:
        acc = acc * b2 + c
    return acc * beta ** p


def cap_integrals(beta):
    """(F0, F1, F2, F3) of caps of half-angle beta on the unit circle, in the chord frame (u along
    the chord, v from the chord towards the arc): area F0, int v F1, int u^2 F2, int v^2 F3 (int u
    and int u v vanish). On radius rho they scale by rho^2, rho^3, rho^4, rho^4."""
    beta = np.asarray(beta, dtype=float)
    s, c = np.sin(beta), np.cos(beta)
    s3 = s ** 3
    out = [beta - s * c,
           s - s3 / 3.0 - c * beta,
           beta / 4.0 - np.sin(4 * beta) / 16.0 - (2.0 / 3.0) * c * s3,
           (0.75 * beta + 0.5 * np.sin(2 * beta) + np.sin(4 * beta) / 16.0 - 3 * c * (2 * s - (2.0 / 3.0) * s3)
            + 3 * c * c * (beta + s * c) - 2 * c ** 3 * s) / 3.0]
    small = beta < SERIES_BELOW
    if small.any():
        for k in range(4):
            out[k] = np.where(small, _series(k, np.where(small, beta, 0.0)), out[k])
    return out


def cap_frames(arcs):
    """Per arc: sign of the sweep, half-angle beta, radius, chord midpoint m (A, 2), unit vector e
    (A, 2) from the chord towards the arc's midpoint, and t the chord's unit direction."""
    arcs = np.asarray(arcs, dtype=float).reshape(-1, 8)
    p0, p1, c = arcs[:, 0:2], arcs[:, 2:4], arcs[:, 4:6]
    rho, sweep = arcs[:, 6], arcs[:, 7]
    sign = np.sign(sweep)
    beta = 0.5 * np.abs(sweep)
    m = 0.5 * (p0 + p1)
    # from the centre for wide caps, from the chord (exact even for huge circles) for narrow ones
    th0 = np.arctan2(p0[:, 1] - c[:, 1], p0[:, 0] - c[:, 0])
    mid = th0 + 0.5 * sweep
    e_c = np.stack([np.cos(mid), np.sin(mid)], axis=1)
    d = p1 - p0
    dl = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        e_ch = sign[:, None] * np.stack([d[:, 1], -d[:, 0]], axis=1) / dl[:, None]
    e = np.where((beta <= 0.5 * np.pi)[:, None] & (dl > 0)[:, None], e_ch, e_c)
    t = np.stack([-e[:, 1], e[:, 0]], axis=1)
    return sign, beta, rho, m, e, t


def cap_moments(arcs) -> Moments:
    """Signed moments (mass, first, second about the origin) of density 1 over every arc's cap."""
    sign, beta, rho, m, e, t = cap_frames(arcs)
    F0, F1, F2, F3 = cap_integrals(beta)
    r2 = rho * rho
    A = r2 * F0
    Mv = r2 * rho * F1
    Muu = r2 * r2 * F2
    Mvv = r2 * r2 * F3
    first = A[:, None] * m + Mv[:, None] * e
    vm = Mv[:, None, None] * (m[:, :, None] * e[:, None, :] + e[:, :, None] * m[:, None, :])
    second = A[:, None, None] * m[:, :, None] * m[:, None, :] + vm \
        + Muu[:, None, None] * t[:, :, None] * t[:, None, :] + Mvv[:, None, None] * e[:, :, None] * e[:, None, :]
    return Moments(sign * A, sign[:, None] * first, sign[:, None, None] * second)


@lru_cache(maxsize=None)
def _gauss_legendre(order):
    return np.polynomial.legendre.leggauss(order)


MAX_PANELS = 4_000_000      # panels per pass of cap_quadrature
MAX_TURN = 0.5              # radians of arc per panel at most


def cap_quadrature(arcs, h, order=10, near=None):
    """Nodes (N, 2), weights (N,) and arc index (N,) with sum_k w_k f(x_k) over one arc's nodes =
    the signed integral of f over its cap. The cap is swept by chords of the angle t in [-beta, beta]
    (x = m + rho sin t . t_hat + v e, 0 <= v <= rho (cos t - cos beta)); Gauss-Legendre of `order`
    nodes in t and in v on panels whose extent is at most h and whose arc turns by at most MAX_TURN.
    `near` = (centres (K, 2), radii (K,)): only the panels that can reach within radius_k of some
    centre_k (where f is not negligible)."""
    sign, beta, rho, m, e, t = cap_frames(arcs)
    A = len(beta)
    empty = np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=int)
    if A == 0:
        return empty
    g, gw = _gauss_legendre(order)
    h = float(h)
    n_t = np.maximum(np.ceil(2 * beta * rho / h), np.ceil(2 * beta / MAX_TURN))
    n_t = np.maximum(1, n_t).astype(np.int64)
    height = 2 * rho * np.sin(0.5 * beta) ** 2
    n_v = np.maximum(1, np.ceil(height / h)).astype(np.int64)
    count = n_t * n_v
    if count.sum() > MAX_PANELS:
        raise ValueError(f"cap_quadrature: {count.sum()} panels; use a longer panel length than {h:g}")
    a = np.repeat(np.arange(A), count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    it, iv = k // n_v[a], k % n_v[a]
    dt = 2 * beta[a] / n_t[a]
    t_lo = -beta[a] + it * dt
    if near is not None:
        centres = np.asarray(near[0], float).reshape(-1, 2)
        radii = np.broadcast_to(np.asarray(near[1], float), (len(centres),))
        tc = t_lo + 0.5 * dt
        vc = rho[a] * 2 * np.sin(0.5 * (beta[a] + tc)) * np.sin(0.5 * (beta[a] - tc)) * (iv + 0.5) / n_v[a]
        xc = m[a] + (rho[a] * np.sin(tc))[:, None] * t[a] + vc[:, None] * e[a]
        reach = radii + 2 * h
        keep = np.zeros(len(a), dtype=bool)
        for c, r_ in zip(centres, reach):
            keep |= (xc[:, 0] - c[0]) ** 2 + (xc[:, 1] - c[1]) ** 2 <= r_ * r_
        a, it, iv, dt, t_lo = a[keep], it[keep], iv[keep], dt[keep], t_lo[keep]
        if not len(a):
            return empty
    b, r = beta[a], rho[a]
    tn = t_lo[:, None] + 0.5 * dt[:, None] * (g + 1)[None]                    # (P, order)
    tw = 0.5 * dt[:, None] * gw[None]
    # product form of cos t - cos beta: no cancellation near the ends
    vmax = r[:, None] * 2 * np.sin(0.5 * (b[:, None] + tn)) * np.sin(0.5 * (b[:, None] - tn))
    eta = (iv[:, None] + 0.5 * (g + 1)[None]) / n_v[a][:, None]                # (P, order)
    ew = 0.5 * gw[None] / n_v[a][:, None]
    u = r[:, None] * np.sin(tn)
    v = vmax[:, :, None] * eta[:, None, :]                                    # (P, order, order)
    w = (tw * r[:, None] * np.cos(tn) * vmax)[:, :, None] * ew[:, None, :] * sign[a][:, None, None]
    x = m[a][:, None, None, :] + u[:, :, None, None] * t[a][:, None, None, :] \
        + v[..., None] * e[a][:, None, None, :]
    return x.reshape(-1, 2), w.ravel(), np.repeat(a, order * order)


def quadrature_cap_moments(arcs, func, h, order=10, near=None) -> Moments:
    """Signed moments of the density `func` ((k, 2) -> (k,)) over every arc's cap by cap_quadrature."""
    A = len(arcs)
    x, w, idx = cap_quadrature(arcs, h, order, near)
    if len(w) == 0:
        return Moments.zeros(A)
    f = np.asarray(func(x), dtype=float) * w
    mass = np.bincount(idx, f, A)
    first = np.stack([np.bincount(idx, f * x[:, 0], A), np.bincount(idx, f * x[:, 1], A)], 1)
    sxx = np.bincount(idx, f * x[:, 0] ** 2, A)
    sxy = np.bincount(idx, f * x[:, 0] * x[:, 1], A)
    syy = np.bincount(idx, f * x[:, 1] ** 2, A)
    second = np.stack([np.stack([sxx, sxy], -1), np.stack([sxy, syy], -1)], -2)
    return Moments(mass, first, second)


def scatter_caps(cells, mom: Moments) -> Moments:
    """Per-arc cap moments into cells: + on the arc's left, - on its right."""
    n = cells.n
    out = Moments.zeros(n)
    for owners, sgn in ((cells.arc_left, 1.0), (cells.arc_right, -1.0)):
        ok = owners >= 0
        if not ok.any():
            continue
        o = owners[ok]
        out.mass += sgn * np.bincount(o, mom.mass[ok], n)
        for j in range(2):
            out.first[:, j] += sgn * np.bincount(o, mom.first[ok, j], n)
            for k in range(2):
                out.second[:, j, k] += sgn * np.bincount(o, mom.second[ok, j, k], n)
    return out


# ---- drawing --------------------------------------------------------------------------------------

def arc_points(arcs, max_angle=np.pi / 90, max_step=None):
    """A polyline (k, 2) per arc, from its start to its end, exact points of its circle, at most
    `max_angle` rad (and `max_step` length, if given) apart."""
    arcs = np.asarray(arcs, dtype=float).reshape(-1, 8)
    out = []
    for a in arcs:
        x0, y0, x1, y1, cx, cy, r, sweep = a
        steps = int(np.ceil(abs(sweep) / max_angle))
        if max_step:
            steps = max(steps, int(np.ceil(abs(sweep) * r / max_step)))
        steps = max(steps, 1)
        th0 = np.arctan2(y0 - cy, x0 - cx)
        psi = sweep * np.arange(steps + 1) / steps
        # anchored at the start point: exact for huge circles too
        k = 2 * r * np.sin(0.5 * psi)
        ang = th0 + 0.5 * psi
        pts = np.column_stack([x0 - k * np.sin(ang), y0 + k * np.cos(ang)])
        pts[-1] = (x1, y1)
        out.append(pts)
    return out


def cell_outlines(cells, max_angle=np.pi / 90, max_step=None):
    """Every boundary piece of a partition once, as polylines: (polylines [ (k, 2) ], left (P,),
    right (P,)) with -1 for no cell. Works for Cells (segments only) and ArcCells (arcs sampled from
    the exact circles, at most `max_angle` rad apart)."""
    seg = np.asarray(cells.segments, dtype=float).reshape(-1, 4)
    lines = [s.reshape(2, 2) for s in seg]
    left = [np.asarray(cells.left, int)]
    right = [np.asarray(cells.right, int)]
    arcs = getattr(cells, "arcs", None)
    if arcs is not None and len(arcs):
        lines += arc_points(arcs, max_angle, max_step)
        left.append(np.asarray(cells.arc_left, int))
        right.append(np.asarray(cells.arc_right, int))
    return lines, np.concatenate(left), np.concatenate(right)


def outline_edges(cells, max_angle=np.pi / 90):
    """(E, 4) segments [x0, y0, x1, y1] and (E,) left owners drawing every piece (arcs as short
    chords of their exact circle), for figures that draw segments."""
    lines, left, _ = cell_outlines(cells, max_angle)
    if not lines:
        return np.zeros((0, 4)), np.zeros(0, dtype=int)
    counts = np.array([len(p) - 1 for p in lines])
    edges = np.concatenate([np.concatenate([p[:-1], p[1:]], axis=1) for p in lines])
    return edges, np.repeat(left, counts)
