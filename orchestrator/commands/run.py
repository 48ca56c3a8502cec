"""`hetcov run SCENARIO`: run a scenario into a run directory."""

import sys
from pathlib import Path

from hetcov.contracts import exit_code
from hetcov.errors import HetcovError


def register(sub):
    p = sub.add_parser("run", help="run a scenario (YAML) and write its run directory",
                       description="Run a scenario and write its run directory. The directory must be "
                                   "new or empty; an earlier hetcov run there is replaced only with "
                                   "--force (exactly the files hetcov wrote are removed).")
    p.add_argument("scenario", type=Path)
    p.add_argument("--out", type=Path, help="run directory (default: output.dir of the scenario, "
                                            "runs/<name>); relative to the current directory")
    p.add_argument("--force", action="store_true",
                   help="replace an earlier hetcov run in the run directory (removes only its files)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a scenario field, e.g. --set timing.stop_time=20 (repeatable)")
    p.add_argument("--transport", choices=["inprocess", "zenoh"], help="override transport.kind")
    p.add_argument("--plot", action="store_true", help="write the figures when the run ends")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no result table")
    p.add_argument("--view", action="store_true",
                   help="watch the run in the browser while it runs; afterwards the page shows it "
                        "until Ctrl-C (see hetcov view)")
    p.add_argument("--listen", metavar="HOST:PORT", help="with --view: where the page is served")
    p.add_argument("--stop-on-master-loss", metavar="SECONDS", type=float, nargs="?", const=2.0,
                   help="a paced decentralised zenoh team (timing.pace) stops when its agents have not "
                        "seen this master for SECONDS (default 2); without it they run on to their "
                        "stop time, and `hetcov attach` resumes the record")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.results.manifest import prepare_run_dir
    from hetcov.scenario import load_scenario

    if args.listen and not args.view:
        raise HetcovError("--listen: only with --view")
    if args.stop_on_master_loss is not None and not args.stop_on_master_loss > 0:
        raise HetcovError(f"--stop-on-master-loss: expected a positive number of seconds, got "
                          f"{args.stop_on_master_loss:g}")
    overrides = list(args.overrides)
    if args.transport:
        overrides.append(f"transport.kind={args.transport}")
    scenario = load_scenario(args.scenario, overrides, output_dir=args.out)
    if args.stop_on_master_loss is not None:
        from hetcov.cosim.paced import is_paced_team
        if not is_paced_team(scenario):
            raise HetcovError("--stop-on-master-loss: only for a paced decentralised zenoh team "
                              "(timing.pace, control.architecture: decentralised, transport.kind: zenoh)")
    for warning in scenario.warnings:
        print(f"hetcov: warning: {scenario.source}: {warning}", file=sys.stderr)
    if scenario.control.move != "jump":
        from hetcov.agents.check import check_agents
        check_agents(scenario.agents, scenario.source, instantiate=scenario.transport.kind == "inprocess")
    shown = args.out or _relative(scenario.output_dir)
    prepare_run_dir(shown, scenario.source, args.force, option="--out" if args.out else "run directory")

    from hetcov.cosim.master import run

    if scenario.nonconvex is not None and scenario.nonconvex.partition == "geodesic" and not args.quiet:
        print(f"hetcov: note: geodesic cells are computed on a {scenario.nonconvex.resolution:g} grid "
              "every outer step; the shipped geodesic examples take about 100 s on two cores",
              file=sys.stderr)
    viewer = None
    if args.view:
        from hetcov.view.live import LiveView      # the viewer loads only when asked for
        viewer = LiveView(scenario, args.listen)
    summary = run(scenario, out_dir=scenario.output_dir, progress=not args.quiet and sys.stderr.isatty(),
                  on_step=viewer and viewer.feed, master_loss=args.stop_on_master_loss)
    if not args.quiet:
        print_summary(summary, shown)
    if args.plot and summary["status"] in ("completed", "converged", "interrupted"):
        from hetcov.viz.plots import plot_run
        for path in plot_run(scenario.output_dir):
            if not args.quiet:
                print(f"  figure  {_relative(path)}")
    if summary["status"] == "fault":
        print(f"hetcov: run ended by a fault: {summary['reason']}", file=sys.stderr)
    if viewer is not None:
        viewer.finish(scenario.output_dir, linger=summary["status"] != "interrupted")
    return exit_code(summary)


def _relative(path):
    """`path` as the user would type it: relative to the current directory when it lies inside."""
    path = Path(path)
    if not path.is_absolute():
        return path
    try:
        return path.relative_to(Path.cwd())
    except ValueError:
        return path


def _fmt(value):
    return "-" if value is None else f"{value:.6g}"


def print_summary(summary, out):
    print(f"{summary['name']}: {summary['status']} ({summary['reason']})")
    print(f"  sim time {summary['sim_time']:.6g} s in {summary['steps']} steps, "
          f"{summary['outer_steps']} outer steps, wall {summary['wall_time_s']:.3g} s")
    print(f"  H           {_fmt(summary['cost_initial'])} -> {_fmt(summary['cost_final'])}")
    print(f"  H_centroid  {_fmt(summary['cost_centroid_initial'])} -> "
          f"{_fmt(summary['cost_centroid_final'])}")
    name = summary.get("partition_cost")
    if name and f"{name}_final" in summary:
        print(f"  {name:<11} {_fmt(summary[f'{name}_initial'])} -> {_fmt(summary[f'{name}_final'])}   "
              f"({summary['partition']} cells)")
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
    net = summary.get("network_messages")
    if net:
        age = summary.get("pose_age_mean_s")
        print(f"  network     {net['sent']} messages, {net['lost']} lost, {net['out_of_range']} out of "
              f"range; poses used {_fmt(age) if age is not None else '-'} s old on average")
    print(f"  run directory {out}")
