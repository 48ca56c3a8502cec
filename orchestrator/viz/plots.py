"""`plot_run`: every thesis figure type that fits the run, as PNGs in RUN/plots/.

Thesis figures: density 3D + 2D (Fig. 3.3), initial / final positions with paths and cells
(Fig. 3.4), cost distribution initial / final (Fig. 3.5), cost vs iteration (Fig. 3.6), average
parameter error (Fig. 4.6), estimated densities (Fig. 4.7); non-convex runs add the region with its
holes and each agent's time outside (Chapter 5)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from matplotlib.collections import LineCollection  # noqa: E402

from hetcov.contracts import PLOTS_DIR, STAMPS_CSV  # noqa: E402
from hetcov.errors import HetcovError, writing  # noqa: E402
from hetcov.results.manifest import record  # noqa: E402
from hetcov.results.reader import read_stamps  # noqa: E402

from . import fields, style  # noqa: E402
from .rundata import RunData, load_run  # noqa: E402


FORMATS = ("png", "pdf", "svg")


def plot_run(run_dir, out_dir=None, fmt="png") -> list[Path]:
    """Write the figures to `out_dir` (default RUN/plots) as png (or pdf / svg for papers)."""
    if fmt not in FORMATS:
        raise HetcovError(f"plot: unknown format {fmt!r} (expected one of {', '.join(FORMATS)})")
    run = run_dir if isinstance(run_dir, RunData) else load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else run.path / PLOTS_DIR
    with writing(out, "; write the figures elsewhere with --out DIR"):
        out.mkdir(parents=True, exist_ok=True)
        return _write_figures(run, out, fmt)


def _write_figures(run, out, fmt):
    figures = [("density", fig_density), ("positions", fig_positions), ("cost_map", fig_cost_map),
               ("cost_vs_time", fig_cost_time), ("cost_vs_iteration", fig_cost_iteration)]
    if run.is_adaptive:
        figures += [("parameter_error", fig_parameter_error), ("estimated_densities", fig_estimates)]
    if run.is_nonconvex:
        figures += [("outside", fig_outside)]
    if "pose_age" in run.extras:
        figures += [("network", fig_network)]
    if (run.path / STAMPS_CSV).is_file():
        figures += [("pacing", fig_pacing)]
    written = []
    for name, make in figures:
        fig = make(run)
        if fig is None:
            continue
        path = out / f"{name}.{fmt}"
        fig.savefig(path, dpi=style.DPI)
        record(run.path, path)
        plt.close(fig)
        written.append(path)
    return written


def _title(run, text):
    return f"{run.name}: {text}"


def fig_density(run, res=160):
    X, Y, Z = fields.density_field(run.density, run.region, res)
    fig = plt.figure(figsize=(11, 4.6), layout="constrained")
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    s = max(1, res // 60)
    Zs = Z[::s, ::s]
    ax3.plot_surface(X[::s, ::s], Y[::s, ::s], Zs, cmap="viridis", linewidth=0, antialiased=False,
                     vmin=np.nanmin(Z), vmax=np.nanmax(Z))
    ax3.set_xlabel("x")
    ax3.set_ylabel("y")
    ax3.set_zlabel("phi")
    ax3.set_title("density, 3D")
    zmin, zmax = np.nanmin(Z), np.nanmax(Z)
    if zmax - zmin < 1e-12 * max(abs(zmax), 1e-300):     # uniform: give the flat sheet some room
        ax3.set_zlim(0, 2 * zmax if zmax > 0 else 1)
    ax = fig.add_subplot(1, 2, 2)
    im = _image(ax, X, Y, Z, "viridis")
    style.draw_region(ax, run.region)
    fig.colorbar(im, ax=ax, label="phi")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title("density, 2D")
    fig.suptitle(_title(run, "importance density"))
    return fig


def _image(ax, X, Y, Z, cmap, **kw):
    dx, dy = X[0, 1] - X[0, 0], Y[1, 0] - Y[0, 0]
    extent = (X[0, 0] - dx / 2, X[0, -1] + dx / 2, Y[0, 0] - dy / 2, Y[-1, 0] + dy / 2)
    return ax.imshow(np.ma.masked_invalid(Z), origin="lower", extent=extent, cmap=cmap,
                     interpolation="nearest", **kw)


def _last_positions(run):
    """Each agent's last finite position (a lost agent stays where it was last seen)."""
    P = run.positions
    ok = np.isfinite(P).all(axis=2)
    last = np.where(ok.any(axis=0), P.shape[0] - 1 - np.argmax(ok[::-1], axis=0), 0)
    return P[last, np.arange(P.shape[1])], run.headings[last, np.arange(P.shape[1])]


