"""GeodesicField.segments_inside decides what shapely's `covers` decides, for clear cases by
orientation tests and for segments that touch the boundary (through vertices, along edges) by shapely."""

import numpy as np
import pytest
import shapely

from hetcov.geometry.geodesic import field_for
from hetcov.geometry.region import Region


def _covers(field, a, bs):
    geoms = [shapely.LineString([a, b]) if np.any(a != b) else shapely.Point(a) for b in bs]
    return np.array([field.poly.covers(g) for g in geoms])


@pytest.mark.parametrize("preset", ["notch", "L-obstacle", "square"])
def test_segments_inside_is_shapely_covers(preset):
    region = Region.from_preset(preset)
    field = field_for(region, 0.1)
    xmin, ymin, xmax, ymax = region.bounds
    rng = np.random.default_rng(7)
    verts = region.segments[:, :2]
    starts = np.concatenate([rng.uniform([xmin, ymin], [xmax, ymax], (30, 2)), verts[:6]])
    for a in starts:
        ends = np.concatenate([
            rng.uniform([xmin - 0.2, ymin - 0.2], [xmax + 0.2, ymax + 0.2], (60, 2)),
            verts,                                                  # to every vertex (touching)
            a + 2.0 * (verts - a),                                  # through every vertex and beyond
            region.segments[:, 2:],                                 # along and onto edges
            0.5 * (region.segments[:, :2] + region.segments[:, 2:]),  # to edge midpoints
            a[None],                                                # zero length
        ])
        assert np.array_equal(field.segments_inside(a, ends), _covers(field, a, ends)), a
