"""A study's figures, from its results rows and its runs' outer.csv.

- per axis: box (or violin) plots of every field, the runs grouped by the axis' values, each run a dot;
- cost against time: per point, the median and the quartiles over its runs of an outer.csv column
  (a run that stopped early, converged, holds its last value);
- the study's own `figures`: box / violin with colours, lines (median and quartiles against an
  axis), heatmaps (the median over two axes).
Only finished runs (completed, converged) are drawn.
"""

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hetcov.results.reader import read_outer  # noqa: E402
from hetcov.viz.style import DPI  # noqa: E402

from .results import FINISHED  # noqa: E402
from .stats import numeric  # noqa: E402

MAX_PANELS = 12
MAX_LINES = 10
COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def _finished(rows):
    return [r for r in rows if r["status"] in FINISHED]


def _axis(study, name):
    return next(a for a in study.axes if a.name == name)


def _values(study, name):
    """The axis' column values in their order, and their display labels."""
    axis = _axis(study, name)
    return list(axis.columns), [str(c) for c in axis.columns]


def _jitter(n, width=0.18):
    return np.zeros(n) if n <= 1 else np.linspace(-width, width, n)


def _box(ax, groups, positions, kind, color=None, width=0.6):
    """Box or violin plots of `groups` (arrays) at `positions`, every value a dot."""
    keep = [(g, p) for g, p in zip(groups, positions) if len(g)]
    data, pos = [g for g, _ in keep], [p for _, p in keep]
    if not keep:
        pass
    elif kind == "violin" and all(len(g) >= 2 and np.ptp(g) > 0 for g in data):
        parts = ax.violinplot(data, positions=pos, widths=width, showmedians=True, showextrema=True)
        for body in parts["bodies"]:
            body.set_alpha(0.35)
            if color is not None:
                body.set_facecolor(color)
    else:
        props = {} if color is None else {"boxprops": {"color": color}, "medianprops": {"color": color},
                                          "whiskerprops": {"color": color}, "capprops": {"color": color}}
        ax.boxplot(data, positions=pos, widths=width * 0.8, showfliers=False, **props)
    for g, p in zip(groups, positions):
        if not len(g):
            ax.annotate("no values", (p, 0.5), xycoords=("data", "axes fraction"), ha="center",
                        va="center", color="0.45", fontsize=9)
    for g, p in keep:
        ax.scatter(p + _jitter(len(g), width * 0.3), g, s=9, alpha=0.55, zorder=3,
                   color=color if color is not None else "0.25", linewidths=0)


def _grouped(rows, field, keys):
    """field values of `rows` grouped by the tuple of `keys`' values."""
    out = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in keys), []).append(r.get(field))
    return {k: numeric(v) for k, v in out.items()}


def fig_by_axis(study, rows, axis):
    fields = list(study.spec.fields)
    values, labels = _values(study, axis)
    done = _finished(rows)
    fig, axs = plt.subplots(1, len(fields), figsize=(max(4.5, 0.9 * len(values) + 2.5) * len(fields) * 0.8
                                                     + 1, 4.2), layout="constrained", squeeze=False)
    for ax, field in zip(axs[0], fields):
        groups = _grouped(done, field, [axis])
        data = [groups.get((v,), np.empty(0)) for v in values]
        _box(ax, data, np.arange(len(values)), study.spec.plot)
        ax.set_xticks(np.arange(len(values)), labels, rotation=30 if len(values) > 5 else 0)
        ax.set_xlim(-0.6, len(values) - 0.4)
        ax.set_xlabel(axis)
        ax.set_ylabel(field)
        counts = [len(d) for d in data]
        ax.set_title(f"{field} (n = {min(counts)}" + (f"..{max(counts)}" if max(counts) != min(counts) else "")
                     + " per value)", fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"{study.name}: {', '.join(fields)} by {axis}")
    return fig


def band_data(study, rows, column):
    """{point id: (t, q1, median, q3, runs)} of `column` of outer.csv over each point's finished
    runs, on the time grid of the longest run (a shorter run holds its last value)."""
    series = {}
    for planned, row in zip(study.runs, rows):
        if row["status"] not in FINISHED:
            continue
        table = read_outer(planned.dir)
        if column not in table or "t" not in table or not len(table["t"]):
            continue
        series.setdefault(planned.run.point_id, []).append((table["t"], table[column]))
    if not series:
        return {}
    grid = max((t for runs in series.values() for t, _ in runs), key=len)
    out = {}
    for point, runs in series.items():
        stack = np.array([np.interp(grid, t, y, right=y[-1]) for t, y in runs])
        q1, med, q3 = np.percentile(stack, [25, 50, 75], axis=0)
        out[point] = (grid, q1, med, q3, len(runs))
    return out


