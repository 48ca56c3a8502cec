"""Cell moments as sums over oriented boundary segments (Green / divergence theorem).

Every integral over a cell is a line integral over its boundary, so it is computed per boundary
segment once (`Cells.segments`) and added to the cell on the segment's left and subtracted from the
cell on its right: convex, non-convex, multi-part and holed cells are all the same case.

Closed forms:
- polynomial (uniform) density: Green's theorem, coordinates taken about a reference point;
- Gaussian component N(mu, Sigma): whiten z = L^-1 (x - mu) (Sigma = L L^T), then for every
  segment A->B in z with foot point F at distance h from the origin and positions s_A < s_B along it
    mass   of the signed triangle (0, A, B) = angle/2pi - sign * [T(h, s_B/h) - T(h, s_A/h)]  (Owen's T)
    int z phi      = - oint phi n ds                       (erf terms)
    int z_i z_j phi = delta_ij M - oint z_j n_i phi ds      (erf and exp terms)
  The angle terms of a cell add up to its winding number about the mean (1 for the cell holding
  the mean, else 0; fractional only with the mean on the boundary), so the winding number is found
  by locating the mean (nearest generator) and only the T parts are summed: what is left is of the
  size of the cell's own mass, which keeps tail cells accurate. The T differences come from
  scipy's Owen's T, except far out along a line (h and the nearer |s| both > 4 sigma), where T
  differences cancel (relative loss ~ exp(min(h, s)^2 / 2) eps) and composite Gauss-Legendre on
  the smooth integrand is used instead (~1e-13 relative).
- Segments farther than CUTOFF (13 sigma, whitened) from a mean contribute < 1e-36 and are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, owens_t

from . import segment_kernel

TINY = 1e-15            # centroid is NaN where mass <= TINY * total mass (and where mass <= 0)
_TWO_PI = 2.0 * np.pi


@dataclass
class Moments:
    mass: np.ndarray        # (n,)
    first: np.ndarray       # (n, 2)
    second: np.ndarray      # (n, 2, 2) about the origin

    @property
    def centroid(self):
        m = self.mass
        total = float(np.sum(np.abs(m)))
        ok = m > max(TINY * total, 1e-300)
        out = np.full((len(m), 2), np.nan)
        out[ok] = self.first[ok] / m[ok, None]
        return out

    def __add__(self, other):
        return Moments(self.mass + other.mass, self.first + other.first, self.second + other.second)

    def scaled(self, c):
        return Moments(c * self.mass, c * self.first, c * self.second)

    @classmethod
    def zeros(cls, n):
        return cls(np.zeros(n), np.zeros((n, 2)), np.zeros((n, 2, 2)))


def _scatter(cells, values, ncomp=1):
    """Sum per-segment values (S, ncomp, d) into cells (n, ncomp, d): + left, - right."""
    S = len(cells.segments)
    n = cells.n
    v = values.reshape(S, ncomp, values.shape[-1] if S == 0 else -1)   # no segments: a disk's cell
    d = v.shape[2]
    inner = cells.right >= 0
    if ncomp == 1:
        idx = np.concatenate([cells.left, cells.right[inner]])
    else:
        comp = np.arange(ncomp)
        idx = np.concatenate([(cells.left[:, None] * ncomp + comp).ravel(),
                              (cells.right[inner][:, None] * ncomp + comp).ravel()])
    vv = np.concatenate([v.reshape(S * ncomp, d), -v[inner].reshape(-1, d)])
    out = np.empty((n * ncomp, d))
    for j in range(d):
        out[:, j] = np.bincount(idx, vv[:, j], minlength=n * ncomp)
    return out.reshape(n, ncomp, d)


def polygon_moments(cells, ref=None) -> Moments:
    """Moments of the density 1 over every cell (area, first, second about the origin)."""
    seg = cells.segments
    if ref is None:
        ref = np.zeros(2) if len(seg) == 0 else 0.5 * (seg[:, :2].min(0) + seg[:, :2].max(0))
    x0 = seg[:, 0] - ref[0]
    y0 = seg[:, 1] - ref[1]
    x1 = seg[:, 2] - ref[0]
    y1 = seg[:, 3] - ref[1]
    cr = x0 * y1 - x1 * y0
    vals = np.stack([
        cr / 2.0,
        cr * (x0 + x1) / 6.0,
        cr * (y0 + y1) / 6.0,
        cr * (x0 * x0 + x0 * x1 + x1 * x1) / 12.0,
        cr * (x0 * y1 + 2.0 * x0 * y0 + 2.0 * x1 * y1 + x1 * y0) / 24.0,
        cr * (y0 * y0 + y0 * y1 + y1 * y1) / 12.0,
    ], axis=1)
    acc = _scatter(cells, vals)[:, 0, :]
    M = acc[:, 0]
    L = acc[:, 1:3]
    S2 = np.stack([acc[:, [3, 4]], acc[:, [4, 5]]], axis=1)
    return _shift(M, L, S2, ref)


def _shift(M, L, S2, c):
    """Moments about c -> about the origin."""
    first = L + M[:, None] * c
    second = S2 + c[None, :, None] * L[:, None, :] + L[:, :, None] * c[None, None, :] \
        + M[:, None, None] * np.outer(c, c)
    return Moments(M, first, second)


def _dPhi(sa, sb):
    """Phi(sb) - Phi(sa) for sa <= sb without cancellation in the tails."""
    pos = sa > 0
    return ndtr(np.where(pos, -sa, sb)) - ndtr(np.where(pos, -sb, sa))


_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)
_GL_PANELS = 16


def _tdiff_gl(h, sa, sb, panels):
    """(1/2pi) int_sa^sb h exp(-(h^2+s^2)/2) / (h^2+s^2) ds by composite 8-point Gauss-Legendre."""
    ell = (sb - sa) / panels
    k = np.arange(panels)
    mid = sa[:, None] + ell[:, None] * (k + 0.5)[None]               # (P, panels)
    s = (mid[:, :, None] + 0.5 * ell[:, None, None] * _GL_NODES).reshape(len(h), -1)
    h2 = (h * h)[:, None]
    r2 = h2 + s * s
    f = np.exp(-0.5 * r2) / r2
    return (0.5 / _TWO_PI) * h * ell * (f.reshape(len(h), panels, -1) @ _GL_WEIGHTS).sum(1)


def _tdiff(h, sa, sb):
    """T(h, sb/h) - T(h, sa/h) for h >= 0, sa <= sb, accurate relative to the triangle's mass.

    Owen's T differences lose about exp(min(h, |s|)^2 / 2) * eps relative where both h and the
    nearer |s| are large (the far tail). There the integrand (1/2pi) h exp(-(h^2+s^2)/2)/(h^2+s^2)
    over [sa, sb], smooth with poles at s = +-ih, is integrated by composite Gauss-Legendre
    instead (at most 16 panels of length <= h/2 and <= 2/r_max; ~1e-13 relative)."""
    ell = sb - sa
    near_s = np.where(sa > 0, sa, np.where(sb < 0, -sb, 0.0))
    tail = np.minimum(h, near_s) > 4.0
    if not tail.any():
        return _tdiff_owens(h, sa, sb)
    panels = np.zeros_like(h)
    ht, et = h[tail], ell[tail]
    rmax = np.sqrt(ht * ht + np.maximum(sa[tail] ** 2, sb[tail] ** 2))
    need = np.maximum(2.0 * et / ht, 0.5 * et * rmax)
    panels[tail] = np.where(need <= _GL_PANELS, np.maximum(np.ceil(need), 1.0), 0.0)
    out = np.empty_like(h)
    for p in np.unique(panels[panels > 0]):
        sel = panels == p
        out[sel] = _tdiff_gl(h[sel], sa[sel], sb[sel], int(p))
    rest = panels == 0
    if rest.any():
        out[rest] = _tdiff_owens(h[rest], sa[rest], sb[rest])
    return out


def _tdiff_owens(h, sa, sb):
    """T(h, sb/h) - T(h, sa/h) from Owen's T, with the far-tail identity where it cancels less:
    beyond the foot point (|s| > h on both ends) T(h, s/h) = Q(h)/2 + Q(s)/2 - Q(h)Q(s) - T(s, h/s)."""
    far = (sa > h) | (sb < -h)
    pa = np.where(sb < 0, -sb, sa)                     # nearer |s| (far case)
    pb = np.where(sb < 0, -sa, sb)                     # farther |s|
    ok = h > 0
    hs = np.where(ok, h, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.concatenate([np.where(far, pb, hs), np.where(far, pa, hs)])
        a = np.concatenate([np.where(far, h / pb, sb / hs), np.where(far, h / pa, sa / hs)])
    t = owens_t(x, a)
    k = len(h)
    t1, t2 = t[:k], t[k:]
    farval = (0.5 - ndtr(-h)) * (ndtr(-pb) - ndtr(-pa)) - t1 + t2
    return np.where(far, farval, np.where(ok, t1 - t2, 0.0))


CUTOFF = 13.0           # whitened distance beyond which a segment's Gaussian terms are < 1e-36

# Gauss-Legendre rules for a segment's two line integrals (nodes, largest ell / h, largest
# (ell / 2) max(|s_A|, |s_B|)): inside these limits each rule is at the rounding floor (relative
# error below 1e-14 against 50-digit quadrature over h in [0.01, 16], |s| <= 13, at twice the
# limits and more; docs/numerics.md). Outside them Owen's T and the normal CDF are used.
_LINE_RULES = tuple((*np.polynomial.legendre.leggauss(m), tau, alpha)
                    for m, tau, alpha in ((8, 0.25, 0.5), (12, 0.5, 1.0), (16, 1.0, 3.0)))
_INV_SQRT_TWO_PI = 1.0 / np.sqrt(_TWO_PI)


def _line_gl(h, sa, sb, x, w):
    """(T(h, sb/h) - T(h, sa/h), exp(-h^2/2) (Phi(sb) - Phi(sa)) / sqrt(2 pi)) by one Gauss-Legendre
    rule on the integrands (1/2pi) h exp(-(h^2+s^2)/2) / (h^2+s^2) and (1/2pi) exp(-(h^2+s^2)/2)."""
    r = 0.5 * (sb - sa)
    s2 = x[:, None] * r                                 # (nodes, pairs): long inner loops
    s2 += 0.5 * (sa + sb)
    s2 *= s2
    e = np.exp(-0.5 * s2)
    line = np.dot(w, e)
    s2 += h * h
    e /= s2
    pole = np.dot(w, e)
    eh = np.exp(-0.5 * h * h) * (r / _TWO_PI)
    return h * eh * pole, eh * line


def _line_integrals(h, sa, sb):
    """(T-part difference, I0) of segments at distance h >= 0 from the origin running from s = sa to
    sb >= sa along their line: T(h, sb/h) - T(h, sa/h) and exp(-h^2/2) (Phi(sb) - Phi(sa)) / sqrt(2 pi).
    Short segments (relative to h and to 1/|s|) by Gauss-Legendre, the others by Owen's T."""
    ell = sb - sa
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = ell / h                                   # inf or nan where h == 0: never a rule
        alpha = 0.5 * ell * np.maximum(np.abs(sa), np.abs(sb))
        (x, w, tau_max, alpha_max), *higher = _LINE_RULES
        tdiff, i0 = _line_gl(h, sa, sb, x, w)           # every pair; the others are redone below
    todo = ~((tau <= tau_max) & (alpha <= alpha_max))
    if not todo.any():
        return tdiff, i0
    for x, w, tau_max, alpha_max in higher:
        sel = todo & (tau <= tau_max) & (alpha <= alpha_max)
        idx = np.flatnonzero(sel)
        if len(idx):
            tdiff[idx], i0[idx] = _line_gl(h[idx], sa[idx], sb[idx], x, w)
            todo[idx] = False
    idx = np.flatnonzero(todo)
    if len(idx):
        hr, ar, br = h[idx], sa[idx], sb[idx]
        tdiff[idx] = _tdiff(hr, ar, br)
        i0[idx] = np.exp(-0.5 * hr * hr) * _INV_SQRT_TWO_PI * _dPhi(ar, br)
    return tdiff, i0


