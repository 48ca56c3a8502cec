"""Non-convex outer steps, 15 agents on the `notch` and `L-obstacle` presets: the thesis heuristic
(Euclidean cells clipped to Q, centroids under phi + d exp(-c t) D) and the geodesic controller.

Poses: the Chapter 5 start (15 agents in the unit square at the origin) moved for STEPS outer steps
towards the method's own setpoints (p <- p + 0.3 (setpoint - p)), so cells range from the thin
strips of the start to the spread-out end; `median_ms` is the mean per step over that sequence.
Errors, against independent references:
- heuristic: max over agents and steps of |setpoint - setpoint_ref| / region diameter, setpoint_ref
  from the D moments integrated piece by piece over each cell's own convex pieces
  (`direct_distance_moments`, no shared region parts); the thin-strip cell of the start against its
  closed form (relative error of ∫ D).
- geodesic: the exact cells (segments and hyperbola arcs): max over agents and steps of
  |M_i - M_i,ref| / |Q|, M_ref from the independent grid method at resolution 0.025 (exact distances,
  squares clipped to Q); `reference_error` is that grid's own difference to resolution 0.05, the
  scale of the reference's error (O(h^2): the 0.025 grid is about a third of it off). The difference
  is the reference's error, not the exact cells': their total mass equals |Q| phi to 1e-15.
- geodesic under a 16-Gaussian mixture (`L-obstacle`, MIXTURE_STEPS steps, no floor), exact cells
  (radial integrals in closed form) and the grid (`nonconvex.cells: grid`, resolution 0.1): max over
  agents and steps of |M_i - M_i,ref| / ∫_Q phi, M_ref the exact cells integrated by Gauss-Legendre
  in rho (200 nodes) and theta (40 nodes) instead.
"""

import numpy as np
import shapely

from hetcov.bench.common import median_ms, row
from hetcov.bench.runner import table
from hetcov.control.geodesic import GeodesicController
from hetcov.control.heuristic import HeuristicController, thesis_code_strength
from hetcov.control.outer import outer_step
from hetcov.density import GaussianMixture, Uniform
from hetcov.geometry.geodesic_cells import geodesic_cells
from hetcov.geometry.distance import boundary_distance_moments, direct_distance_moments
from hetcov.geometry.geodesic import field_for
from hetcov.geometry.region import Region

PRESETS = ("notch", "L-obstacle")
STEPS = 60
FLOORS_MS = {"heuristic": 3.0, "geodesic": 5.0}
START = np.array([[0.1, 0], [0.2, 0], [0.3, 0], [0, 0.1], [0.1, 0.1], [0.2, 0.1], [0.3, 0.1], [0, 0.2],
                  [0.1, 0.2], [0.2, 0.2], [0.3, 0.2], [0, 0.3], [0.1, 0.3], [0.2, 0.3], [0.3, 0.3]])


MIXTURE_STEPS = 20


def mixture16(region):
    """16 Gaussians (standard deviations 0.4 to 1.5) spread over the region's box, normalised."""
    rng = np.random.default_rng(16)
    x0, y0, x1, y1 = region.polygon.bounds
    means = np.column_stack([rng.uniform(x0, x1, 16), rng.uniform(y0, y1, 16)])
    return GaussianMixture(rng.uniform(0.3, 1.0, 16), means, sigma=rng.uniform(0.4, 1.5, 16)).normalised(region)


def _controller(method, region, density, cells="exact"):
    if method == "heuristic":
        return HeuristicController(region, density, d=thesis_code_strength(2.0, region, density))
    return GeodesicController(region, density, cells=cells)


def trajectory(method, region, density, steps=STEPS, cells="exact"):
    """Poses (steps, 15, 3) along the method's own setpoints, and the decisions."""
    ctrl = _controller(method, region, density, cells)
    p = np.zeros((len(START), 3))
    p[:, :2] = START
    poses, decisions = [], []
    for k in range(steps):
        poses.append(p.copy())
        dec = ctrl.step(0.05 * k, p, None)
        decisions.append(dec)
        p = p.copy()
        p[:, :2] += 0.3 * (dec.setpoints - p[:, :2])
        ctrl.observe(0.05 * (k + 1), 0.05, p, None)
    return poses, decisions


def _replay(method, region, density, poses, cells="exact"):
    def go():
        ctrl = _controller(method, region, density, cells)
        for k, p in enumerate(poses):
            ctrl.step(0.05 * k, p, None)
    return go


