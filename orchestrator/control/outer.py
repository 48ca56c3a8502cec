"""The coverage figures of a set of positions p_i in the region Q under the density phi.

`outer_step`: the Euclidean outer step. Cells V_i = the Voronoi cells of the p_i clipped to Q, masses
M_i = ∫_{V_i} phi, centroids C_i, and two costs: H = 1/2 sum_i ∫_{V_i} |q - p_i|^2 phi (the cost at
the agents' positions) and H_centroid, the same with p_i replaced by C_i (the partition's energy).

`geodesic_cost`: H_geo = 1/2 sum_i ∫_{G_i} d_geo(q, p_i)^2 phi over the geodesic Voronoi cells G_i
(exact: geometry.geodesic_cells; the grid of geometry.geodesic for agents outside Q), comparable
between methods in non-convex regions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..density import constant_value
from ..geometry.cells import Cells, voronoi_cells
from ..geometry.geodesic import field_for, star_shaped_cells
from ..geometry.geodesic_cells import geodesic_cells


@dataclass
class OuterStep:
    cells: Cells
    mass: np.ndarray            # (n,)
    centroid: np.ndarray        # (n, 2); an agent with an empty (massless) cell gets its own position
    H: float                    # 1/2 sum_i int_{V_i} |q - p_i|^2 phi
    H_centroid: float           # the same with p_i -> C_i
    moments: object = None      # the Moments behind it


def costs(points, mom):
    """(H, H_centroid) from moments about the origin."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    trS = mom.second[:, 0, 0] + mom.second[:, 1, 1]
    H = 0.5 * float(np.sum(trS - 2.0 * np.einsum("ij,ij->i", p, mom.first)
                           + np.einsum("ij,ij->i", p, p) * mom.mass))
    c = mom.centroid
    ok = np.isfinite(c[:, 0])
    Hc = 0.5 * float(np.sum(trS[ok] - np.einsum("ij,ij->i", mom.first[ok], c[ok])))
    return H, Hc


def outer_step(points, region, density) -> OuterStep:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    cells = voronoi_cells(p, region)
    mom = density.moments(cells)
    H, Hc = costs(p, mom)
    c = mom.centroid
    c = np.where(np.isfinite(c), c, p)
    return OuterStep(cells, mom.mass, c, H, Hc, mom)


def geodesic_cost(points, region, density, resolution=0.05):
    """1/2 sum_i ∫_{G_i} d_geo(q, p_i)^2 phi over the geodesic cells of `points` (any method's): the
    exact Euclidean H when every clipped cell is star-shaped from its agent, else that of the exact
    geodesic cells; with an agent outside Q the Euclidean figures corrected on the geodesic grid of
    side `resolution`."""
    pts = np.asarray(points, float)[:, :2]
    st = outer_step(pts, region, density)
    inside = bool(region.contains(pts).all())
    if inside and star_shaped_cells(pts, st.cells.geometries(), region.polygon):
        return float(st.H)
    f = field_for(region, resolution)
    if inside:
        return geodesic_cells(f, pts, density, constant_value(density),
                              region_total=float(np.sum(st.mass))).H
    _, _, H, _ = f.evaluate(pts, np.asarray(density(f.nodes), float), exact=st)
    return H
