"""Stand-ins for region, density and cells, built straight from a resolved scenario dict.

Used only when `orchestrator.scenario.load_scenario` cannot rebuild the scenario (module missing,
or the run dir names an FMU that is not on this machine): plots must still work on a copied run."""

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Polygon
from shapely.geometry.polygon import orient

PRESETS = {
    "square": ([(0, 0), (10, 0), (10, 10), (0, 10)], []),
    "notch": ([(0, 0), (10, 0), (10, 10), (6.67, 10), (6.67, 5), (3.33, 5), (3.33, 10), (0, 10)], []),
}
OBSTACLES = {"L-obstacle": [(0, 3.33, 3.33, 5), (0, 5, 2.5, 10)]}


def region_polygon(spec):
    spec = spec or {}
    if "exterior" in spec and spec["exterior"]:
        poly = Polygon(spec["exterior"], spec.get("holes") or [])
    else:
        name = spec.get("preset", "square")
        poly = Polygon(*PRESETS.get(name, PRESETS["square"]))
        for box in OBSTACLES.get(name, []):
            poly = poly.difference(shapely.box(*box))
    return shapely.make_valid(poly) if not poly.is_valid else poly


class DictDensity:
    """phi(q) from the scenario's density section; normalised over the region by quadrature."""

    def __init__(self, spec, polygon):
        spec = spec or {"kind": "uniform"}
        self.kind = spec.get("kind", "uniform")
        self.spec = spec
        if self.kind == "basis":
            self.centers = np.asarray(spec["centers"], float).reshape(-1, 2)
            self.sigma = float(spec.get("sigma", 1.0))
            self.a = np.asarray(spec.get("weights", spec.get("a")), float)
            self.constant = float(spec.get("constant", 0.0) or 0.0)
        self.scale = 1.0
        if spec.get("normalise", True):
            self.scale = 1.0 / _integral(self, polygon)

    def features(self, q):
        q = np.asarray(q, float).reshape(-1, 2)
        d2 = ((q[:, None, :] - self.centers[None, :, :]) ** 2).sum(-1)
        return np.exp(-d2 / (2 * self.sigma**2)) / (2 * np.pi * self.sigma**2)

    def _raw(self, q):
        q = np.asarray(q, float).reshape(-1, 2)
        if self.kind == "uniform":
            return np.ones(len(q))
        if self.kind == "basis":
            return self.features(q) @ self.a + self.constant
        out = np.zeros(len(q))
        for c in self.spec.get("components", []):
            mean = np.asarray(c.get("mean", [5, 5]), float)
            cov = np.asarray(c["cov"], float) if "cov" in c else np.eye(2) * float(c.get("sigma", 1.0)) ** 2
            d = q - mean
            m = np.einsum("ki,ij,kj->k", d, np.linalg.inv(cov), d)
            out += float(c.get("weight", 1.0)) * np.exp(-0.5 * m) / (2 * np.pi * np.sqrt(np.linalg.det(cov)))
        return out

    def __call__(self, q):
        return self.scale * self._raw(q)


def _integral(density, polygon, n=300):
    x0, y0, x1, y1 = polygon.bounds
    xs = np.linspace(x0, x1, n + 1)
    ys = np.linspace(y0, y1, n + 1)
    xc, yc = (xs[:-1] + xs[1:]) / 2, (ys[:-1] + ys[1:]) / 2
    X, Y = np.meshgrid(xc, yc)
    inside = shapely.contains_xy(polygon, X, Y)
    q = np.column_stack([X[inside], Y[inside]])
    return density._raw(q).sum() * (xs[1] - xs[0]) * (ys[1] - ys[0])


def voronoi_edges(points, polygon):
    """Voronoi cells of `points` clipped to `polygon`: (E, 4) edges and (E,) owners."""
    points = np.asarray(points, float)
    edges, owner = [], []
    if len(points) == 0:
        return np.zeros((0, 4)), np.zeros(0, int)
    if len(points) == 1:
        cells = [polygon]
    else:
        vor = shapely.voronoi_polygons(MultiPoint(points), extend_to=polygon.envelope.buffer(1.0), ordered=True)
        cells = [g.intersection(polygon) for g in vor.geoms]
    for i, cell in enumerate(cells):
        for poly in getattr(cell, "geoms", [cell]):
            if poly.is_empty or poly.geom_type != "Polygon":
                continue
            poly = orient(poly, 1.0)            # exterior CCW, holes CW: the cell on the left
            for ring in [poly.exterior, *poly.interiors]:
                c = np.asarray(ring.coords)
                edges.append(np.hstack([c[:-1], c[1:]]))
                owner.append(np.full(len(c) - 1, i))
    if not edges:
        return np.zeros((0, 4)), np.zeros(0, int)
    return np.vstack(edges), np.concatenate(owner)