def _alive_mask(run):
    lost = {int(a.get("id")) for a in run.summary.get("agents_lost", []) if "id" in a}
    return np.array([int(i) not in lost for i in run.ids])


def fig_positions(run):
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.4), layout="constrained")
    p0, h0 = run.positions[0], run.headings[0]
    p1, h1 = _last_positions(run)
    alive = _alive_mask(run)
    for ax, pts, hd, label, live in ((axes[0], p0, h0, f"initial, t = {run.t[0]:g} s", np.ones(run.n, bool)),
                                     (axes[1], p1, h1, f"final with paths, t = {run.t[-1]:g} s", alive)):
        style.draw_region(ax, run.region)
        hidden = style.fit_view(ax, run.region, run.positions if ax is axes[1] else pts)
        hidden = np.flatnonzero(hidden.reshape(-1, run.n).any(axis=0))
        if len(hidden):
            label += f"\n(out of view: agent {', '.join(str(i + 1) for i in hidden[:8])}" \
                     + (" ..." if len(hidden) > 8 else "") + ")"
        cell_pts = np.where(live[:, None], pts, np.nan)
        when = run.t[0] if ax is axes[0] else run.t[-1]
        edges, _ = run.cells(cell_pts, when)
        style.draw_cells(ax, edges)
        _draw_sensing(ax, run, cell_pts)
        if ax is axes[1]:
            style.draw_paths(ax, run.positions, run.kinds)
            if run.centroids is not None and len(run.centroids):
                c = run.centroids[-1]
                ax.scatter(c[:, 0], c[:, 1], marker="x", s=18, c="crimson", linewidths=0.8, zorder=5,
                           label="centroid")
            if not alive.all():
                ax.scatter(pts[~alive, 0], pts[~alive, 1], marker="X", s=60, c="red", zorder=9,
                           label="lost")
        handles = style.draw_agents(ax, pts, run.kinds, hd)
        ax.set_title(label)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    axes[1].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    del handles
    cells = "" if run.partition == "voronoi" else f", {run.partition} cells"
    fig.suptitle(_title(run, f"n = {run.n} agents{cells}"))
    return fig


def _draw_sensing(ax, run, points):
    """Power partitions: every agent's sensing disk, dashed."""
    if run.partition != "power":
        return
    radii = (run.summary.get("capabilities") or {}).get("sensing_radius")
    if radii is None or len(radii) != run.n:
        return
    th = np.linspace(0, 2 * np.pi, 121)
    rings = [np.column_stack([x + r * np.cos(th), y + r * np.sin(th)])
             for (x, y), r in zip(points, radii) if r > 0 and np.isfinite(x) and np.isfinite(y)]
    ax.add_collection(LineCollection(rings, colors="tab:purple", linewidths=0.6, linestyles="--", zorder=3,
                                     alpha=0.7))


