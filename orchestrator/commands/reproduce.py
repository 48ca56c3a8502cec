"""`hetcov reproduce`: the thesis' Chapters 3, 4 and 5 side by side: the thesis' numbers, a faithful
reproduction of its own code, and hetcov's exact co-simulation (its unicycles as the thesis' equations
state them, and as its Simulink model ran them)."""

import json
import sys
import textwrap
from pathlib import Path

from ..configs import CONFIGS_DIR
from ..errors import HetcovError

CONFIGS = CONFIGS_DIR / "thesis"
CHAPTERS = (3, 4, 5)
SIMULINK = ("control.agent_models=simulink",)


def register(sub):
    p = sub.add_parser("reproduce", help="the thesis' Chapters 3-5 beside a faithful reproduction of its "
                       "code and hetcov's co-simulation (see docs/thesis.md)")
    p.add_argument("--json", type=Path, metavar="FILE", help="also write the rows as JSON")
    p.add_argument("--no-exact", action="store_true",
                   help="skip the exact co-simulation columns (the thesis and its code only)")
    p.add_argument("--chapters", type=int, nargs="+", choices=CHAPTERS, default=list(CHAPTERS),
                   metavar="N", help="chapters to run (default: 3 4 5)")
    p.add_argument("--configs", type=Path, default=CONFIGS,
                   help=f"folder of the thesis scenarios (default {CONFIGS})")
    p.set_defaults(func=main)


def _say(text):
    print(f"hetcov: {text}", file=sys.stderr, flush=True)


def _scenario(configs, name):
    path = configs / f"{name}.yaml"
    if not path.is_file():
        raise HetcovError(f"{path}: no such file (the thesis scenarios; see --configs)")
    return path


def cosimulate(path, overrides=()):
    """Run one scenario (no run directory) and return its summary."""
    # loaded when the command runs: see hetcov.commands
    from hetcov.cosim.master import run
    from hetcov.scenario import load_scenario
    summary = run(load_scenario(path, list(overrides)), out_dir=None, progress=False)
    if summary.get("status") not in ("converged", "completed"):
        _say(f"{path.stem}: {summary.get('status')}: {summary.get('reason')}")
    return summary


def _run_info(s):
    return {"status": s.get("status"), "sim_time": s.get("sim_time"), "wall_time_s": s.get("wall_time_s")}


# ---- Chapter 3: H_centroid ---------------------------------------------------------------------
def chapter3(configs, exact):
    # loaded when the command runs: see hetcov.commands
    from hetcov.reproduce.thesis_grid import CASES, run_case
    rows = []
    for case in CASES:
        grid = run_case(case)
        row = {"chapter": 3, "case": case.name, "scenario": case.scenario, "quantity": "H_centroid",
               "thesis": {"initial": case.initial, "final": case.final},
               "faithful": {"initial": grid.initial, "final": grid.final, "iterations": grid.iterations},
               "exact": None, "exact_simulink": None}
        if exact:
            path = _scenario(configs, case.scenario)
            for key, extra in (("exact", ()), ("exact_simulink", SIMULINK)):
                _say(f"co-simulating {case.scenario}{' (Simulink models)' if extra else ''} ...")
                s = cosimulate(path, extra)
                row[key] = {"initial": s["cost_centroid_initial"], "final": s["cost_centroid_final"],
                            **_run_info(s)}
        rows.append(row)
    return rows


# ---- Chapter 4: the cost reduction ------------------------------------------------------------
def _reduction(initial, final):
    return None if initial is None or final is None else 100.0 * (1.0 - final / initial)


def chapter4(configs, exact):
    # loaded when the command runs: see hetcov.commands
    from hetcov.reproduce.thesis_adaptive import CASES, run_case
    rows = []
    for case in CASES:
        _say(f"the thesis' adaptive iteration, {case.start} start ...")
        it = run_case(case.name)
        row = {"chapter": 4, "case": case.name, "scenario": case.scenario,
               "quantity": "cost reduction %, the true density at the estimated centroids",
               "thesis": {"reduction": case.reduction},
               "faithful": {"reduction": it.reduction, "initial": float(it.normalised_costs[0]),
                            "final": float(it.normalised_costs[-1]), "iterations": len(it.costs),
                            "parameter_error_initial": float(it.param_error[0]),
                            "parameter_error_final": float(it.param_error[-1])},
               "exact": None, "exact_simulink": None}
        if exact:
            path = _scenario(configs, case.scenario)
            for key, extra in (("exact", ()), ("exact_simulink", SIMULINK)):
                _say(f"co-simulating {case.scenario}{' (Simulink models)' if extra else ''} ...")
                s = cosimulate(path, extra)
                row[key] = {"reduction": _reduction(s["cost_estimated_initial"], s["cost_estimated_final"]),
                            "initial": s["cost_estimated_initial"], "final": s["cost_estimated_final"],
                            "parameter_error_initial": s["parameter_error_initial"],
                            "parameter_error_final": s["parameter_error_final"], **_run_info(s)}
        rows.append(row)
    return rows


# ---- Chapter 5: time outside the region ---------------------------------------------------------
def _outside(s):
    per = s.get("time_outside_per_agent") or []
    return {"time_outside": s["time_outside"], "max_excursion": s["max_excursion"],
            "agents_outside": [i for i, v in enumerate(per) if v > 0],
            "cost_final": s["cost_centroid_final"], **_run_info(s)}


