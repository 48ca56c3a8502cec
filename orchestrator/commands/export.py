"""hetcov export RUN_DIR --format csv|mat|mcap: trajectories and costs for other tools (MATLAB: load;
Foxglove and other robotics tools: MCAP)."""

import sys


def register(sub):
    p = sub.add_parser("export", help="export a run as CSV, MATLAB .mat or MCAP (Foxglove)")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--format", choices=("csv", "mat", "mcap"), required=True)
    p.add_argument("--out", metavar="FILE", help="output file (default RUN_DIR/export/NAME.csv|.mat|.mcap)")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.viz.export import export_run

    for path in export_run(args.run_dir, args.format, args.out, progress=sys.stderr.isatty()):
        print(path)
    return 0