def cholesky_factors(covs):
    """(l00, l10, l11) of every 2 x 2 covariance: its Cholesky factor [[l00, 0], [l10, l11]]."""
    covs = np.asarray(covs, dtype=float).reshape(-1, 2, 2)
    l00 = np.sqrt(covs[:, 0, 0])
    l10 = covs[:, 1, 0] / l00
    l11 = np.sqrt(covs[:, 1, 1] - l10 * l10)
    return l00, l10, l11


def _whitened(segments, means, covs):
    """Segment ends A, B of every (segment, component) pair in that component's whitened frame."""
    l00, l10, l11 = cholesky_factors(covs)
    mx, my = means[:, 0], means[:, 1]
    i00, i11 = 1.0 / l00, 1.0 / l11
    ax = (segments[:, None, 0] - mx) * i00
    ay = (segments[:, None, 1] - my - l10 * ax) * i11
    bx = (segments[:, None, 2] - mx) * i00
    by = (segments[:, None, 3] - my - l10 * bx) * i11
    return ax, ay, bx, by


def _whitened_pairs(segments, means, l00, l10, l11):
    """Ends A, B of segments[i] in the whitened frame of component i (one component per segment)."""
    i00, i11 = 1.0 / l00, 1.0 / l11                 # as _whitened: the same numbers to the bit
    ax = (segments[:, 0] - means[:, 0]) * i00
    ay = (segments[:, 1] - means[:, 1] - l10 * ax) * i11
    bx = (segments[:, 2] - means[:, 0]) * i00
    by = (segments[:, 3] - means[:, 1] - l10 * bx) * i11
    return ax, ay, bx, by


