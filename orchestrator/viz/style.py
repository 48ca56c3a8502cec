"""Shared drawing pieces: agent kinds, region outline, cells, paths."""

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402

KIND_STYLE = {
    "single_integrator": dict(marker="o", color="tab:blue", label="single integrator"),
    "double_integrator": dict(marker="s", color="tab:orange", label="double integrator"),
    "unicycle": dict(marker="^", color="tab:green", label="unicycle"),
}
OTHER_STYLE = dict(marker="D", color="tab:purple", label="other")
DPI = 110
MAX_PATH_POINTS = 1500


def arrow_length(ax, n):
    """Heading-arrow length: shorter when the team is large."""
    span = max(np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()))
    return span * min(0.045, 0.3 / np.sqrt(max(n, 1)))


def arrow_width(n):
    return 0.004 if n <= 30 else 0.0025


def kinds_in_order(kinds):
    """The distinct kinds: single, double, unicycle first, others after (sorted)."""
    order = list(KIND_STYLE)
    return sorted(set(map(str, kinds)), key=lambda k: (order.index(k) if k in order else len(order), k))


def kind_style(kind):
    return KIND_STYLE.get(str(kind), OTHER_STYLE)


def polygons_of(polygon):
    return [g for g in getattr(polygon, "geoms", [polygon]) if g.geom_type == "Polygon" and not g.is_empty]


def draw_region(ax, polygon, holes_hatched=True):
    """Region outline; holes (obstacles) filled grey and hatched."""
    outline = []
    for poly in polygons_of(polygon):
        outline.append(np.asarray(poly.exterior.coords))
        outline.extend(np.asarray(ring.coords) for ring in poly.interiors)
    ax.add_collection(LineCollection(outline, colors="k", linewidths=1.2, zorder=3))
    blocked = polygon.envelope.difference(polygon)        # holes and notches cut from the bounding box
    holes = [np.asarray(p.exterior.coords) for p in polygons_of(blocked) if p.area > 1e-9 * polygon.area]
    if holes:
        ax.add_collection(PolyCollection(holes, facecolors="0.75", edgecolors="k",
                                         hatch="//" if holes_hatched else None, zorder=2))
    x0, y0, x1, y1 = polygon.bounds
    pad = 0.03 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_aspect("equal")


def fit_view(ax, polygon, points, reach=0.5):
    """Widen the view from the region to agents outside it, up to `reach` x the region's size
    beyond its bounds. Returns a mask (points.shape[:-1]) of the finite points left out of view."""
    x0, y0, x1, y1 = polygon.bounds
    span = max(x1 - x0, y1 - y0)
    points = np.asarray(points, float)
    pts = points.reshape(-1, 2)
    finite = np.isfinite(pts).all(axis=1)
    lo = np.array([x0, y0]) - reach * span
    hi = np.array([x1, y1]) + reach * span
    inview = ((pts >= lo) & (pts <= hi)).all(axis=1)
    seen = pts[finite & inview]
    if len(seen):
        bx0, by0 = np.minimum([x0, y0], seen.min(axis=0))
        bx1, by1 = np.maximum([x1, y1], seen.max(axis=0))
        pad = 0.03 * max(bx1 - bx0, by1 - by0)
        ax.set_xlim(bx0 - pad, bx1 + pad)
        ax.set_ylim(by0 - pad, by1 + pad)
    return (finite & ~inview).reshape(points.shape[:-1])


def draw_cells(ax, edges, **kw):
    if len(edges):
        kw.setdefault("colors", "0.45")
        kw.setdefault("linewidths", 0.7)
        ax.add_collection(LineCollection(np.asarray(edges).reshape(-1, 2, 2), zorder=2, **kw))


def draw_paths(ax, positions, kinds, alpha=0.8):
    """All agents' paths as one LineCollection, coloured by kind; (K, n, 2) subsampled in time."""
    K = positions.shape[0]
    step = max(1, int(np.ceil(K / MAX_PATH_POINTS)))
    idx = np.r_[np.arange(0, K, step), K - 1] if (K - 1) % step else np.arange(0, K, step)
    paths = np.ascontiguousarray(positions[idx].transpose(1, 0, 2))
    colors = [kind_style(k)["color"] for k in kinds]
    ax.add_collection(LineCollection(paths, colors=colors, linewidths=0.9, alpha=alpha, zorder=4))


def draw_agents(ax, points, kinds, headings=None, labels=True, size=None):
    """Markers per kind; unicycles get a heading arrow. Returns legend handles."""
    points = np.asarray(points, float)
    kinds = np.asarray(kinds).astype(str)
    n = len(points)
    size = size or (40 if n <= 30 else 14 if n <= 100 else 7)
    handles = []
    for kind in kinds_in_order(kinds):
        sel = kinds == kind
        st = kind_style(kind)
        handles.append(ax.scatter(points[sel, 0], points[sel, 1], s=size, marker=st["marker"],
                                  c=st["color"], edgecolors="k", linewidths=0.5, zorder=6,
                                  label=st["label"]))
    if headings is not None:
        uni = (kinds == "unicycle") & np.isfinite(headings)
        if uni.any():
            L = arrow_length(ax, n)
            ax.quiver(points[uni, 0], points[uni, 1], L * np.cos(headings[uni]), L * np.sin(headings[uni]),
                      angles="xy", scale_units="xy", scale=1, color="darkgreen", width=arrow_width(n), zorder=7)
    if labels and n <= 30:
        for i, (x, y) in enumerate(points):
            if np.isfinite(x) and np.isfinite(y):
                ax.annotate(str(i + 1), (x, y), xytext=(3, 3), textcoords="offset points",
                            fontsize=7, zorder=8)
    return handles
