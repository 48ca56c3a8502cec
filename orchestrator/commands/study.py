"""`hetcov study STUDY.yaml`: many runs of a scenario over axes and repetitions, their statistics
and figures; in parallel on this machine or on a Dask cluster; resumable."""

import sys
from pathlib import Path


def register(sub):
    p = sub.add_parser("study", help="run a study: a scenario over axes and repetitions, with statistics "
                                     "and figures",
                       description="Run every run of a study (docs/studies.md) into its study directory, "
                                   "each an ordinary run directory, then write results.csv, stats.csv, "
                                   "figures/ and report.html. Runs done earlier are skipped: rerun the "
                                   "same command to resume an interrupted study.")
    p.add_argument("study", type=Path)
    p.add_argument("--out", type=Path, help="study directory (default studies/<name>); relative to the "
                                            "current directory")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes on this machine (default: one per core; 1: in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (hetcov installed on "
                        "every worker, the study directory on a file system they share)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a field of the base scenario in every run (repeatable)")
    p.add_argument("--skip", action="append", default=[], metavar="AXIS=LABEL[,LABEL]",
                   help="leave these points out of this session, e.g. --skip partition=geodesic")
    p.add_argument("--retry", action="store_true", help="run again the runs that ended with a fault")
    p.add_argument("--force", action="store_true",
                   help="run again the runs made from another scenario (the study or its base scenario "
                        "changed since)")
    p.add_argument("--plan", action="store_true", help="check the study and list its runs; run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no table")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    if args.plan:
        return _plan(args)
    from hetcov.study.runner import run_study

    outcome = run_study(args.study, args.out, args.workers, args.scheduler, force=args.force,
                        retry=args.retry, skip=args.skip, overrides=args.overrides,
                        progress=not args.quiet and sys.stderr.isatty(),
                        say=(lambda text: None) if args.quiet else None)
    if not args.quiet:
        print_outcome(outcome, args.out)
    if outcome.interrupted:
        print(f"hetcov: interrupted: {outcome.finished} of {outcome.runs} runs done; run the same "
              "command again to resume", file=sys.stderr)
    elif outcome.failed:
        print(f"hetcov: {outcome.failed} of {outcome.runs} runs failed; their reasons are in results.csv "
              "and report.html", file=sys.stderr)
    return outcome.exit_code


def _plan(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.study.load import load_study
    from hetcov.study.runner import skip_runs, relative

    study = load_study(args.study, args.out, args.overrides)
    runs = skip_runs(study, args.skip)
    points = len(dict.fromkeys(p.run.point_id for p in runs))
    print(f"{study.name}: {len(runs)} runs ({points} points x {study.spec.repetitions.count} "
          f"repetitions) of {relative(study.scenario)} into {args.out or relative(study.out)}")
    for axis in study.axes:
        target = axis.key or "generators"
        print(f"  {axis.name} ({target}): {', '.join(map(str, axis.columns))}")
    for planned in runs[:5]:
        print(f"  {planned.run.id}: {' '.join(planned.run.overrides)}")
    if len(runs) > 5:
        print(f"  ... ({len(runs) - 5} more; plan.csv in the study directory lists them all)")
    return 0


def fmt(value):
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def cell(stat):
    """One field of one point: the mean and its 95 % interval (the value itself for one run); the
    number of runs when fewer than the point's finished runs have the field."""
    if not stat["count"]:
        return f"- (none of {stat['runs']})" if stat["runs"] else "-"
    text = fmt(stat["mean"]) if stat["count"] == 1 else \
        f"{fmt(stat['mean'])} [{fmt(stat['ci95_low'])}, {fmt(stat['ci95_high'])}]"
    return text + (f" ({stat['count']} of {stat['runs']})" if stat["count"] != stat["runs"] else "")


def stats_table(outcome):
    """The statistics as aligned text: one line per point, one column per field."""
    study = outcome.study
    axes, fields = study.point_columns, list(study.spec.fields)
    points = {}
    for r in outcome.stats:
        points.setdefault(tuple(r[a] for a in axes), {})[r["field"]] = r
    header = axes + ["runs"] + fields
    lines = []
    for key, stats in points.items():
        first = stats[fields[0]]
        runs = f"{first['runs']}" + (f" ({first['failed']} failed)" if first["failed"] else "")
        lines.append([fmt(v) for v in key] + [runs] + [cell(stats[f]) for f in fields])
    widths = [max(len(row[i]) for row in [header] + lines) for i in range(len(header))]
    return ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in [header] + lines]


def print_outcome(outcome, out):
    # loaded when the command runs: see hetcov.commands
    from hetcov.study.runner import relative

    study = outcome.study
    print(f"{study.name}: {outcome.finished} of {outcome.runs} runs finished"
          + (f", {outcome.failed} failed" if outcome.failed else "")
          + (f", {outcome.pending} not run" if outcome.pending else "")
          + (f" ({outcome.done_before} done before)" if outcome.done_before else ""))
    print(f"  {outcome.timing()}")
    print("  mean [95 % confidence interval] over the finished runs of each point:")
    for line in stats_table(outcome):
        print(f"    {line}")
    print(f"  study directory {out or relative(study.out)} (results.csv, stats.csv, figures/, report.html)")
