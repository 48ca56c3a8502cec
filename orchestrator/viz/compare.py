"""Several runs side by side: overlaid cost curves and one table of their summaries."""

import csv
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hetcov.control.partition import time_cost, time_within  # noqa: E402
from hetcov.errors import HetcovError, writing  # noqa: E402

from . import style  # noqa: E402
from .rundata import load_run  # noqa: E402

SHORT = {"single_integrator": "SI", "double_integrator": "DI", "unicycle": "uni"}
COLUMNS = ("run", "status", "agents", "kinds", "sim_time", "outer_steps", "cost_initial", "cost_final",
           "reduction_%", "cost_centroid_initial", "cost_centroid_final", "H_within_5%_s", "partition",
           "cost_time_final", "cost_time_within_5%_s", "converged", "wall_time_s",
           "agents_lost", "parameter_error_final", "time_outside", "architecture", "network",
           "pose_age_mean_s", "cell_error_final")


def _value(summary, key, series, index):
    """The summary's number, else the series' sample (interrupted runs have no summary)."""
    v = summary.get(key)
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    return float(series[index]) if len(series) else float("nan")


def summary_row(run):
    s = run.summary
    H0 = _value(s, "cost_initial", run.H, 0)
    H1 = _value(s, "cost_final", run.H, -1)
    Hc0 = _value(s, "cost_centroid_initial", run.H_centroid, 0)
    Hc1 = _value(s, "cost_centroid_final", run.H_centroid, -1)
    kinds, counts = np.unique(np.asarray(run.kinds).astype(str), return_counts=True)
    err = s.get("parameter_error_final") if isinstance(s.get("parameter_error_final"), (int, float)) else None
    if err is None and "param_error" in run.extras and len(run.extras["param_error"]):
        err = float(run.extras["param_error"][-1])
    tout = s.get("time_outside")
    if isinstance(tout, list):
        tout = float(np.sum(tout))
    t95 = time_within(run.outer_t, run.H) if len(run.outer_t) else None
    return {"run": run.name, "status": run.status, "agents": run.n,
            "kinds": " + ".join(f"{c} {SHORT.get(k, k)}" for k, c in zip(kinds, counts)),
            "sim_time": s.get("sim_time", float(run.t[-1])), "outer_steps": s.get("outer_steps", len(run.outer_t)),
            "cost_initial": H0, "cost_final": H1,
            "reduction_%": 100.0 * (1 - H1 / H0) if H0 and np.isfinite(H0) else float("nan"),
            "cost_centroid_initial": Hc0, "cost_centroid_final": Hc1,
            "H_within_5%_s": "" if t95 is None else t95, "partition": run.partition,
            **_time_cost(run),
            "converged": s.get("converged", ""), "wall_time_s": s.get("wall_time_s", ""),
            "agents_lost": len(s.get("agents_lost", []) or []),
            "parameter_error_final": "" if err is None else err, "time_outside": "" if tout is None else tout,
            **_network(run)}


def _network(run):
    """The architecture, the network model in words, and what was heard (runs with a network model)."""
    arch = (run.scenario.get("control") or {}).get("architecture") or "centralised"
    net = run.scenario.get("network") or {}
    words = ", ".join(f"{k} {net[k]:g}" for k in ("range", "loss", "delay", "jitter")
                      if isinstance(net.get(k), (int, float)) and net.get(k))
    s = run.summary
    return {"architecture": arch, "network": words or ("perfect" if arch == "decentralised" else ""),
            "pose_age_mean_s": s.get("pose_age_mean_s", "") if s.get("pose_age_mean_s") is not None else "",
            "cell_error_final": s.get("cell_error_final", "") if s.get("cell_error_final") is not None else ""}


def _speeds(run):
    """(n,) every agent's capability.speed from the resolved scenario, or None."""
    out = []
    for g in run.scenario.get("agents") or []:
        speed = (g.get("capability") or {}).get("speed")
        if speed is None:
            return None
        out += [float(speed)] * int(g.get("count") or 0)
    return np.array(out) if len(out) == run.n else None


def _time_cost(run):
    """The weighted-time cost of the final positions (and when it came within 5 % of its final
    value, where the run recorded it), for runs whose agents' speeds differ; else blanks."""
    v = _speeds(run)
    if v is None or np.ptp(v) == 0:
        return {"cost_time_final": "", "cost_time_within_5%_s": ""}
    final = run.summary.get("cost_time_final")
    if not isinstance(final, (int, float)):
        p, _ = _final_positions(run)
        ok = np.isfinite(p).all(axis=1)
        final = time_cost(p[ok], v[ok], run._region_obj, run.density)
    within = run.summary.get("cost_time_t95_s")
    return {"cost_time_final": float(final), "cost_time_within_5%_s": "" if within is None else within}


