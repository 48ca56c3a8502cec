"""The pieces of circles and lines where a set of inequalities holds, and circular arcs clipped to a
region: the shared machinery of the cells with arcs (geometry.apollonius, geometry.limited).

A condition on a circle c + rho (cos th, sin th) has the form A + B cos th + C sin th >= 0 (a
difference of squared distances, each scaled, is linear in (cos th, sin th) there), so it holds on
one arc; on a line M + t d it is a quadratic a t^2 + b t + c >= 0. The feasible set of many
conditions is found exactly: every condition's end points split the curve, and each piece between
consecutive end points is kept when every condition holds at its midpoint (no condition changes
sign inside a piece).
"""

from __future__ import annotations

import numpy as np

__all__ = ["arc_intervals", "line_intervals", "clip_arcs"]

_TWO_PI = 2.0 * np.pi
_CHUNK = 2_000_000          # (curve, piece, condition) triples per pass


def _chunks(K, J):
    step = max(1, _CHUNK // max(1, 4 * J * J))
    return range(0, K, step), step


def arc_intervals(A, B, C, tol=1e-12):
    """Feasible arcs of K circles under J conditions A + B cos th + C sin th >= 0, (K, J) arrays
    (NaN: no condition). Returns (curve index, start angle in [0, 2 pi), sweep > 0) of every piece;
    a circle where every condition holds everywhere gives one piece of sweep 2 pi."""
    A, B, C = (np.asarray(v, dtype=float) for v in (A, B, C))
    K, J = A.shape
    out_i, out_a, out_s = [], [], []
    chunks, step = _chunks(K, J)
    for k0 in chunks:
        a, b, c = A[k0:k0 + step], B[k0:k0 + step], C[k0:k0 + step]
        free = np.isnan(a)
        a, b, c = np.where(free, 1.0, a), np.where(free, 0.0, b), np.where(free, 0.0, c)
        R = np.hypot(b, c)
        none = a < -R
        ok = ~none.any(axis=1)
        if not ok.any():
            continue
        idx = np.flatnonzero(ok) + k0
        a, b, c, R = a[ok], b[ok], c[ok], R[ok]
        partial = np.abs(a) < R
        with np.errstate(invalid="ignore", divide="ignore"):
            alpha = np.arccos(np.clip(-a / R, -1.0, 1.0))
        phi = np.arctan2(c, b)
        bp = np.concatenate([phi - alpha, phi + alpha], axis=1) % _TWO_PI
        bp[~np.concatenate([partial, partial], axis=1)] = np.nan
        bp.sort(axis=1)                                             # NaN last
        count = (~np.isnan(bp)).sum(axis=1)
        full = count == 0
        if full.any():
            out_i.append(idx[full])
            out_a.append(np.zeros(full.sum()))
            out_s.append(np.full(full.sum(), _TWO_PI))
        some = ~full
        if not some.any():
            continue
        bp, count, idx2 = bp[some], count[some], idx[some]
        a, b, c, R = a[some], b[some], c[some], R[some]
        P = bp.shape[1]
        rows = np.arange(len(bp))
        nxt = np.where(np.arange(P)[None] + 1 < count[:, None], np.roll(bp, -1, axis=1),
                       bp[rows, 0][:, None] + _TWO_PI)
        valid = np.arange(P)[None] < count[:, None]
        start = np.where(valid, bp, 0.0)
        sweep = np.where(valid, nxt - bp, 0.0)
        mid = start + 0.5 * sweep
        val = a[:, None, :] + b[:, None, :] * np.cos(mid)[..., None] + c[:, None, :] * np.sin(mid)[..., None]
        scale = (np.abs(a) + R)[:, None, :]
        keep = valid & (sweep > 1e-14) & np.all(val >= -tol * scale, axis=2)
        r, q = np.nonzero(keep)
        out_i.append(idx2[r])
        out_a.append(start[r, q])
        out_s.append(sweep[r, q])
    if not out_i:
        return np.zeros(0, dtype=int), np.zeros(0), np.zeros(0)
    return np.concatenate(out_i), np.concatenate(out_a), np.concatenate(out_s)


def _roots(a, b, c):
    """Real roots (two columns, NaN where none) of a t^2 + b t + c, stable; linear where a == 0."""
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = b * b - 4 * a * c
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        qq = -0.5 * (b + np.copysign(sq, b))
        r1 = np.where(a != 0, qq / a, -c / b)
        r2 = np.where(a != 0, c / qq, np.nan)
    return r1, r2


def line_intervals(a, b, c, t_lo, t_hi, tol=1e-12):
    """Feasible pieces of K line segments t in [t_lo, t_hi] under J conditions a t^2 + b t + c >= 0
    ((K, J) arrays, NaN: no condition). Returns (curve index, t0, t1) of every piece."""
    a, b, c = (np.asarray(v, dtype=float) for v in (a, b, c))
    t_lo, t_hi = np.asarray(t_lo, float), np.asarray(t_hi, float)
    K, J = a.shape
    out_i, out_0, out_1 = [], [], []
    chunks, step = _chunks(K, J)
    for k0 in chunks:
        aa, bb, cc = a[k0:k0 + step], b[k0:k0 + step], c[k0:k0 + step]
        lo, hi = t_lo[k0:k0 + step], t_hi[k0:k0 + step]
        free = np.isnan(aa)
        aa, bb, cc = np.where(free, 0.0, aa), np.where(free, 0.0, bb), np.where(free, 1.0, cc)
        r1, r2 = _roots(aa, bb, cc)
        bp = np.concatenate([r1, r2], axis=1)
        inside = (bp > lo[:, None]) & (bp < hi[:, None])
        bp = np.where(inside, bp, np.nan)
        bp = np.concatenate([lo[:, None], bp, hi[:, None]], axis=1)
        bp.sort(axis=1)
        count = (~np.isnan(bp)).sum(axis=1)
        P = bp.shape[1] - 1
        t0, t1 = bp[:, :-1], bp[:, 1:]
        valid = np.arange(P)[None] < (count - 1)[:, None]
        t0, t1 = np.where(valid, t0, 0.0), np.where(valid, t1, 0.0)
        mid = 0.5 * (t0 + t1)
        val = aa[:, None, :] * mid[..., None] ** 2 + bb[:, None, :] * mid[..., None] + cc[:, None, :]
        scale = np.abs(aa[:, None, :]) * mid[..., None] ** 2 + np.abs(bb[:, None, :] * mid[..., None]) \
            + np.abs(cc[:, None, :])
        keep = valid & (t1 - t0 > 0) & np.all(val >= -tol * scale, axis=2)
        r, q = np.nonzero(keep)
        out_i.append(r + k0)
        out_0.append(t0[r, q])
        out_1.append(t1[r, q])
    if not out_i:
        return np.zeros(0, dtype=int), np.zeros(0), np.zeros(0)
    return np.concatenate(out_i), np.concatenate(out_0), np.concatenate(out_1)


def clip_arcs(region, centre, scale, Q, s, cx, cy, rho, start, sweep):
    """Arcs of circles (cx, cy, rho), from angle `start` over `sweep` > 0 (local frame: region
    boundary Q + u s, u in [0, 1], shifted by -centre), split where they cross the region's boundary;
    the pieces whose midpoint lies strictly inside the region are kept.

    Returns (arc index, start, sweep) of the kept pieces and the boundary crossings (segment index,
    u) of all arcs, where the boundary must be split too."""
    A, B = len(cx), len(Q)
    if A == 0:
        z = np.zeros(0)
        return np.zeros(0, dtype=int), z, z, np.zeros(0, dtype=int), z
    wx = Q[None, :, 0] - cx[:, None]
    wy = Q[None, :, 1] - cy[:, None]
    ss = (s[:, 0] ** 2 + s[:, 1] ** 2)[None, :]
    bq = 2 * (s[None, :, 0] * wx + s[None, :, 1] * wy)
    cq = wx * wx + wy * wy - rho[:, None] ** 2
    r1, r2 = _roots(np.broadcast_to(ss, bq.shape), bq, cq)
    us = np.stack([r1, r2], axis=-1)                                 # (A, B, 2)
    lo_, hi_ = -1e-12, 1 + 1e-12
    hit = (us >= lo_) & (us <= hi_)
    ai, bi, which = np.nonzero(hit)
    u = np.clip(us[ai, bi, which], 0.0, 1.0)
    px = Q[bi, 0] + u * s[bi, 0] - cx[ai]
    py = Q[bi, 1] + u * s[bi, 1] - cy[ai]
    psi = (np.arctan2(py, px) - start[ai]) % _TWO_PI
    on = psi < sweep[ai]
    full = sweep[ai] >= _TWO_PI
    on |= full
    hb, hu = bi[on], u[on]
    ai, psi = ai[on], psi[on]
    # split every arc at its crossings
    ids = np.concatenate([np.arange(A), np.arange(A), ai])
    par = np.concatenate([np.zeros(A), sweep, psi])
    order = np.lexsort((par, ids))
    ids, par = ids[order], par[order]
    same = ids[:-1] == ids[1:]
    pid, p0, p1 = ids[:-1][same], par[:-1][same], par[1:][same]
    # a full circle split at crossings: the piece from the last crossing wraps onto the first
    keep = (p1 - p0) * rho[pid] > 1e-12 * scale
    pid, p0, p1 = pid[keep], p0[keep], p1[keep]
    wrap = sweep[pid] >= _TWO_PI
    if wrap.any():
        crossed = np.bincount(ai, minlength=A) > 0
        merge = wrap & crossed[pid]
        if merge.any():
            # pieces [0, first] and [last, 2 pi] of a crossed full circle are one arc
            first = merge & (p0 == 0.0)
            last = merge & (p1 >= _TWO_PI)
            fi, li = np.flatnonzero(first), np.flatnonzero(last)
            fmap = dict(zip(pid[fi].tolist(), fi.tolist()))
            drop = np.zeros(len(pid), bool)
            for j in li:
                f = fmap.get(int(pid[j]))
                if f is not None:
                    p1[j] = p1[j] + p1[f]               # from the last crossing round to the first
                    drop[f] = True
            pid, p0, p1 = pid[~drop], p0[~drop], p1[~drop]
    st = start[pid] + p0
    sw = p1 - p0
    mid = st + 0.5 * sw
    mx = cx[pid] + rho[pid] * np.cos(mid) + centre[0]
    my = cy[pid] + rho[pid] * np.sin(mid) + centre[1]
    inside = region.contains_strict(np.column_stack([mx, my]))
    return pid[inside], st[inside] % _TWO_PI, sw[inside], hb, hu


def arcs_array(cx, cy, rho, start, sweep, centre):
    """(A, 8) [x0, y0, x1, y1, cx, cy, radius, sweep] in world coordinates."""
    end = start + sweep
    x0 = cx + rho * np.cos(start)
    y0 = cy + rho * np.sin(start)
    x1 = cx + rho * np.cos(end)
    y1 = cy + rho * np.sin(end)
    full = sweep >= _TWO_PI
    x1, y1 = np.where(full, x0, x1), np.where(full, y0, y1)
    return np.column_stack([x0 + centre[0], y0 + centre[1], x1 + centre[0], y1 + centre[1],
                            cx + centre[0], cy + centre[1], rho, sweep]).reshape(-1, 8)
