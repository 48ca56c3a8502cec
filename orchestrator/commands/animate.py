"""hetcov animate RUN_DIR: GIF (and MP4 where ffmpeg exists) of cells and agents moving."""


def register(sub):
    p = sub.add_parser("animate", help="write a GIF/MP4 of cells and agents moving")
    p.add_argument("run_dir", metavar="RUN_DIR")
    p.add_argument("--fps", type=float, default=10, help="frames per second (default 10)")
    p.add_argument("--frames", type=int, default=100, help="at most this many frames, evenly spread (default 100)")
    p.add_argument("--out", metavar="FILE", help="output .gif or .mp4 (default RUN_DIR/plots/animation.gif)")
    p.add_argument("--no-mp4", action="store_true", help="do not also write an MP4 beside the GIF")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.viz.animate import animate_run

    for path in animate_run(args.run_dir, args.out, fps=args.fps, frames=args.frames, mp4=not args.no_mp4):
        print(path)
    return 0