BASIS = ("m", "z1x", "z1y", "p", "q", "r")
MOMENTS = ("m", "fx", "fy", "sxx", "sxy", "syy")


def _pair_basis(ax, ay, bx, by):
    """(6, P) boundary terms (BASIS) of pairs whose segments run from (ax, ay) to (bx, by) in their
    component's whitened frame (flat arrays): m (the segment's mass without its winding part),
    z1 = -oint z phi n ds (2), and the three independent parts p, q, r of oint z n^T phi ds;
    `_to_moments` maps them to original coordinates. Pairs farther than CUTOFF from the mean are zero."""
    dx, dy = bx - ax, by - ay
    ell = np.sqrt(dx * dx + dy * dy)
    with np.errstate(invalid="ignore", divide="ignore"):   # a zero-length segment: NaN, inactive below
        ux, uy = dx / ell, dy / ell
    sa = ax * ux + ay * uy
    sb = sa + ell
    c = ux * ay - uy * ax
    h = np.abs(c)
    a2 = ax * ax + ay * ay
    b2 = bx * bx + by * by
    rmin2 = np.where(sa > 0, a2, np.where(sb < 0, b2, h * h))
    act = rmin2 < CUTOFF * CUTOFF
    out = np.zeros((6, len(ax)))
    parts = (ax, ay, ux, uy, sa, sb, c, h, a2, b2)
    every = act.mean() > 0.5                         # then all pairs, the far ones zeroed after
    if not every:
        idx = np.flatnonzero(act)
        if not len(idx):
            return out
        ax, ay, ux, uy, sa, sb, c, h, a2, b2 = (v[idx] for v in parts)
    tdiff, i0 = _line_integrals(h, sa, sb)
    m = np.sign(c) * tdiff
    i1 = (np.exp(-0.5 * a2) - np.exp(-0.5 * b2)) * (1.0 / _TWO_PI)
    lx = (ax - sa * ux) * i0 + ux * i1               # oint z phi ds (foot point times I0 plus I1)
    ly = (ay - sa * uy) * i0 + uy * i1
    cols = (m, -uy * i0, ux * i0, -uy * lx, 0.5 * (ux * lx - uy * ly), ux * ly)
    if every:
        for j, v in enumerate(cols):
            out[j] = v
        out[:, ~act] = 0.0
    else:
        for j, v in enumerate(cols):
            out[j, idx] = v
    return out


