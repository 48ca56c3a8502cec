"""`hetcov reproduce`: the thesis' Chapter 3 costs, our grid reproduction and our exact co-simulation."""

import json
import sys
from pathlib import Path

from ..configs import CONFIGS_DIR
from ..errors import HetcovError

CONFIGS = CONFIGS_DIR / "thesis"


def register(sub):
    p = sub.add_parser("reproduce", help="reproduce the thesis' Chapter 3 costs (see docs/thesis.md)")
    p.add_argument("--json", type=Path, metavar="FILE", help="also write the table as JSON")
    p.add_argument("--no-exact", action="store_true",
                   help="skip the exact co-simulation column (grid reproduction only)")
    p.add_argument("--configs", type=Path, default=CONFIGS,
                   help=f"folder of the thesis scenarios (default {CONFIGS})")
    p.set_defaults(func=main)


def grid_rows():
    # loaded when the command runs: see hetcov.commands
    from hetcov.reproduce.thesis_grid import CASES, run_case
    rows = []
    for case in CASES:
        result = run_case(case)
        rows.append({"case": case.name, "thesis_initial": case.initial, "thesis_final": case.final,
                     "grid_initial": result.initial, "grid_final": result.final,
                     "grid_iterations": result.iterations,
                     "exact_initial": None, "exact_final": None, "scenario": case.scenario})
    return rows


def exact_costs(scenario_path):
    """H_centroid before and after the exact co-simulation of one thesis scenario."""
    # loaded when the command runs: see hetcov.commands
    from hetcov.cosim.master import run
    from hetcov.scenario import load_scenario
    summary = run(load_scenario(scenario_path), out_dir=None, progress=False)
    return summary["cost_centroid_initial"], summary["cost_centroid_final"], summary


def _f(v, width=9):
    return f"{'-':>{width}}" if v is None else f"{v:>{width}.5g}"


def _pct(v, ref):
    return f"{'':>8}" if v is None else f"{100 * (v - ref) / ref:>+7.2f}%"


def format_table(rows):
    head = (f"{'':<16}{'thesis':^20}  {'grid reproduction':^36}  {'exact co-simulation':^30}\n"
            f"{'case':<16}{'initial':>10}{'final':>10}  {'initial':>10}{'d':>8}{'final':>10}{'d':>8}"
            f"  {'initial':>10}{'final':>10}{'d':>10}")
    lines = [head]
    for r in rows:
        exact_d = _pct(r["exact_final"], r["thesis_final"]) if r["exact_final"] is not None else ""
        lines.append(f"{r['case']:<16}{_f(r['thesis_initial'], 10)}{_f(r['thesis_final'], 10)}  "
                     f"{_f(r['grid_initial'], 10)}{_pct(r['grid_initial'], r['thesis_initial'])}"
                     f"{_f(r['grid_final'], 10)}{_pct(r['grid_final'], r['thesis_final'])}"
                     f"  {_f(r['exact_initial'], 10)}{_f(r['exact_final'], 10)}{exact_d:>10}")
    lines.append("costs are H_centroid (the cost at the cells' centroids); d = relative difference to the thesis")
    lines.append("grid = the thesis' discrete Lloyd iteration; exact = exact cells, every agent an FMU "
                 "(configs/thesis/ch3_*.yaml; uniform_unit runs setting B)")
    return "\n".join(line.rstrip() for line in lines)


def main(args):
    rows = grid_rows()
    if not args.no_exact:
        for row in rows:
            path = args.configs / f"{row['scenario']}.yaml"
            if not path.is_file():
                raise HetcovError(f"{path}: no such file (the thesis scenarios; see --configs)")
            print(f"hetcov: co-simulating {row['scenario']} ...", file=sys.stderr, flush=True)
            row["exact_initial"], row["exact_final"], summary = exact_costs(path)
            row["exact_status"] = summary.get("status")
            row["exact_wall_time_s"] = summary.get("wall_time_s")
            if summary.get("status") not in ("converged", "completed"):
                print(f"hetcov: {row['scenario']}: {summary.get('status')}: {summary.get('reason')}",
                      file=sys.stderr)
    print(format_table(rows))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0
