"""`hetcov run SCENARIO`: run a scenario into a run directory."""

import sys
from pathlib import Path

from hetcov.contracts import exit_code


def register(sub):
    p = sub.add_parser("run", help="run a scenario (YAML) and write its run directory")
    p.add_argument("scenario", type=Path)
    p.add_argument("--out", type=Path, help="run directory (default: output.dir of the scenario)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a scenario field, e.g. --set timing.stop_time=20 (repeatable)")
    p.add_argument("--transport", choices=["inprocess", "zenoh"], help="override transport.kind")
    p.add_argument("--plot", action="store_true", help="write the figures when the run ends")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no result table")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.agents.check import check_agents
    from hetcov.cosim.master import run
    from hetcov.scenario import load_scenario
    from hetcov.viz.plots import plot_run

    overrides = list(args.overrides)
    if args.transport:
        overrides.append(f"transport.kind={args.transport}")
    scenario = load_scenario(args.scenario, overrides)
    for warning in scenario.warnings:
        print(f"hetcov: warning: {scenario.source}: {warning}", file=sys.stderr)
    if scenario.control.move != "jump":
        check_agents(scenario.agents, scenario.source, instantiate=scenario.transport.kind == "inprocess")
    out = args.out or scenario.output_dir
    summary = run(scenario, out_dir=out, progress=not args.quiet and sys.stderr.isatty())
    if not args.quiet:
        print_summary(summary, out)
    if args.plot and summary["status"] in ("completed", "converged", "interrupted"):
        for path in plot_run(out):
            if not args.quiet:
                print(f"  figure  {path}")
    if summary["status"] == "fault":
        print(f"hetcov: run ended by a fault: {summary['reason']}", file=sys.stderr)
    return exit_code(summary)


def _fmt(value):
    return "-" if value is None else f"{value:.6g}"


def print_summary(summary, out):
    print(f"{summary['name']}: {summary['status']} ({summary['reason']})")
    print(f"  sim time {summary['sim_time']:.6g} s in {summary['steps']} steps, "
          f"{summary['outer_steps']} outer steps, wall {summary['wall_time_s']:.3g} s")
    print(f"  H           {_fmt(summary['cost_initial'])} -> {_fmt(summary['cost_final'])}")
    print(f"  H_centroid  {_fmt(summary['cost_centroid_initial'])} -> "
          f"{_fmt(summary['cost_centroid_final'])}")
    if summary.get("agents_lost"):
        lost = ", ".join(f"{a['id']} at t={a['time']:.6g}" for a in summary["agents_lost"])
        print(f"  agents lost {lost}")
    if summary.get("agents_joined"):
        joined = ", ".join(f"{a['id']} at t={a['time']:.6g}" for a in summary["agents_joined"])
        print(f"  agents joined {joined}")
    for entry in summary.get("agents_refused", ()):
        print(f"  agent {entry['id']} refused: {entry['reason']}")
    if summary.get("dropped_messages"):
        by_type = summary.get("transport", {}).get("dropped_by_type", {})
        detail = ", ".join(f"{name} {count}" for name, count in by_type.items())
        print(f"  dropped messages {summary['dropped_messages']}" + (f" ({detail})" if detail else ""))
    print(f"  run directory {out}")
