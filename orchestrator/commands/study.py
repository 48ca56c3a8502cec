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
    from hetcov.study.load import load_study
    from hetcov.study.runner import _skip, _relative

    study = load_study(args.study, args.out, args.overrides)
    runs = _skip(study, args.skip)
    points = len(dict.fromkeys(p.run.point_id for p in runs))
    print(f"{study.name}: {len(runs)} runs ({points} points x {study.spec.repetitions.count} "
          f"repetitions) of {_relative(study.scenario)} into {args.out or _relative(study.out)}")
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


def stats_table(outcome):
    """The statistics as aligned text: one line per point and field."""
    study = outcome.study
    axes = study.point_columns
    header = axes + ["field", "n", "mean", "95% CI", "median", "min", "max"]
    lines = []
    for r in outcome.stats:
        ci = f"[{fmt(r['ci95_low'])}, {fmt(r['ci95_high'])}]" if r["ci95_low"] is not None else "-"
        n = f"{r['count']}/{r['runs'] + r['failed']}" if r["count"] != r["runs"] or r["failed"] else str(r["count"])
        lines.append([fmt(r[a]) for a in axes] + [r["field"], n, fmt(r["mean"]), ci, fmt(r["median"]),
                                                  fmt(r["min"]), fmt(r["max"])])
    widths = [max(len(str(row[i])) for row in [header] + lines) for i in range(len(header))]
    numeric = set(range(len(axes) + 1, len(header)))
    out = []
    for row in [header] + lines:
        out.append("  ".join(str(c).rjust(w) if i in numeric else str(c).ljust(w)
                             for i, (c, w) in enumerate(zip(row, widths))).rstrip())
    return out


def print_outcome(outcome, out):
    from hetcov.study.runner import _relative

    study = outcome.study
    print(f"{study.name}: {outcome.finished} of {outcome.runs} runs finished"
          + (f", {outcome.failed} failed" if outcome.failed else "")
          + (f", {outcome.pending} not run" if outcome.pending else "")
          + (f" ({outcome.done_before} done before)" if outcome.done_before else ""))
    print(f"  {outcome.timing()}")
    for line in stats_table(outcome):
        print(f"  {line}")
    print(f"  study directory {out or _relative(study.out)} (results.csv, stats.csv, figures/, report.html)")
