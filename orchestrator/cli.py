"""hetcov: coverage control of heterogeneous multi-agent teams as an FMI co-simulation.

Each subcommand lives in orchestrator/commands/<name>.py and exposes `register(subparsers)`,
which adds its parser and sets `func(args) -> int`."""

import argparse
import importlib
import sys
import traceback

from .errors import HetcovError

COMMANDS = ["run", "fmus", "reproduce", "plot", "animate", "report", "export", "compare",
            "view", "study", "agent", "router", "key", "bench", "attach"]


class Parser(argparse.ArgumentParser):
    """argparse with its usage errors in one line, like every other error (subcommands' parsers are
    of this class too)."""

    def error(self, message):
        self.exit(2, f"hetcov: error: {message} (see `{self.prog} --help`)\n")


def build_parser():
    parser = Parser(prog="hetcov", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true",
                        help="show the Python traceback of an internal error (also accepted after the command)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        # A command that cannot be imported is a broken installation: its error (with the traceback)
        # goes to the user instead of the command silently missing from the list.
        importlib.import_module(f"hetcov.commands.{name}").register(sub)
    return parser


def main(argv=None):
    """The `hetcov` command. Every failure is one line on stderr: a user error (HetcovError, exit
    2, or the code it carries), a file that cannot be read or written (exit 2), or an internal
    error (exit 1, with `--debug` its traceback)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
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
    except OSError as exc:
        if debug:
            traceback.print_exc()
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"hetcov: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        if debug:
            traceback.print_exc()
        message = " ".join(str(exc).split())
        print(f"hetcov: internal error: {type(exc).__name__}: {message[:300]}"
              + ("" if debug else " (rerun with --debug for the traceback)"), file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
