"""The study's HTML report: one self-contained page (figures embedded) with the study, its axes,
the statistics per point, the runs that failed, and every run linked to its run directory."""

import base64
import html
import math
from urllib.parse import quote

from hetcov import contracts as C
from hetcov.viz.report import CSS

EXTRA_CSS = ".num{text-align:right;font-variant-numeric:tabular-nums}.muted{color:#777}"


def fmt(value, digits=4):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _table(header, rows, numeric=()):
    out = ["<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"]
    for row in rows:
        cells = []
        for h, cell in zip(header, row):
            cls = " class='num'" if h in numeric else ""
            cells.append(f"<td{cls}>{cell}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _e(value):
    return html.escape(fmt(value))


def page(study, summary, stats, rows, figures):
    """The report's HTML. `summary`: counts and timing of the study (see runner.outcome);
    `stats` and `rows`: the tables' rows; `figures`: [(file name, png bytes, caption)]."""
    s = summary
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>hetcov study: {html.escape(study.name)}"
             f"</title><style>{CSS}{EXTRA_CSS}</style></head><body>",
             f"<h1>Study {html.escape(study.name)}</h1>",
             f"<p>Study file <code>{html.escape(str(study.file))}</code>, base scenario "
             f"<code>{html.escape(str(study.scenario))}</code>, study directory "
             f"<code>{html.escape(str(study.out))}</code>.</p>",
             f"<p><b>{s['runs']}</b> runs: {s['finished']} finished, {s['failed']} failed, "
             f"{s['pending']} not run. {html.escape(s['timing'])}{html.escape(_total(s))}</p>"]
    parts.append("<h2>Axes</h2>")
    axis_rows = []
    for axis in study.axes:
        target = f"<code>{html.escape(axis.key)}</code>" if axis.key else "(generators)"
        axis_rows.append([html.escape(axis.name), target, html.escape(", ".join(map(str, axis.columns)))])
    reps = study.spec.repetitions
    rep_text = f"{reps.count} per point" + (f", seeds {reps.seed}..{reps.seed + reps.count - 1}" if study.seeded else "")
    if reps.random_starts:
        rep_text += ", random starts"
    axis_rows.append(["repetitions", "", html.escape(rep_text)])
    for g in study.spec.generate:
        args = ", ".join(f"{k}={v}" for k, v in g.args.items())
        axis_rows.append([f"generator {html.escape(g.generator)}", "", html.escape(args)])
    parts.append(_table(["axis", "scenario field", "values"], axis_rows))
    if study.data["set"]:
        parts.append("<p>Fixed for every run: " + ", ".join(
            f"<code>{html.escape(str(k))}={html.escape(str(v))}</code>" for k, v in study.data["set"].items())
            + "</p>")
    parts.append("<h2>Statistics per point</h2><p class='muted'>Over the finished runs (completed or "
                 "converged) of each point; 95 % CI: the confidence interval of the mean (Student's t).</p>")
    axes = study.point_columns
    header = axes + ["field", "runs", "failed", "count", "mean", "std", "95 % CI", "min", "median", "max"]
    stat_rows = []
    for r in stats:
        ci = f"[{fmt(r['ci95_low'])}, {fmt(r['ci95_high'])}]" if r["ci95_low"] is not None else ""
        stat_rows.append([_e(r[a]) for a in axes] + [_e(r["field"]), _e(r["runs"]), _e(r["failed"]),
                                                     _e(r["count"]), _e(r["mean"]), _e(r["std"]),
                                                     html.escape(ci), _e(r["min"]), _e(r["median"]),
                                                     _e(r["max"])])
    parts.append(_table(header, stat_rows, numeric=("runs", "failed", "count", "mean", "std", "min",
                                                    "median", "max")))
    parts.append("<h2>Figures</h2>")
    for name, data, caption in figures:
        b64 = base64.b64encode(data).decode()
        parts.append(f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,{b64}'>"
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    sessions = [x for x in s.get("sessions") or () if x.get("ran")]
    if sessions:
        parts.append("<h2>Sessions</h2><p class='muted'>The sessions that ran something; wall time "
                     "includes starting the workers.</p>")
        parts.append(_table(["started", "ran on", "runs run", "wall time", "interrupted"],
                            [[_e(x.get("started")), _e(x.get("executor") or "-"), _e(x.get("ran")),
                              _e(_seconds(x.get("wall_time_s"))), _e(x.get("interrupted"))]
                             for x in sessions], numeric=("runs run", "wall time")))
    failed = [r for r in rows if r["status"] in ("fault", "error", "interrupted")]
    if failed:
        parts.append("<h2>Runs that did not finish</h2>")
        parts.append(_table(["run", "status", "reason"], [[_link(r["run"]), _e(r["status"]), _e(r["reason"])]
                                                         for r in failed]))
    fields = list(study.spec.fields)
    parts.append("<h2>Runs</h2><details><summary>every run, with a link to its run directory</summary>")
    parts.append(_table(["run", "status"] + fields, [[_link(r["run"]), _e(r["status"])]
                                                     + [_e(r.get(f)) for f in fields] for r in rows],
                        numeric=fields))
    parts.append("</details>")
    parts.append(f"<p><small>Written by <code>hetcov study</code>; the tables are {C.RESULTS_CSV} and "
                 f"{C.STATS_CSV} beside this page.</small></p></body></html>")
    return "\n".join(parts)


def _total(summary):
    sessions = [x for x in summary.get("sessions") or () if x.get("ran")]
    if len(sessions) < 2 and summary["timing"].startswith("This session"):
        return ""
    ran = sum(x["ran"] for x in sessions)
    wall = sum(x.get("wall_time_s") or 0 for x in sessions)
    return f" All sessions: {ran} runs in {wall:.1f} s." if sessions else ""


def _seconds(value):
    return f"{value:.1f} s" if isinstance(value, (int, float)) else None


def _link(run_id):
    href = quote(f"{C.STUDY_RUNS_DIR}/{run_id}/", safe="/=,+-._")
    return f"<a href='{href}'><code>{html.escape(run_id)}</code></a>"