CHUNK_PAIRS = 8192       # (segment, component) pairs per numpy pass: the temporaries stay in the CPU cache
_RULES = segment_kernel.Rules(_LINE_RULES)
NATIVE = True            # the C kernel where it compiles (tests switch it off to compare)


def _segment_rows(segments, means, covs):
    """(6, S, K) boundary terms (BASIS) of every (segment, component) pair: by the C kernel
    (segment_basis.c: the same operations as _pair_basis, Owen's T pairs left to _pair_basis), or by
    _pair_basis in chunks."""
    S, K = len(segments), len(means)
    f = segment_kernel.kernel() if NATIVE else None
    if f is not None:
        l00, l10, l11 = cholesky_factors(covs)
        rows, todo = segment_kernel.segment_rows(f, segments, means, np.stack([l00, l10, l11], 1), CUTOFF,
                                                 _RULES)
        if len(todo):
            s, k = np.divmod(todo, K)
            ax, ay, bx, by = _whitened_pairs(segments[s], means[k], l00[k], l10[k], l11[k])
            rows[:, todo] = _pair_basis(ax, ay, bx, by)
        return rows.reshape(6, S, K)
    rows = np.empty((6, S, K))
    step = max(1, CHUNK_PAIRS // max(K, 1))
    for a in range(0, S, step):
        ax, ay, bx, by = (v.ravel() for v in _whitened(segments[a:a + step], means, covs))
        rows[:, a:a + step] = _pair_basis(ax, ay, bx, by).reshape(6, -1, K)
    return rows


def _segment_basis(segments, means, covs):
    """(S, K, 6): _segment_rows with the basis terms last."""
    return np.moveaxis(_segment_rows(segments, means, covs), 0, -1)


def _segment_moments(segments, means, covs, coefficients):
    """(S, q) sum over components and basis terms of the basis (S, K, 6) times coefficients (K * 6, q)."""
    K = len(means)
    rows = _segment_rows(segments, means, covs)                        # (6, S, K)
    per_term = coefficients.reshape(K, 6, -1).transpose(1, 0, 2)       # (6, K, q)
    return np.matmul(rows, per_term).sum(0)


def _to_moments(means, covs):
    """(K, 6, 6): row b of component k maps basis term b to the moments (m, fx, fy, sxx, sxy, syy)
    of N(mu_k, Sigma_k) in original coordinates (z = L^-1 (x - mu), Sigma = L L^T)."""
    l00, l10, l11 = cholesky_factors(covs)
    mx, my = means[:, 0], means[:, 1]
    K = len(means)
    f = np.zeros((K, 6, 6))
    f[:, 0] = np.stack([np.ones(K), mx, my, l00 * l00 + mx * mx, l00 * l10 + mx * my,
                        l10 * l10 + l11 * l11 + my * my], axis=1)
    f[:, 1, 1:] = np.stack([l00, l10, 2 * mx * l00, mx * l10 + l00 * my, 2 * my * l10], axis=1)
    f[:, 2, 2:] = np.stack([l11, np.zeros(K), mx * l11, 2 * my * l11], axis=1)
    f[:, 3, 3:] = np.stack([l00 * l00, l00 * l10, l10 * l10], axis=1)
    f[:, 4, 4:] = np.stack([l00 * l11, 2 * l10 * l11], axis=1)
    f[:, 5, 5] = l11 * l11
    return f


def gaussian_segment_terms(segments, means, covs, angles=False):
    """Per-(segment, component) boundary terms of N(mu_k, Sigma_k) in ORIGINAL coordinates.

    Returns a dict of (S, K) arrays: m (mass, without the winding part), fx, fy (first moment),
    sxx, sxy, syy (second moment about the origin), and `angle` (winding angle / 2 pi) if asked."""
    means = np.asarray(means, dtype=float).reshape(-1, 2)
    terms = np.einsum("skb,kbo->sko", _segment_basis(segments, means, covs), _to_moments(means, covs))
    out = {name: terms[..., j] for j, name in enumerate(MOMENTS)}
    if angles:
        out["angle"] = _segment_angles(segments, means, covs)
    return out


def _segment_angles(segments, means, covs):
    """(S, K) angle / 2 pi that each segment subtends at each mean (whitened; signs as the cells')."""
    ax, ay, bx, by = _whitened(segments, np.asarray(means, dtype=float).reshape(-1, 2), covs)
    cross_ab = ax * by - ay * bx
    dot_ab = ax * bx + ay * by
    return np.where(cross_ab == 0.0, 0.0, np.arctan2(cross_ab, dot_ab)) / _TWO_PI


def _locate(region, means):
    """(clear of the boundary, inside) for the means; cached on the region (densities are fixed)."""
    cache = region.__dict__.setdefault("_mean_location", {})
    key = means.tobytes()
    hit = cache.get(key)
    if hit is None:
        clear = region.boundary_distance(means) > 1e-8 * region.diameter
        hit = (clear, region.contains(means) & clear)
        if len(cache) > 64:
            cache.clear()
        cache[key] = hit
    return hit


def winding(cells, means, covs):
    """(n, K) winding number of every cell about every mean: 1 inside, 0 outside, fractional on
    the boundary. Voronoi cells locate the mean by its nearest generator; anything ambiguous
    (on or near a cell boundary, other Cells) uses the segment angle sum."""
    n, K = cells.n, len(means)
    W = np.zeros((n, K))
    amb = np.ones(K, dtype=bool)
    gens = getattr(cells, "generators", None)
    region = cells.region
    if gens is not None and len(gens) and region is not None:
        gp = cells.points[gens]
        scale = region.diameter
        d2 = ((means[:, None, :] - gp[None]) ** 2).sum(-1)          # (K, g)
        if len(gens) > 1:
            two = np.partition(d2, 1, axis=1)[:, :2]
            gap = np.sqrt(two[:, 1]) - np.sqrt(two[:, 0])
        else:
            gap = np.full(K, np.inf)
        near = np.argmin(d2, axis=1)
        clear, inside = _locate(region, means)
        amb = ~clear | (inside & (gap <= 1e-8 * scale))
        ok = inside & ~amb
        W[gens[near[ok]], np.flatnonzero(ok)] = 1.0
    if amb.any():
        ks = np.flatnonzero(amb)
        angle = _segment_angles(cells.segments, means[ks], np.asarray(covs)[ks])
        wind = _scatter(cells, angle[..., None], len(ks))[..., 0]
        r = np.round(wind)
        W[:, ks] = np.where(np.abs(wind - r) < 1e-9, r, wind)
    return W


def gaussian_component_moments(cells, means, covs, second=True):
    """Per-cell, per-component moments of N(mu_k, Sigma_k) (each integrating to 1 over the plane).

    Returns mass (n, K), first (n, K, 2), and second (n, K, 2, 2) about the origin (or None)."""
    means = np.asarray(means, dtype=float).reshape(-1, 2)
    covs = np.asarray(covs, dtype=float).reshape(-1, 2, 2)
    K, n = len(means), cells.n
    if len(cells.segments) == 0 or K == 0:
        z = np.zeros((n, K))
        return z, np.zeros((n, K, 2)), (np.zeros((n, K, 2, 2)) if second else None)
    q = 6 if second else 3
    f = _to_moments(means, covs)[..., :q]                          # (K, 6, q)
    blocks = np.zeros((K, 6, K, q))                                 # component k's terms -> its own columns
    blocks[np.arange(K), :, np.arange(K), :] = f
    terms = _segment_moments(cells.segments, means, covs, blocks.reshape(K * 6, K * q))
    acc = _scatter(cells, terms.reshape(-1, K, q), K)
    W = winding(cells, means, covs)
    M = acc[..., 0] + W
    first = acc[..., 1:3] + W[..., None] * means[None]
    if not second:
        return M, first, None
    mm = covs + means[:, :, None] * means[:, None, :]
    sxy = acc[..., 4]
    sec = np.stack([np.stack([acc[..., 3], sxy], -1), np.stack([sxy, acc[..., 5]], -1)], -2) \
        + W[..., None, None] * mm[None]
    return M, first, sec


def gaussian_mixture_moments(cells, weights, means, covs) -> Moments:
    """Moments of sum_k w_k N(mu_k, Sigma_k): components are summed per segment before scattering."""
    means = np.asarray(means, dtype=float).reshape(-1, 2)
    covs = np.asarray(covs, dtype=float).reshape(-1, 2, 2)
    w = np.asarray(weights, dtype=float)
    n = cells.n
    if len(cells.segments) == 0 or len(w) == 0:
        return Moments.zeros(n)
    K = len(w)
    vals = _segment_moments(cells.segments, means, covs,
                            (w[:, None, None] * _to_moments(means, covs)).reshape(K * 6, 6))
    acc = _scatter(cells, vals)[:, 0, :]
    Ww = winding(cells, means, covs) * w[None]                     # (n, K)
    mm = covs + means[:, :, None] * means[:, None, :]
    M = acc[:, 0] + Ww.sum(1)
    first = acc[:, 1:3] + Ww @ means
    ws = np.tensordot(Ww, mm, axes=(1, 0))
    sec = np.stack([np.stack([acc[:, 3], acc[:, 4]], -1), np.stack([acc[:, 4], acc[:, 5]], -1)], -2) + ws
    return Moments(M, first, sec)
