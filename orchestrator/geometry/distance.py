"""Distance to a region's boundary: the boundary as segments, the exact distance from points to them,
and the integrals of that distance over cells.

D(q) = min over the boundary segments (exterior and holes) of the Euclidean distance from q to the
segment: exact, vectorised in numpy. Region.boundary_distance and Region.distance_outside, the
non-convex heuristic's D moments and the excursion figures all use `segment_distance`.

Moments of D over cells (`boundary_distance_moments`): D is piecewise smooth (exactly linear where one
boundary edge is nearest, a distance-to-a-point cone near reflex corners, and continuous but kinked
across the medial axis). The cells are triangulated and each triangle is integrated with the adaptive
7-point rule of `quadrature.adaptive_triangle_moments`: a triangle is accepted when the rule and the
sum over its four children agree to `tol` relative to its area times the region's diameter, or at
`max_level`. Triangles on the medial axis are the only ones that refine deeply; their error falls as
(size)^2, i.e. 4x per level (tests/test_nonconvex_moments.py). Measured on 15 random cells of the
notch against level 9: max_level 3 / 4 / 5 give a centroid error of 7e-5 / 1e-5 / 8e-7 (region units)
in 9 / 17 / 33 ms. (`quadrature.integrate`, the fan-triangle rule with uniform refinement, stalls
near 6e-5 at 120 ms on the same cells, because its fan triangles straddle the kinks at every level.)
"""

from __future__ import annotations

import numpy as np

from .quadrature import adaptive_triangle_moments, triangulate_cells

__all__ = ["boundary_segments", "segment_distance", "boundary_distance_moments"]

_CHUNK = 1 << 19            # points x segments per temporary array (4 MB of float64)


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


def boundary_distance_moments(geoms, region, tol=1e-10, max_level=4):
    """∫_{V_i} D and ∫_{V_i} D q for every cell V_i (shapely (Multi)Polygons; empty ones give 0):
    mass (n,), first (n, 2). D is the distance to the region's boundary (`segment_distance`)."""
    tris, owner = triangulate_cells(geoms)
    segments = region.segments
    return adaptive_triangle_moments(tris, owner, len(geoms), lambda q: segment_distance(q, segments),
                                     scale=region.diameter, tol=tol, max_level=max_level)