def _final_positions(run):
    P = run.positions
    alive = run.alive[-1] if len(run.alive) else np.ones(run.n, bool)
    return np.where(alive[:, None], P[-1], np.nan), alive


def _cell(v):
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def format_table(rows, columns=None):
    cols = list(columns) if columns else [c for c in COLUMNS if any(r[c] != "" for r in rows)]
    cells = [[_cell(r[c]) for c in cols] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    lines = ["| " + " | ".join(c.ljust(w) for c, w in zip(cols, widths)) + " |",
             "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    lines += ["| " + " | ".join(v.ljust(w) for v, w in zip(row, widths)) + " |" for row in cells]
    return "\n".join(lines)


def compare_runs(run_dirs, out_dir=None, columns=None):
    """Returns (table text, written paths): compare_cost.png [, compare_param_error.png],
    compare.csv and compare.md in `out_dir` (default: `compare/` beside the first run). `columns`
    (names, or one comma-separated string) limits the printed table and compare.md."""
    if not run_dirs:
        raise HetcovError("compare: give at least one run directory")
    if isinstance(columns, str):
        columns = [c.strip() for c in columns.split(",") if c.strip()]
    unknown = [c for c in columns or () if c not in COLUMNS]
    if unknown:
        raise HetcovError(f"compare: unknown column {unknown[0]!r} (expected some of {', '.join(COLUMNS)})")
    runs = [load_run(d) for d in run_dirs]
    out = Path(out_dir) if out_dir is not None else _beside(run_dirs[0]) / "compare"
    labels = _unique_labels(runs)
    rows = [summary_row(r) | {"run": lab} for r, lab in zip(runs, labels)]
    if all(r["partition"] == "voronoi" for r in rows):
        for r in rows:
            r["partition"] = ""
    with writing(out, "; write elsewhere with --out DIR"):
        out.mkdir(parents=True, exist_ok=True)
        written = _figures(runs, labels, out)
        with open(out / "compare.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            w.writerows(rows)
        text = format_table(rows, columns)
        (out / "compare.md").write_text(text + "\n")
    return text, written + [out / "compare.csv", out / "compare.md"]


def _beside(run_dir):
    """The folder that holds `run_dir`, as a path relative to the current directory."""
    return Path(os.path.relpath(os.path.dirname(os.path.abspath(run_dir))))


def _figures(runs, labels, out):
    written = []
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), layout="constrained")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    positive = True
    for j, (run, lab) in enumerate(zip(runs, labels)):
        c = colors[j % len(colors)]
        axes[0].plot(run.outer_t, run.H, color=c, label=f"{lab}: H")
        axes[0].plot(run.outer_t, run.H_centroid, color=c, ls="--", label=f"{lab}: H_centroid")
        axes[1].plot(np.arange(len(run.outer_t)), run.H_centroid, color=c, label=lab)
        positive &= bool(np.all(run.H > 0)) and bool(np.all(run.H_centroid > 0))
    for ax, xl in zip(axes, ("time [s]", "outer iteration")):
        ax.set_xlabel(xl)
        ax.set_ylabel("coverage cost")
        ax.grid(alpha=0.3)
        if positive:
            ax.set_yscale("log")
        ax.legend(fontsize=7)
    axes[0].set_title("H (solid) and H_centroid (dashed) against time")
    axes[1].set_title("H_centroid against outer iteration")
    p = out / "compare_cost.png"
    fig.savefig(p, dpi=style.DPI)
    plt.close(fig)
    written.append(p)
    adaptive = [(r, lab) for r, lab in zip(runs, labels) if "param_error" in r.extras]
    if adaptive:
        fig, ax = plt.subplots(figsize=(7, 4.4), layout="constrained")
        for r, lab in adaptive:
            e = r.extras["param_error"]
            ax.plot(r.outer_t if len(r.outer_t) == len(e) else np.arange(len(e)), e, label=lab)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("average parameter error")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        p = out / "compare_param_error.png"
        fig.savefig(p, dpi=style.DPI)
        plt.close(fig)
        written.append(p)
    return written


def _unique_labels(runs):
    labels = [r.name for r in runs]
    if len(set(labels)) < len(labels):
        labels = [f"{r.name} ({r.path.name})" for r in runs]
    if len(set(labels)) < len(labels):
        labels = [str(r.path) for r in runs]
    return labels