def heuristic_error(region, density, poses, decisions):
    """max |setpoint - setpoint_ref| / diameter with the D moments of `direct_distance_moments`."""
    ctrl = _controller("heuristic", region, density)
    worst = 0.0
    for k, (p, dec) in enumerate(zip(poses, decisions)):
        cells = dec.cells
        mass = np.asarray(dec.masses, float)
        w = ctrl.weight(0.05 * k)
        md, fd = direct_distance_moments(cells.geometries(), region)
        geoms = cells.geometries()
        cent = shapely.get_coordinates(shapely.centroid(np.array(geoms, dtype=object)))
        first = np.where(mass[:, None] > 0, cent * mass[:, None], 0.0)
        m_h = mass + w * md
        ok = m_h > 1e-300
        ref = np.where(ok[:, None], (first + w * fd) / np.where(ok, m_h, 1.0)[:, None], p[:, :2])
        worst = max(worst, float(np.max(np.abs(dec.setpoints[ok] - ref[ok]))) / region.diameter)
    return worst


def strip_error(region):
    """The start's thin strip [0.25, 10] x [0.15, 0.25] on the notch: ∫ D against its closed form."""
    m, _ = boundary_distance_moments([shapely.box(0.25, 0.15, 10, 0.25)], region)
    exact = 9.75 * (0.25 ** 2 - 0.15 ** 2) / 2 - (0.25 ** 3 - 0.15 ** 3) / 6
    return abs(m[0] - exact) / exact


def geodesic_error(region, density, poses, decisions, resolution=0.025):
    """(max |M - M_ref| / |Q| against the grid at `resolution`, max |M_ref - M_coarse| / |Q| against
    the grid at twice it)."""
    fine, coarse = field_for(region, resolution), field_for(region, 2 * resolution)
    phi_f, phi_c = np.asarray(density(fine.nodes), float), np.asarray(density(coarse.nodes), float)
    worst, ref = 0.0, 0.0
    for p, dec in zip(poses, decisions):
        st = outer_step(p[:, :2], region, density)
        _, mass, _, _ = fine.evaluate(p[:, :2], phi_f, exact=st)
        _, mass_c, _, _ = coarse.evaluate(p[:, :2], phi_c, exact=st)
        worst = max(worst, float(np.max(np.abs(dec.masses - mass))) / region.area)
        ref = max(ref, float(np.max(np.abs(mass - mass_c))) / region.area)
    return worst, ref


def run(quick=False):
    rows = []
    steps = 20 if quick else STEPS
    for preset in PRESETS:
        region = Region.from_preset(preset)
        density = Uniform().normalised(region)
        for method in ("heuristic", "geodesic"):
            poses, decisions = trajectory(method, region, density, steps)
            t = median_ms(_replay(method, region, density, poses), repeat=3 if quick else 5,
                          min_time=0.0) / len(poses)
            extra = {}
            if method == "heuristic":
                err = heuristic_error(region, density, poses, decisions)
            else:
                err, extra["reference_error"] = geodesic_error(region, density, poses, decisions)
            floor = FLOORS_MS[method]
            rows.append(row("nonconvex_step", len(START), f"{method} {preset}", t, err,
                            floor_ms=floor, within_floor=bool(t <= floor), **extra))
    rows += mixture_rows(quick)
    notch = Region.from_preset("notch")
    rows.append(row("nonconvex_step", 1, "D moments thin strip (closed form)",
                    median_ms(lambda: strip_error(notch), repeat=3), strip_error(notch)))
    return rows


def mixture_rows(quick=False):
    """The geodesic step under a 16-Gaussian mixture on `L-obstacle`: exact cells and the grid."""
    region = Region.from_preset("L-obstacle")
    density = mixture16(region)
    steps = 8 if quick else MIXTURE_STEPS
    poses, _ = trajectory("geodesic", region, density, steps)
    field = field_for(region, 0.1)
    refs = []
    for p in poses:
        inside = region.contains(p[:, :2])
        refs.append(geodesic_cells(field, p[:, :2], density, rho_order=200, theta_order=40).mass
                    if inside.all() else None)
    total = float(density.total(region))
    rows = []
    for cells in ("exact", "grid"):
        ctrl = _controller("geodesic", region, density, cells)
        worst = 0.0
        for k, (p, ref) in enumerate(zip(poses, refs)):
            dec = ctrl.step(0.05 * k, p, None)
            if ref is not None:
                worst = max(worst, float(np.max(np.abs(np.asarray(dec.masses) - ref))) / total)
        t = median_ms(_replay("geodesic", region, density, poses, cells), repeat=3, min_time=0.0) / len(poses)
        rows.append(row("nonconvex_step", len(START), f"geodesic L-obstacle, 16 Gaussians, cells {cells}",
                        t, worst, steps=len(poses)))
    return rows


if __name__ == "__main__":
    print(table(run()))
