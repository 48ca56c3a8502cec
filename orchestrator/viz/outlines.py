"""Cell outlines for pictures (the viewer, the MCAP export): the boundaries between the cells of a
run's partition, as polylines.

An outline function takes the generators (n, 2) and the alive mask (n,) and returns a list of
polylines, each an (P, 2) array, the cell boundaries inside the region (the region's own outline is
drawn separately). A partition with curved boundaries returns them as polylines fine enough to draw.
`outlines_for(resolved_scenario, region)` picks the function of a run's partition.
"""

import numpy as np

from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.geodesic import field_for
from hetcov.geometry.geodesic_cells import geodesic_cells
from .fields import raster


def euclidean_outlines(region):
    """The exact ridges between the clipped Voronoi cells of the live generators."""

    def outlines(points, alive):
        pts = np.asarray(points, float)[np.asarray(alive, bool)]
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) < 2:
            return []
        cells = voronoi_cells(pts, region)
        inner = cells.segments[cells.right >= 0]
        return list(inner.reshape(-1, 2, 2))

    return outlines


def label_boundaries(labels, x0, y0, dx, dy):
    """Segments between raster cells of different labels (-1: outside, no boundary drawn there),
    merged along straight runs: (S, 2, 2) polylines. `labels` is (ny, nx), cell (j, i) spans
    [x0 + i dx, x0 + (i + 1) dx] x [y0 + j dy, ...]."""
    lab = np.asarray(labels)
    out = []
    # vertical boundaries: between columns i and i + 1, at x = x0 + (i + 1) dx
    diff = (lab[:, :-1] != lab[:, 1:]) & (lab[:, :-1] >= 0) & (lab[:, 1:] >= 0)
    for i in range(diff.shape[1]):
        for j0, j1 in _runs(diff[:, i]):
            x = x0 + (i + 1) * dx
            out.append(np.array([[x, y0 + j0 * dy], [x, y0 + j1 * dy]]))
    diff = (lab[:-1, :] != lab[1:, :]) & (lab[:-1, :] >= 0) & (lab[1:, :] >= 0)
    for j in range(diff.shape[0]):
        for i0, i1 in _runs(diff[j, :]):
            y = y0 + (j + 1) * dy
            out.append(np.array([[x0 + i0 * dx, y], [x0 + i1 * dx, y]]))
    return out


def _runs(mask):
    """(start, end) of every run of True in a 1-D mask, end exclusive."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return zip(edges[::2], edges[1::2])


def geodesic_outlines(region, resolution):
    """Boundaries of the geodesic Voronoi cells, each raster cell (of side about `resolution`) given
    to the agent with the shortest path inside the region to its centre."""
    field = field_for(region, resolution)
    polygon = region.polygon
    x0, y0, x1, y1 = polygon.bounds
    res = max(8, int(round(max(x1 - x0, y1 - y0) / resolution)))
    X, Y, inside, _ = raster(polygon, res)
    nodes = np.column_stack([X[inside], Y[inside]])
    dx, dy = (x1 - x0) / X.shape[1], (y1 - y0) / X.shape[0]

    def outlines(points, alive):
        pts = np.asarray(points, float)[np.asarray(alive, bool)]
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) < 2:
            return []
        dist = np.stack([field.distances(p, nodes)[0] for p in pts])
        labels = np.full(X.shape, -1)
        labels[inside] = np.argmin(dist, axis=0)
        return label_boundaries(labels, x0, y0, dx, dy)

    return outlines


def exact_geodesic_outlines(region, resolution, spacing=0.05):
    """The exact boundaries of the geodesic Voronoi cells (segments and hyperbola arcs, sampled at
    about `spacing`); the raster of `geodesic_outlines` while a live agent is outside the region."""
    field = field_for(region, resolution)
    fallback = geodesic_outlines(region, resolution)

    def outlines(points, alive):
        pts = np.asarray(points, float)[np.asarray(alive, bool)]
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) < 2:
            return []
        if not region.contains(pts).all():
            return fallback(points, alive)
        return geodesic_cells(field, pts, None, 1.0).boundaries(spacing)

    return outlines


def outlines_for(resolved, region):
    """The outline function of a run's partition (its resolved scenario as a dict)."""
    nonconvex = resolved.get("nonconvex") or {}
    if nonconvex.get("partition") == "geodesic":
        resolution = float(nonconvex.get("resolution") or 0.1)
        if nonconvex.get("cells", "exact") == "exact":
            return exact_geodesic_outlines(region, resolution)
        return geodesic_outlines(region, resolution)
    return euclidean_outlines(region)
