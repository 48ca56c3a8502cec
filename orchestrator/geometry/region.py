"""The region Q: a shapely polygon (possibly non-convex, with holes) and exact distances to it."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from .distance import boundary_segments, segment_distance

# The thesis code's regions, with its corners 1/3 and 2/3 of the side exactly (`1/3*xrange`).
THIRD, TWO_THIRDS = 10 / 3, 20 / 3
_NOTCH = [(0, 0), (10, 0), (10, 10), (TWO_THIRDS, 10), (TWO_THIRDS, 5), (THIRD, 5), (THIRD, 10), (0, 10)]
PRESETS = ("square", "notch", "L-obstacle")


def _preset_polygon(name):
    square = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    if name == "square":
        return square
    if name == "notch":
        return Polygon(_NOTCH)
    if name == "L-obstacle":
        cut = shapely.union(shapely.box(0, THIRD, THIRD, 5), shapely.box(0, 5, 2.5, 10))
        return shapely.difference(square, cut)
    raise ValueError(f"unknown region preset {name!r}; expected one of {', '.join(PRESETS)}")


def _ring(coords, what):
    try:
        arr = np.asarray(coords, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected a list of [x, y] vertices") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{what}: expected a list of [x, y] vertices")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: vertices must be finite numbers")
    if len(arr) > 1 and np.array_equal(arr[0], arr[-1]):
        arr = arr[:-1]
    if len(np.unique(arr, axis=0)) < 3:
        raise ValueError(f"{what}: needs at least 3 distinct vertices, got {len(np.unique(arr, axis=0))}")
    return arr


class Region:
    """A polygonal region Q (shapely Polygon, valid, exterior CCW, holes CW)."""

    def __init__(self, polygon, name=None):
        polygon = shapely.orient_polygons(polygon, exterior_cw=False)
        self.polygon = polygon
        self.name = name
        shapely.prepare(self.polygon)
        self.segments = boundary_segments(polygon)      # (B, 4), interior on the left
        self.bounds = tuple(float(v) for v in polygon.bounds)
        xmin, ymin, xmax, ymax = self.bounds
        self.diameter = float(np.hypot(xmax - xmin, ymax - ymin))
        self.area = float(polygon.area)
        self.boundary = polygon.boundary
        self.is_convex = len(polygon.interiors) == 0 and \
            polygon.convex_hull.area - polygon.area <= 1e-12 * polygon.area
        if self.is_convex:
            a = self.segments[:, :2]
            d = self.segments[:, 2:] - a
            nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.hypot(d[:, 0], d[:, 1])[:, None]
            self._halfplanes = (nrm, np.einsum("ij,ij->i", nrm, a))   # inside: n.x >= c

    # ---- construction ---------------------------------------------------------------------
    @classmethod
    def from_preset(cls, name):
        return cls(_preset_polygon(name), name=name)

    @classmethod
    def from_vertices(cls, exterior, holes=()):
        shell = _ring(exterior, "exterior")
        rings = [_ring(h, f"holes[{i}]") for i, h in enumerate(holes or ())]
        poly = Polygon(shell, rings)
        if not poly.is_valid:
            reason = shapely.is_valid_reason(poly)
            raise ValueError(f"invalid polygon: {reason.replace('[', ' at (').replace(']', ')')}")
        if poly.area <= 1e-12 * max(1.0, poly.length) ** 2:
            raise ValueError("invalid polygon: zero area")
        return cls(poly)

    def __repr__(self):
        return f"Region({self.name or 'polygon'}, bounds={self.bounds})"

    # ---- queries --------------------------------------------------------------------------
    def contains(self, points):
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if self.is_convex:
            nrm, c = self._halfplanes
            tol = 1e-12 * self.diameter
            return np.all(p @ nrm.T >= c - tol, axis=1)
        return shapely.intersects_xy(self.polygon, p[:, 0], p[:, 1])

    def contains_strict(self, points):
        """Interior only (boundary excluded)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return shapely.contains_xy(self.polygon, p[:, 0], p[:, 1])

    def distance_outside(self, points):
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.zeros(len(p))
        outside = ~self.contains(p)
        if outside.any():
            out[outside] = segment_distance(p[outside], self.segments)
        return out

    def boundary_distance(self, points):
        """D(q): exact Euclidean distance to the boundary of Q (exterior and holes)."""
        return segment_distance(points, self.segments)