def fig_cost_map(run, res=200):
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), layout="constrained")
    p1, _ = _last_positions(run)
    p1 = np.where(_alive_mask(run)[:, None], p1, np.nan)
    for ax, pts, label, when in ((axes[0], run.positions[0], "initial", run.t[0]), (axes[1], p1, "final", run.t[-1])):
        X, Y, Z, H = fields.cost_field(pts, run.density, run.region, res)
        im = _image(ax, X, Y, Z, "magma")
        style.draw_region(ax, run.region)
        edges, _ = run.cells(pts, when)
        style.draw_cells(ax, edges, colors="w", linewidths=0.5)
        ax.scatter(pts[:, 0], pts[:, 1], s=8, c="w", edgecolors="k", linewidths=0.4, zorder=6)
        fig.colorbar(im, ax=ax, label="||q - p_i||^2 phi(q)")
        ax.set_title(f"{label}: H = {H:.5g}")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    fig.suptitle(_title(run, "distribution of the cost over the region"))
    return fig


def _cost_axes(ax, x, run, xlabel):
    ax.plot(x, run.H, label="H (at agent positions)", color="tab:blue")
    ax.plot(x, run.H_centroid, label="H_centroid (at centroids)", color="tab:red", ls="--")
    geo = run.extras.get("cost_geodesic")
    if geo is not None and np.shape(geo) == np.shape(run.H):
        ax.plot(x, geo, label="H_geodesic (at agent positions)", color="tab:green", ls=":")
    vals = np.concatenate([run.H, run.H_centroid])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if len(vals) and vals.max() / vals.min() > 20:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("coverage cost")
    ax.grid(alpha=0.3)
    ax.legend()


def fig_cost_time(run):
    if len(run.outer_t) == 0:
        return None
    fig, ax = plt.subplots(figsize=(7, 4.4), layout="constrained")
    _cost_axes(ax, run.outer_t, run, "time [s]")
    ax.set_title(_title(run, f"cost {run.H[0]:.5g} -> {run.H[-1]:.5g}"))
    return fig


def fig_cost_iteration(run):
    if len(run.outer_t) == 0:
        return None
    fig, ax = plt.subplots(figsize=(7, 4.4), layout="constrained")
    _cost_axes(ax, np.arange(len(run.outer_t)), run, "outer iteration")
    ax.set_title(_title(run, f"H_centroid {run.H_centroid[0]:.5g} -> {run.H_centroid[-1]:.5g}"))
    return fig


def fig_parameter_error(run):
    err = run.extras.get("param_error")
    if err is None or len(err) == 0:
        return None
    t = run.outer_t if len(run.outer_t) == len(err) else np.arange(len(err))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    _cost_axes(axes[0], t, run, "time [s]")
    axes[0].set_title("coverage cost")
    axes[1].plot(t, err, color="tab:purple")
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("(1/n) sum_i ||a_hat_i - a||")
    axes[1].set_title(f"average parameter error {err[0]:.4g} -> {err[-1]:.4g}")
    axes[1].grid(alpha=0.3)
    fig.suptitle(_title(run, "adaptive coverage"))
    return fig


def fig_network(run):
    """Decentralised runs: the age of the poses every agent used and the distance of its centroid
    from the centroid of its true Voronoi cell, per agent (thin) and the team's largest (thick)."""
    age, err = run.extras.get("pose_age"), run.extras.get("cell_error")
    if age is None or len(age) == 0 or len(age) != len(run.outer_t):
        return None
    t = run.outer_t
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    for ax, values, label in ((axes[0], np.asarray(age, float), "mean age of the poses used [s]"),
                              (axes[1], np.asarray(err, float), "centroid error [m]")):
        ax.plot(t, values, color="0.6", lw=0.5, alpha=0.6)
        with np.errstate(all="ignore"):
            worst = np.nanmax(np.where(np.isfinite(values), values, -np.inf), axis=1)
        ax.plot(t, np.where(np.isfinite(worst), worst, np.nan), color="tab:red", lw=1.6,
                label="largest")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    if np.nanmax(np.where(np.asarray(err, float) > 0, err, np.nan), initial=0.0) > 0:
        axes[1].set_yscale("log")
    net = run.scenario.get("network") or {}
    what = ", ".join(f"{k} {net[k]:g}" for k in ("delay", "jitter", "loss", "range")
                     if isinstance(net.get(k), (int, float)) and net.get(k))
    axes[0].set_title("pose age")
    axes[1].set_title("own cell against the true cell")
    fig.suptitle(_title(run, f"decentralised: {what or 'perfect network'}"))
    return fig


