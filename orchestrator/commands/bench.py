"""`hetcov bench [--quick] [--json FILE]`: the benchmark suite of bench/."""

import json
import sys
from pathlib import Path


def register(sub):
    p = sub.add_parser("bench", help="run the benchmarks and print a table")
    p.add_argument("--quick", action="store_true", help="small sizes, few repeats")
    p.add_argument("--json", type=Path, help="write the rows as JSON")
    p.add_argument("--only", action="append", help="run only suites whose name contains this")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.bench.runner import machine, run_all, table

    rows = run_all(quick=args.quick, only=args.only,
                   progress=lambda msg: print(msg, file=sys.stderr))
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}, "
          f"numpy {info['numpy']}")
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0
