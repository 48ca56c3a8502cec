"""hetcov export RUN_DIR --format csv|mat: trajectories and costs for other tools (MATLAB: load)."""


def register(sub):
    p = sub.add_parser("export", help="export a run as CSV or MATLAB .mat")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--format", choices=("csv", "mat"), required=True)
    p.add_argument("--out", metavar="FILE", help="output file (default RUN_DIR/export/NAME.csv|.mat)")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.viz.export import export_run

    for path in export_run(args.run_dir, args.format, args.out):
        print(path)
    return 0