def fig_pacing(run):
    """Paced teams: for the pose of every agent the master recorded at each step, the real time from
    its sending to its arrival at the master and its lag behind the master's clock (thin: per agent;
    thick: the team's largest); the gap of a run a master attached to again stays empty."""
    stamps = read_stamps(run.path)
    if stamps is None or len(stamps["t"]) == 0:
        return None
    t = stamps["t"]
    h = np.median(np.diff(t)) if len(t) > 1 else 1.0
    breaks = np.flatnonzero(np.diff(t) > 1.5 * h) + 1          # no line across a gap
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    latency = 1e3 * (stamps["pose_received"] - stamps["pose_sent"])
    for ax, values, label in ((axes[0], latency, "sent to received at the master [ms]"),
                              (axes[1], stamps["pose_lag"], "lag behind the master's clock [s]")):
        for seg_t, seg_v in zip(np.split(t, breaks), np.split(values, breaks)):
            ax.plot(seg_t, seg_v, color="0.6", lw=0.5, alpha=0.6)
            with np.errstate(all="ignore"):
                worst = np.nanmax(np.where(np.isfinite(seg_v), seg_v, -np.inf), axis=1)
            ax.plot(seg_t, np.where(np.isfinite(worst), worst, np.nan), color="tab:red", lw=1.6)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_title("pose latency")
    axes[1].set_title("pose lag")
    pace = (run.scenario.get("timing") or {}).get("pace")
    fig.suptitle(_title(run, f"paced team (pace {pace:g})" if isinstance(pace, (int, float)) else "paced team"))
    return fig


MAX_ESTIMATE_PANELS = 48


def _final_a_hat(run):
    fe = run.final_estimates or {}
    if "a_hat" in fe:
        return np.asarray(fe["a_hat"], float)
    a = run.extras.get("a_hat")
    return None if a is None else np.asarray(a, float)[-1]


def fig_estimates(run, res=60):
    a_hat = _final_a_hat(run)
    features = run.basis_features()
    if a_hat is None or features is None:
        return None
    X, Y, inside, _ = fields.raster(run.region, res)
    q = np.column_stack([X[inside], Y[inside]])
    F = features(q)
    fe = run.final_estimates or {}
    a_true = fe.get("a_true")
    constant = float(np.asarray(fe.get("constant", 0.0)).ravel()[0])
    if a_true is not None:
        true_vals = F @ np.asarray(a_true, float).reshape(-1, F.shape[1])[-1] + constant
    else:
        true_vals = np.asarray(run.density(q), float)
    shown = np.arange(run.n) if run.n <= MAX_ESTIMATE_PANELS else \
        np.unique(np.linspace(0, run.n - 1, MAX_ESTIMATE_PANELS).round().astype(int))
    est = F @ a_hat[shown].T + constant                        # (G, shown)
    panels = len(shown) + 1
    cols = int(np.ceil(np.sqrt(panels * 1.4)))
    rows = int(np.ceil(panels / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.9 * cols + 1.2, 1.9 * rows + 0.6),
                             layout="constrained", squeeze=False)
    vmax = max(np.nanmax(true_vals), np.nanmax(est))
    Z = np.full(X.shape, np.nan)
    final, _ = _last_positions(run)
    for k, ax in enumerate(axes.flat):
        ax.set_xticks([])
        ax.set_yticks([])
        if k >= panels:
            ax.set_axis_off()
            continue
        Z[inside] = true_vals if k == 0 else est[:, k - 1]
        im = _image(ax, X, Y, Z, "viridis", vmin=0, vmax=vmax)
        style.draw_region(ax, run.region, holes_hatched=False)
        if k == 0:
            ax.set_title("true", fontsize=9, fontweight="bold")
        else:
            i = shown[k - 1]
            ax.set_title(f"agent {i + 1}", fontsize=8)
            st = style.kind_style(run.kinds[i])
            ax.scatter(*final[i], s=14, marker=st["marker"], c="w", edgecolors="k", linewidths=0.5, zorder=6)
    fig.colorbar(im, ax=axes, shrink=0.6, label="K(q)^T a")
    note = "" if len(shown) == run.n else f" ({len(shown)} of {run.n} agents shown)"
    fig.suptitle(_title(run, "estimated density of every agent") + note)
    return fig