def fig_bands(study, rows):
    column = study.spec.bands
    data = band_data(study, rows, column)
    if not data:
        return None
    points = list(data)
    first = study.axes[0].name if study.axes else None
    split = len(points) > MAX_LINES and len(study.axes) >= 2
    if split:
        _, labels = _values(study, first)
        by_panel = {lab: [] for lab in labels}
        for planned in study.runs:
            pid = planned.run.point_id
            lab = str(dict(planned.run.point)[first])
            if pid in data and pid not in by_panel[lab]:
                by_panel[lab].append(pid)
        panels = list(by_panel.items())[:MAX_PANELS]
    else:
        panels = [("", points)]
    cols = min(3, len(panels))
    nrows = -(-len(panels) // cols)
    fig, axs = plt.subplots(nrows, cols, figsize=(5.2 * cols + 1.5, 3.8 * nrows), layout="constrained",
                            squeeze=False, sharey=True)
    for ax, (title, pids) in zip(axs.flat, panels):
        for i, pid in enumerate(pids):
            t, q1, med, q3, n = data[pid]
            color = COLORS[i % len(COLORS)]
            name = pid if not split else ",".join(p for p in pid.split(",") if not p.startswith(f"{first}="))
            ax.plot(t, med, color=color, lw=1.4, label=f"{name or 'all'} (n = {n})")
            ax.fill_between(t, q1, q3, color=color, alpha=0.2, lw=0)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(column)
        if title:
            ax.set_title(f"{first} = {title}", fontsize=10)
        ax.grid(alpha=0.3)
        positive = all((data[p][1] > 0).all() for p in pids)
        if positive and len(pids):
            lo = min(data[p][1].min() for p in pids)
            hi = max(data[p][3].max() for p in pids)
            if hi / lo > 20:
                ax.set_yscale("log")
        ax.legend(fontsize=7, frameon=False)
    for ax in list(axs.flat)[len(panels):]:
        ax.set_visible(False)
    settled = max(_settled(*data[p][:4]) for p in points)
    for ax in axs.flat:
        ax.set_xlim(0, min(grid_end(data), max(settled * 1.3, grid_end(data) * 0.05)))
    fig.suptitle(f"{study.name}: {column} against time\nmedian and quartiles over the runs of each point")
    return fig


def grid_end(data):
    return max(float(v[0][-1]) for v in data.values())


def _settled(t, q1, med, q3, fraction=0.002):
    """The time after which the three curves stay within `fraction` of their whole change."""
    last = 0.0
    for y in (q1, med, q3):
        band = fraction * max(abs(y[0] - y[-1]), 1e-300)
        out = np.flatnonzero(np.abs(y - y[-1]) > band)
        if len(out):
            last = max(last, float(t[min(out[-1] + 1, len(t) - 1)]))
    return last


def _panel_values(study, spec):
    if spec["panels"] is None:
        return [(None, "")]
    values, labels = _values(study, spec["panels"])
    return list(zip(values, labels))[:MAX_PANELS]


def fig_declared(study, rows, spec):
    """One of the study's `figures`: box / violin, lines or heatmap."""
    done = _finished(rows)
    field, x = spec["field"], spec["x"]
    panels = _panel_values(study, spec)
    cols = min(3, len(panels))
    nrows = -(-len(panels) // cols)
    fig, axs = plt.subplots(nrows, cols, figsize=(5.4 * cols + 1.2, 4.0 * nrows), layout="constrained",
                            squeeze=False, sharey=spec["kind"] != "heatmap")
    xv, xl = _values(study, x)
    colors = [(None, "")] if spec["color"] is None else list(zip(*_values(study, spec["color"])))
    image = None
    grids = {}
    if spec["kind"] == "heatmap":
        yv, yl = _values(study, spec["y"])
        for pv, _ in panels:
            sub = [r for r in done if pv is None or r[spec["panels"]] == pv]
            groups = _grouped(sub, field, [x, spec["y"]])
            grid = np.full((len(yv), len(xv)), np.nan)
            for i, a in enumerate(yv):
                for j, b in enumerate(xv):
                    g = groups.get((b, a))
                    if g is not None and len(g):
                        grid[i, j] = np.median(g)
            grids[pv] = grid
        finite = np.concatenate([g[np.isfinite(g)] for g in grids.values()] + [np.empty(0)])
        lo, hi = (finite.min(), finite.max()) if len(finite) else (0.0, 1.0)
        hi = hi if hi > lo else lo + 1.0
    for ax, (pv, pl) in zip(axs.flat, panels):
        sub = [r for r in done if pv is None or r[spec["panels"]] == pv]
        if spec["kind"] == "heatmap":
            grid = grids[pv]
            image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=lo, vmax=hi)
            for i in range(len(yv)):
                for j in range(len(xv)):
                    if np.isfinite(grid[i, j]):
                        ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=8,
                                color="w" if grid[i, j] < (lo + hi) / 2 else "k")
            if not np.isfinite(grid).any():
                ax.text(0.5, 0.5, "no finished runs", transform=ax.transAxes, ha="center", color="0.45")
            ax.set_xticks(np.arange(len(xv)), xl)
            ax.set_yticks(np.arange(len(yv)), yl)
            ax.set_ylabel(spec["y"])
        else:
            numeric_x = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xv)
            base = np.asarray(xv, float) if numeric_x and spec["kind"] == "lines" else np.arange(len(xv))
            step = np.min(np.diff(np.sort(base))) if len(base) > 1 else 1.0
            for k, (cv, cl) in enumerate(colors):
                keys = [x] + ([spec["color"]] if cv is not None else [])
                groups = _grouped(sub, field, keys)
                data = [groups.get((v,) + ((cv,) if cv is not None else ()), np.empty(0)) for v in xv]
                color = COLORS[k % len(COLORS)]
                if spec["kind"] == "lines":
                    med = np.array([np.median(d) if len(d) else np.nan for d in data])
                    q1 = np.array([np.percentile(d, 25) if len(d) else np.nan for d in data])
                    q3 = np.array([np.percentile(d, 75) if len(d) else np.nan for d in data])
                    shown = cl if cl and np.isfinite(med).any() else None
                    ax.plot(base, med, "o-", color=color, label=shown, lw=1.4, ms=4)
                    ax.fill_between(base, q1, q3, color=color, alpha=0.18, lw=0)
                else:
                    shift = 0.0 if len(colors) == 1 else (k - (len(colors) - 1) / 2) * step * 0.8 / len(colors)
                    _box(ax, data, base + shift, spec["kind"], color=color if cv is not None else None,
                         width=step * 0.7 / len(colors))
                    if cv is not None:
                        ax.plot([], [], color=color, label=cl)
            ax.set_xticks(base, xl)
            ax.set_ylabel(field)
            ax.grid(alpha=0.3)
            if spec["color"] is not None:
                ax.legend(title=spec["color"], fontsize=8, frameon=False)
        ax.set_xlabel(x)
        if pl:
            ax.set_title(f"{spec['panels']} = {pl}", fontsize=10)
    for ax in list(axs.flat)[len(panels):]:
        ax.set_visible(False)
    if image is not None:
        fig.colorbar(image, ax=axs, label=f"median {field}", shrink=0.8)
    against = " and ".join(a for a in (x, spec["y"]) if a)
    fig.suptitle(spec["title"] or f"{study.name}: {field} against {against}"
                 + (f", by {spec['color']}" if spec["color"] else ""))
    return fig


