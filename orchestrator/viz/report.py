"""One self-contained HTML page per run: scenario, summary table, every figure (base64 PNG)."""

import base64
import html
import json
import tempfile
from pathlib import Path

from hetcov.contracts import REPORT_FILE, SCENARIO_FILE
from hetcov.errors import writing
from hetcov.results.manifest import record

from .plots import plot_run
from .rundata import RunData, load_run

CAPTIONS = {
    "density": "Importance density, 3D and 2D views.",
    "positions": "Initial positions (left) and final positions with paths (right), Voronoi cells drawn; "
                 "markers: circle single integrator, square double integrator, triangle unicycle (arrow: heading).",
    "cost_map": "Distribution of the cost ||q - p_i||² φ(q) over the region, initial (left) and final (right).",
    "cost_vs_time": "Coverage cost against time.",
    "cost_vs_iteration": "Coverage cost against outer iteration.",
    "parameter_error": "Coverage cost and average parameter error (1/n) Σ ||â_i − a||.",
    "estimated_densities": "The true density and every agent's final estimate, on one colour scale.",
    "outside": "Region with its obstacles, paths (red: outside the region) and each agent's time outside.",
}

CSS = """body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left;
font-size:0.9em}th{background:#f3f3f3}figure{margin:1.5em 0}img{max-width:100%;border:1px solid #eee}
pre{background:#f7f7f7;padding:1em;overflow:auto;font-size:0.85em}figcaption{color:#555;font-size:0.9em}
.status-completed,.status-converged{color:#1a7f37}.status-fault,.status-interrupted{color:#b3261e}"""


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def _table(rows, header=None):
    out = ["<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>")
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in r) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def write_report(run_dir, out=None, animation=None) -> Path:
    """Write RUN/report.html (or `out`). A report inside the run directory (re)makes the figures
    in RUN/plots first; one written elsewhere draws them in a temporary folder (the page embeds
    them), so a read-only run directory can be reported elsewhere."""
    run = run_dir if isinstance(run_dir, RunData) else load_run(run_dir)
    out = Path(out) if out is not None else run.path / REPORT_FILE
    hint = "; write the report elsewhere with --out FILE"
    if out.resolve().is_relative_to(run.path.resolve()):
        with writing(run.path, hint):
            page = _page(run, plot_run(run), animation)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            page = _page(run, plot_run(run, tmp), animation)
    with writing(out, hint):
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(page)
        record(run.path, out)
    return out


def _page(run, figures, animation):
    s = run.summary
    status = html.escape(str(run.status))
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>hetcov: {html.escape(run.name)}</title>",
             f"<style>{CSS}</style></head><body>",
             f"<h1>{html.escape(run.name)}</h1>",
             f"<p>Run directory <code>{html.escape(str(run.path.resolve()))}</code> — status "
             f"<b class='status-{status}'>{status}</b>"
             + (f" ({html.escape(str(s.get('reason')))})" if s.get("reason") else "")
             + f"; {run.n} agents; data from {'timeseries.npz' if run.source == 'npz' else 'the CSV files'}.</p>",
             "<h2>Summary</h2>"]
    scalars = [(k, v) for k, v in s.items() if not isinstance(v, (list, dict))]
    if not scalars:
        scalars = [("cost_initial", float(run.H[0]) if len(run.H) else "n/a"),
                   ("cost_final", float(run.H[-1]) if len(run.H) else "n/a"), ("sim_time", float(run.t[-1]))]
    parts.append(_table(scalars, ["quantity", "value"]))
    lost = {int(a["id"]): a.get("time") for a in s.get("agents_lost", []) if "id" in a}
    agents = s.get("agents") or [{"id": int(i), "kind": str(k), "final_position": None}
                                 for i, k in zip(run.ids, run.kinds)]
    rows = [(int(a["id"]) + 1, a.get("kind", ""), _fmt([round(x, 4) for x in a["final_position"]])
             if a.get("final_position") else "", _fmt(lost[int(a["id"])]) if int(a["id"]) in lost else "")
            for a in agents]
    parts.append("<details><summary>Agents</summary>" + _table(rows, ["agent", "kind", "final position",
                                                                      "lost at t"]) + "</details>")
    parts.append("<h2>Figures</h2>")
    for path in figures:
        data = base64.b64encode(path.read_bytes()).decode()
        cap = CAPTIONS.get(path.stem, path.stem)
        parts.append(f"<figure><img alt='{html.escape(path.stem)}' src='data:image/png;base64,{data}'>"
                     f"<figcaption>{html.escape(cap)}</figcaption></figure>")
    if animation is not None and Path(animation).is_file():
        data = base64.b64encode(Path(animation).read_bytes()).decode()
        parts.append(f"<figure><img alt='animation' src='data:image/gif;base64,{data}'>"
                     "<figcaption>Cells and agents moving.</figcaption></figure>")
    if run.events:
        ev = run.events if len(run.events) <= 200 else run.events[:100] + run.events[-100:]
        parts.append("<h2>Events</h2>" + _table([(e.get("t", ""), e.get("event", ""),
                                                   json.dumps({k: v for k, v in e.items() if k not in ("t", "event")}))
                                                  for e in ev], ["t", "event", "details"]))
    scenario = (run.path / SCENARIO_FILE).read_text()
    parts.append(f"<h2>Scenario</h2><pre>{html.escape(scenario)}</pre>")
    parts.append("<p><small>Written by <code>hetcov report</code>.</small></p></body></html>")
    return "\n".join(parts)