def outside_data(run):
    """(t (K,), distance outside (K, n), time outside (n,), max excursion (n,)) from the best source:
    the controller's excursion monitor (excursions.npz, summary per-agent lists), else the positions."""
    ex = run.artifacts.get("excursions", {})
    if "outside_distance" in ex and np.shape(ex["outside_distance"])[1:] == (run.n,) and len(ex["t"]) > 1:
        t, d = np.asarray(ex["t"], float), np.asarray(ex["outside_distance"], float)
    else:
        t, d = run.t, fields.outside_distance(run.positions, run.region)
    tout = run.summary.get("time_outside_per_agent")
    tout = np.asarray(tout, float) if tout is not None and len(tout) == run.n else fields.time_outside(t, d)
    exc = run.summary.get("max_excursion_per_agent")
    exc = np.asarray(exc, float) if exc is not None and len(exc) == run.n else \
        (np.nanmax(d, axis=0) if len(d) else np.zeros(run.n))
    return t, d, tout, exc


def fig_outside(run):
    t, d, tout, excursion = outside_data(run)
    fig, axes = plt.subplots(1, 3, figsize=(16, 5), layout="constrained",
                             gridspec_kw={"width_ratios": [1, 1, 1]})
    ax = axes[0]
    style.draw_region(ax, run.region)
    style.fit_view(ax, run.region, run.positions)
    style.draw_paths(ax, run.positions, run.kinds, alpha=0.6)
    if d.shape == run.positions.shape[:2]:
        out_pts = run.positions[d > 0]
        if len(out_pts):
            ax.scatter(out_pts[:, 0], out_pts[:, 1], s=3, c="red", zorder=5, label="outside the region")
            ax.legend(loc="upper right", fontsize=8)
    p1, h1 = _last_positions(run)
    style.draw_agents(ax, p1, run.kinds, h1)
    ax.set_title("region, obstacles and paths")
    ax = axes[1]
    x = np.arange(1, run.n + 1)
    colors = [style.kind_style(k)["color"] for k in run.kinds]
    ax.bar(x, tout, color=colors)
    ax.set_xlabel("agent")
    ax.set_ylabel("time outside the region [s]")
    ax2 = ax.twinx()
    ax2.plot(x, excursion, "k.", label="max excursion")
    ax2.set_ylabel("max distance outside")
    top = np.nanmax(excursion) if len(excursion) else 0
    ax2.set_ylim(0, 1.15 * top if top > 0 else 1)
    ax2.legend(loc="upper right", fontsize=8)
    ax.set_title(f"total {np.sum(tout):.3g} s outside, max excursion {top:.3g}")
    if run.n <= 40:
        ax.set_xticks(x)
    ax = axes[2]
    left = np.flatnonzero((np.nan_to_num(d) > 0).any(axis=0)) if len(d) else []
    if len(left):
        ax.add_collection(LineCollection([np.column_stack([t, d[:, i]]) for i in left],
                                         colors=[colors[i] for i in left], linewidths=1))
        ax.set_xlim(t[0], t[-1])
        ax.set_ylim(0, 1.1 * np.nanmax(d))
    else:
        ax.text(0.5, 0.5, "no agent left the region", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance outside the region")
    ax.set_title(f"{len(left)} of {run.n} agents left the region")
    ax.grid(alpha=0.3)
    fig.suptitle(_title(run, "agents outside the region"))
    return fig
