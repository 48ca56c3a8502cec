"""hetcov plot RUN_DIR: every figure of the run as PNG (RUN/plots/ by default)."""


def register(sub):
    p = sub.add_parser("plot", help="write the run's figures as PNG",
                       description="Write density, positions with cells and paths, cost map, cost curves "
                                   "(and adaptive / non-convex figures) of a run directory as PNG.")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--out", metavar="DIR", help="output folder (default RUN_DIR/plots)")
    p.add_argument("--format", choices=("png", "pdf", "svg"), default="png",
                   help="png (default), or pdf / svg vector figures for papers")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.viz.plots import plot_run

    for path in plot_run(args.run_dir, args.out, args.format):
        print(path)
    return 0