def figures(study, rows, notes):
    """[(file name, figure, caption)] of every figure that fits the study; what could not be drawn
    is added to `notes`."""
    out = []
    for axis in study.axes:
        if len(axis.values) > 1:
            out.append((f"by_{axis.name}.png", fig_by_axis(study, rows, axis.name),
                        f"{study.spec.plot.capitalize()} plots of {', '.join(study.spec.fields)} over the "
                        f"runs of each value of {axis.name} (the other axes pooled); each dot is a run."))
    if not any(len(a.values) > 1 for a in study.axes):
        out.append(("fields.png", fig_by_axis_all(study, rows), "Every run's value of each field."))
    bands = fig_bands(study, rows)
    if bands is None and _finished(rows):
        planned = next(p for p, r in zip(study.runs, rows) if r["status"] in FINISHED)
        columns = ", ".join(read_outer(planned.dir)) or "none"
        notes.append(f"bands: no finished run's outer.csv has the column {study.spec.bands!r} (its columns: "
                     f"{columns}); no figure against time")
    if bands is not None:
        out.append((f"bands_{study.spec.bands}.png", bands, f"{study.spec.bands} against time: median (line) and "
                    "quartiles (band) over the runs of each point; a run that converged early holds "
                    "its last value; drawn up to where every band has settled."))
    for i, spec in enumerate(study.data["figures"]):
        caption = {"lines": "median (line) and quartiles (band) over the runs",
                   "heatmap": "the median over the runs of each cell",
                   "box": "box plots, each dot a run", "violin": "violin plots, each dot a run"}[spec["kind"]]
        out.append((f"figure{i + 1}_{spec['kind']}_{spec['field']}.png", fig_declared(study, rows, spec),
                    f"{spec['field']} against {spec['x']}" + (f" and {spec['y']}" if spec["y"] else "")
                    + (f", by {spec['color']}" if spec["color"] else "")
                    + (f", one panel per {spec['panels']}" if spec["panels"] else "") + f": {caption}."))
    return out


def fig_by_axis_all(study, rows):
    fields = list(study.spec.fields)
    done = _finished(rows)
    fig, axs = plt.subplots(1, len(fields), figsize=(3.2 * len(fields) + 1, 4.0), layout="constrained",
                            squeeze=False)
    for ax, field in zip(axs[0], fields):
        _box(ax, [numeric([r.get(field) for r in done])], [0], study.spec.plot)
        ax.set_xticks([0], [f"{len(done)} runs"])
        ax.set_ylabel(field)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"{study.name}: {', '.join(fields)}")
    return fig


def png(fig):
    """PNG bytes of a figure (closed afterwards)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()