def chapter5(configs, exact):
    # loaded when the command runs: see hetcov.commands
    from hetcov.reproduce.thesis_nonconvex import CASES, THESIS_CODE
    rows = []
    for case in CASES:
        path = _scenario(configs, case.scenario)
        _say(f"the thesis' code on {case.scenario} (grid, Simulink paths) ...")
        row = {"chapter": 5, "case": case.name, "scenario": case.scenario,
               "quantity": "time outside the region (s, all agents) and deepest excursion (m)",
               "thesis": {"claim": case.claim, "time_outside": case.time_outside},
               "faithful": _outside(cosimulate(path, THESIS_CODE)),
               "exact": None, "exact_simulink": None}
        if exact:
            for key, extra in (("exact", ()), ("exact_simulink", SIMULINK)):
                _say(f"co-simulating {case.scenario}{' (Simulink models)' if extra else ''} ...")
                row[key] = _outside(cosimulate(path, extra))
        rows.append(row)
    return rows


# ---- the table ----------------------------------------------------------------------------------
def _num(v, fmt="{:.5g}", width=9):
    return f"{'-':>{width}}" if v is None else f"{fmt.format(v):>{width}}"


def _rel(v, ref):
    return f"{'':>8}" if v is None or ref in (None, 0) else f"{100 * (v - ref) / ref:>+7.2f}%"


def _pair(d, ref, width=9):
    if d is None:
        return f"{'':>{2 * width + 8}}"
    return f"{_num(d['initial'], width=width)}{_num(d['final'], width=width)}{_rel(d['final'], ref)}"


def _table3(rows):
    w = 9
    col = 2 * w + 8
    lines = ["Chapter 3: H_centroid initial -> final (d: final against the thesis)",
             f"{'':<16}{'thesis':^{2 * w}}  {'thesis code (grid)':^{col}}{'exact co-simulation':^{col}}"
             f"{'exact, Simulink models':^{col}}",
             f"{'case':<16}" + f"{'initial':>{w}}{'final':>{w}}  " +
             f"{'initial':>{w}}{'final':>{w}}{'d':>8}" * 3]
    for r in rows:
        t = r["thesis"]
        lines.append(f"{r['case']:<16}{_num(t['initial'], width=w)}{_num(t['final'], width=w)}  "
                     f"{_pair(r['faithful'], t['final'])}{_pair(r['exact'], t['final'])}"
                     f"{_pair(r['exact_simulink'], t['final'])}")
    return lines


def _red(d):
    if d is None:
        return f"{'':>26}"
    return f"{d['reduction']:>7.2f}% ({d['initial']:.4g} -> {d['final']:.4g})".rjust(26)


def _table4(rows):
    lines = ["Chapter 4: cost reduction (the true density at the agents' estimated centroids)",
             f"{'case':<16}{'thesis':>8}{'thesis code (iteration)':>26}{'exact co-simulation':>26}"
             f"{'exact, Simulink models':>26}"]
    for r in rows:
        lines.append(f"{r['case']:<16}{r['thesis']['reduction']:>7.1f}%{_red(r['faithful'])}"
                     f"{_red(r['exact'])}{_red(r['exact_simulink'])}")
    return lines


def _out(d):
    if d is None:
        return f"{'':>22}"
    return f"{d['time_outside']:.4g} s / {d['max_excursion']:.3g} m".rjust(22)


def _table5(rows):
    lines = ["Chapter 5 (notch, unit-square start): time outside the region (all agents) / deepest excursion",
             f"{'case':<12}{'thesis':>30}{'thesis code (grid, paths)':>28}{'exact co-simulation':>22}"
             f"{'exact, Simulink models':>24}"]
    for r in rows:
        lines.append(f"{r['case']:<12}{r['thesis']['claim']:>30}{_out(r['faithful']):>28}"
                     f"{_out(r['exact'])}{_out(r['exact_simulink']):>24}")
    return lines


NOTES = {
    3: "thesis code: the node-grid Lloyd iteration of its script; exact: exact cells, every agent an FMU",
    4: "thesis code: its discrete adaptive iteration, bugs kept (costs for a density of total 1); exact: "
       "the continuous law with the gains derived in hetcov.control.adaptive",
    5: "thesis code: its grid iteration with every move drawn by the Simulink models (seconds of those "
       "paths); exact: exact cells and the exact distance D",
}


def format_table(rows):
    chapters = {3: _table3, 4: _table4, 5: _table5}
    blocks = []
    for ch, render in chapters.items():
        mine = [r for r in rows if r["chapter"] == ch]
        if mine:
            notes = textwrap.wrap(NOTES[ch], 100)
            blocks.append("\n".join(line.rstrip() for line in render(mine) + notes))
    blocks.append("\n".join(textwrap.wrap(
        "scenarios: configs/thesis/; the Simulink models: --set control.agent_models=simulink; the "
        "conventions and where hetcov differs from the thesis: docs/thesis.md", 100)))
    return "\n\n".join(blocks)


def main(args):
    exact = not args.no_exact
    rows = []
    for ch, build in ((3, chapter3), (4, chapter4), (5, chapter5)):
        if ch in args.chapters:
            rows += build(args.configs, exact)
    print(format_table(rows))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0
