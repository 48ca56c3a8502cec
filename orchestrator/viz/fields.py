"""Fields over the region on a raster, for pictures only (the run's own numbers are exact)."""

import numpy as np
import shapely
from scipy.spatial import cKDTree


def raster(polygon, res=200):
    """Cell-centred grid over the polygon's bounding box: X, Y (res_y, res_x), inside mask, cell area."""
    x0, y0, x1, y1 = polygon.bounds
    w, h = x1 - x0, y1 - y0
    nx = res if w >= h else max(2, int(round(res * w / h)))
    ny = res if h >= w else max(2, int(round(res * h / w)))
    dx, dy = w / nx, h / ny
    X, Y = np.meshgrid(x0 + dx * (np.arange(nx) + 0.5), y0 + dy * (np.arange(ny) + 0.5))
    inside = shapely.contains_xy(polygon, X, Y) | shapely.intersects_xy(polygon.boundary, X, Y)
    return X, Y, inside, dx * dy


def density_field(density, polygon, res=200):
    """phi on the raster, NaN outside the region."""
    X, Y, inside, _ = raster(polygon, res)
    Z = np.full(X.shape, np.nan)
    Z[inside] = np.asarray(density(np.column_stack([X[inside], Y[inside]])), float)
    return X, Y, Z


def cost_field(points, density, polygon, res=200):
    """The integrand of H, ||q - p_i(q)||^2 phi(q) with p_i(q) the nearest agent; NaN outside.
    Returns X, Y, Z and the raster estimate of H (1/2 the integral of Z)."""
    X, Y, inside, area = raster(polygon, res)
    pts = np.asarray(points, float)
    pts = pts[np.isfinite(pts).all(axis=1)]
    q = np.column_stack([X[inside], Y[inside]])
    d, _ = cKDTree(pts).query(q)
    Z = np.full(X.shape, np.nan)
    Z[inside] = d**2 * np.asarray(density(q), float)
    return X, Y, Z, 0.5 * np.nansum(Z) * area


def time_outside(t, outside_distance):
    """Seconds each agent spent outside the region: sum of step lengths where its distance > 0."""
    t = np.asarray(t, float)
    d = np.asarray(outside_distance, float)
    if len(t) < 2:
        return np.zeros(d.shape[1] if d.ndim == 2 else 0)
    dt = np.diff(t)
    return ((np.nan_to_num(d[:-1]) > 0) * dt[:, None]).sum(axis=0)


def outside_distance(positions, polygon):
    """(K, n) distance of every sampled position to the region (0 inside); for runs without it."""
    K, n, _ = positions.shape
    flat = positions.reshape(-1, 2)
    ok = np.isfinite(flat).all(axis=1)
    out = np.zeros(len(flat))
    if ok.any():
        out[ok] = shapely.distance(polygon, shapely.points(flat[ok]))
    return out.reshape(K, n)
