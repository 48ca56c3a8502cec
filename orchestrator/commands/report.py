"""hetcov report RUN_DIR: one self-contained HTML page (scenario, summary, all figures)."""

import tempfile
from pathlib import Path


def register(sub):
    p = sub.add_parser("report", help="write one self-contained HTML page of a run")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--out", metavar="FILE", help="output HTML (default RUN_DIR/report.html)")
    p.add_argument("--animation", action="store_true", help="also embed an animated GIF (larger page)")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.viz.animate import animate_run
    from hetcov.viz.report import write_report
    from hetcov.viz.rundata import load_run

    run = load_run(args.run_dir)
    if not args.animation:
        print(write_report(run, args.out))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        gif = animate_run(run, Path(tmp) / "animation.gif", fps=8, frames=60, mp4=False)[0]
        print(write_report(run, args.out, animation=gif))
    return 0
