"""hetcov compare RUN_DIR...: overlaid cost curves and a table of the runs' summaries."""


def register(sub):
    p = sub.add_parser("compare", help="overlay cost curves and tabulate summaries of several runs")
    p.add_argument("run_dirs", metavar="RUN_DIR", nargs="+")
    p.add_argument("--out", metavar="DIR", help="output folder (default: compare/ beside the first run)")
    p.add_argument("--columns", metavar="A,B,...", help="only these columns of the table, in this order "
                   "(default: every column that has a value)")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.viz.compare import compare_runs

    text, paths = compare_runs(args.run_dirs, args.out, args.columns)
    print(text)
    for path in paths:
        print(path)
    return 0
