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
  The angle terms of a cell add up to its winding number about the mean, an integer unless the
  mean lies on the boundary, so it is rounded: what is left is of the size of the cell's own mass,
  which keeps tail cells accurate. Differences of T far along a line use
  T(h, a) = Q(h)/2 + Q(ah)/2 - Q(h) Q(ah) - T(ah, 1/a); the relative error of a cell's mass
  is then about eps * exp(min(h, s)^2 / 2): below 1e-10 for cells within 5 sigma (whitened) of the
  mean along both the foot direction and the edge; ~1e-5 only at 7 sigma x 7 sigma, where the
  component's density is below 1e-21 of its peak.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr, owens_t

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
    """Sum per-segment values (S, ncomp, ...) into cells: + for left, - for right."""
    S = len(cells.segments)
    n = cells.n
    v = values.reshape(S, ncomp, -1)
    d = v.shape[2]
    inner = cells.right >= 0
    comp = np.arange(ncomp)
    idx = np.concatenate([(cells.left[:, None] * ncomp + comp).ravel(),
                          (cells.right[inner][:, None] * ncomp + comp).ravel()])
    out = np.empty((n * ncomp, d))
    vl = v.reshape(S * ncomp, d)
    vr = v[inner].reshape(-1, d)
    for j in range(d):
        out[:, j] = np.bincount(idx, np.concatenate([vl[:, j], -vr[:, j]]), minlength=n * ncomp)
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
    return np.where(pos, ndtr(-sa) - ndtr(-sb), ndtr(sb) - ndtr(sa))


def _tdiff(h, sa, sb):
    """T(h, sb/h) - T(h, sa/h) for h >= 0, sa <= sb, accurate relative to the triangle's mass."""
    far = ((sa > h) | (sb < -h))                       # both on one side, beyond the foot point
    pa = np.where(sb < 0, -sb, sa)                     # nearer |s|
    pb = np.where(sb < 0, -sa, sb)                     # farther |s|
    out = np.empty_like(h)
    if far.any():
        hf, af, bf = h[far], pa[far], pb[far]
        qh = ndtr(-hf)
        t = owens_t(np.concatenate([bf, af]), np.concatenate([hf / bf, hf / af]))
        k = len(hf)
        out[far] = ((0.5 - qh) * (ndtr(-bf) - ndtr(-af)) - t[:k] + t[k:])
    near = ~far
    if near.any():
        hn = h[near]
        ok = hn > 0
        hs = np.where(ok, hn, 1.0)
        t = owens_t(np.concatenate([hs, hs]), np.concatenate([sb[near] / hs, sa[near] / hs]))
        k = len(hn)
        out[near] = np.where(ok, t[:k] - t[k:], 0.0)
    return out


def gaussian_segment_terms(segments, means, chol_inv):
    """Whitened per-(segment, component) boundary terms.

    Returns angle/2pi (S, K), tmass (S, K) [the Owen's T part, subtract], z1 (S, K, 2),
    z2 (S, K, 2, 2) [without the delta_ij M part]."""
    X0 = segments[:, None, :2] - means[None]
    X1 = segments[:, None, 2:] - means[None]
    A = np.einsum("kij,skj->ski", chol_inv, X0)
    B = np.einsum("kij,skj->ski", chol_inv, X1)
    d = B - A
    ell = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
    u = d / ell[..., None]
    sa = A[..., 0] * u[..., 0] + A[..., 1] * u[..., 1]
    sb = sa + ell
    c = u[..., 0] * A[..., 1] - u[..., 1] * A[..., 0]
    h = np.abs(c)
    sign = -np.sign(c)
    cross_ab = A[..., 0] * B[..., 1] - A[..., 1] * B[..., 0]
    dot_ab = A[..., 0] * B[..., 0] + A[..., 1] * B[..., 1]
    # a segment through the mean spans a degenerate triangle: no angle, no mass
    angle = np.where(cross_ab == 0.0, 0.0, np.arctan2(cross_ab, dot_ab)) / _TWO_PI
    tm = sign * _tdiff(h.ravel(), sa.ravel(), sb.ravel()).reshape(h.shape)
    g = np.exp(-0.5 * h * h) / np.sqrt(_TWO_PI)
    I0 = g * _dPhi(sa, sb)
    I1 = (np.exp(-0.5 * (A[..., 0] ** 2 + A[..., 1] ** 2))
          - np.exp(-0.5 * (B[..., 0] ** 2 + B[..., 1] ** 2))) / _TWO_PI
    nrm = np.stack([u[..., 1], -u[..., 0]], axis=-1)
    F = A - sa[..., None] * u
    z1 = -nrm * I0[..., None]
    line = F * I0[..., None] + u * I1[..., None]           # oint z_j phi ds
    z2 = -nrm[..., :, None] * line[..., None, :]
    return angle, tm, z1, z2


def gaussian_component_moments(cells, means, covs, second=True):
    """Per-cell, per-component moments of N(mu_k, Sigma_k) (each integrating to 1 over the plane).

    Returns mass (n, K), first (n, K, 2), and second (n, K, 2, 2) about the origin (or None)."""
    means = np.asarray(means, dtype=float).reshape(-1, 2)
    covs = np.asarray(covs, dtype=float).reshape(-1, 2, 2)
    K = len(means)
    n = cells.n
    if len(cells.segments) == 0 or K == 0:
        z = np.zeros((n, K))
        return z, np.zeros((n, K, 2)), (np.zeros((n, K, 2, 2)) if second else None)
    L = np.linalg.cholesky(covs)
    Linv = np.linalg.inv(L)
    angle, tm, z1, z2 = gaussian_segment_terms(cells.segments, means, Linv)
    S = len(cells.segments)
    if second:
        packed = np.concatenate([angle[..., None], tm[..., None], z1, z2.reshape(S, K, 4)], axis=2)
    else:
        packed = np.concatenate([angle[..., None], tm[..., None], z1], axis=2)
    acc = _scatter(cells, packed, K)                      # (n, K, d)
    wind = acc[..., 0]
    r = np.round(wind)
    wind = np.where(np.abs(wind - r) < 1e-9, r, wind)
    M = wind - acc[..., 1]
    Z1 = acc[..., 2:4]
    first = means[None] * M[..., None] + np.einsum("kij,nkj->nki", L, Z1)
    if not second:
        return M, first, None
    Z2 = acc[..., 4:8].reshape(n, K, 2, 2) + M[..., None, None] * np.eye(2)
    Z2 = 0.5 * (Z2 + np.swapaxes(Z2, -1, -2))
    LZ1 = first - means[None] * M[..., None]
    sec = np.einsum("kia,nkab,kjb->nkij", L, Z2, L) \
        + means[None, :, :, None] * LZ1[..., None, :] + LZ1[..., :, None] * means[None, :, None, :] \
        + M[..., None, None] * (means[:, :, None] * means[:, None, :])[None]
    return M, first, sec
