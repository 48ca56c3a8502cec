"""One outer step: cells, masses, centroids and both coverage costs (SPEC section 2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.cells import Cells, voronoi_cells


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
