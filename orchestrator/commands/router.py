"""`hetcov router`: a zenoh router for multi-machine runs (masters and agents connect to it)."""

import os
import signal
import sys
import threading
from pathlib import Path

from hetcov.errors import HetcovError


def register(sub):
    p = sub.add_parser("router", help="run a zenoh router for multi-machine runs")
    p.add_argument("--listen", required=True, action="append", metavar="ENDPOINT",
                   help="endpoint to listen on, e.g. tcp/0.0.0.0:7447 or tls/0.0.0.0:7447 (repeatable)")
    p.add_argument("--auth", type=Path, metavar="FILE",
                   help="credentials file, one `user:password` per line; sessions without them are refused")
    p.add_argument("--zenoh-config", type=Path, metavar="FILE",
                   help="zenoh configuration file (JSON5), e.g. TLS certificates")
    p.set_defaults(func=main)


def check_credentials(path):
    try:
        lines = [line.strip() for line in Path(path).read_text().splitlines()]
    except OSError as exc:
        raise HetcovError(f"--auth {path}: {exc.strerror}") from None
    entries = [line for line in lines if line and not line.startswith("#")]
    bad = [n for n, line in enumerate(lines, 1)
           if line and not line.startswith("#") and (":" not in line or line.startswith(":"))]
    if bad or not entries:
        raise HetcovError(f"--auth {path}: expected lines `user:password`"
                          + (f" (line {bad[0]})" if bad else ", found none"))
    empty = [n for n, line in enumerate(lines, 1)
             if line and not line.startswith("#") and not line.split(":", 1)[1]]
    if empty:
        raise HetcovError(f"--auth {path}: line {empty[0]}: empty password; every user needs one")


# zenoh's receiving runtime has 2 threads by default, and closing a link that went dead blocks one
# for up to 2.5 s: two dead agents' links would stall every other link of the router that long
# (measured: 2.2 s stalls when 7 agents' links expired together). More threads keep the others going.
RX_THREADS = "(rx: (worker_threads: 16))"


def main(args):
    os.environ.setdefault("ZENOH_RUNTIME", RX_THREADS)      # read when zenoh starts its runtimes
    # loaded when the command runs: see hetcov.commands
    from hetcov.agents import bus

    if args.auth is not None:
        check_credentials(args.auth)
    config = bus.make_config("router", listen=args.listen, config_file=args.zenoh_config,
                             auth_file=args.auth)
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set())
                for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    session = bus.open_session(config, f"router on {', '.join(args.listen)}")
    try:
        auth = f", user/password from {args.auth}" if args.auth else ""
        print(f"hetcov router {session.zid()} listening on {', '.join(args.listen)}{auth}; Ctrl-C stops it",
              flush=True)
        while not stop.wait(0.5):
            pass
    finally:
        session.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    print("hetcov router: stopped", file=sys.stderr)
    return 0
