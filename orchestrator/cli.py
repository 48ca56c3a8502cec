"""hetcov: coverage control of heterogeneous multi-agent teams as an FMI co-simulation.

Each subcommand lives in orchestrator/commands/<name>.py and exposes `register(subparsers)`,
which adds its parser and sets `func(args) -> int`."""

import argparse
import importlib
import sys

from .errors import HetcovError

COMMANDS = ["run", "fmus", "reproduce", "plot", "animate", "report", "export", "compare",
            "agent", "router", "key", "bench"]


def build_parser():
    parser = argparse.ArgumentParser(prog="hetcov", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        # A command that cannot be imported is a broken installation: its error (with the traceback)
        # goes to the user instead of the command silently missing from the list.
        importlib.import_module(f"hetcov.commands.{name}").register(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except HetcovError as exc:
        print(f"hetcov: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("hetcov: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
