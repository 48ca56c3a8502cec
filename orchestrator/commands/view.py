"""`hetcov view RUN_DIR`: the run in the browser, finished or live."""

from pathlib import Path


def register(sub):
    p = sub.add_parser("view", help="watch a run in the browser: play a finished run, follow a live one")
    p.add_argument("run_dir", metavar="RUN_DIR", type=Path)
    p.add_argument("--listen", metavar="HOST:PORT",
                   help="where the page is served (default 127.0.0.1:8765, or a free port if taken)")
    p.add_argument("--key-file", type=Path, metavar="FILE",
                   help="distributed runs with message authentication: the run key")
    p.add_argument("--zenoh-config", type=Path, metavar="FILE",
                   help="distributed runs: zenoh configuration file (JSON5: user/password, TLS, ...)")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.view.live import serve_run_dir

    return serve_run_dir(args.run_dir, args.listen, args.key_file, args.zenoh_config)
