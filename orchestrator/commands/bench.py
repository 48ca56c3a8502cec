"""`hetcov bench [--quick] [--json FILE]`: the benchmark suite of bench/."""

import json
import sys
from pathlib import Path

from hetcov.errors import HetcovError


def register(sub):
    p = sub.add_parser("bench", help="run the benchmarks and print a table")
    p.add_argument("--quick", action="store_true", help="small sizes, few repeats")
    p.add_argument("--json", type=Path, help="write the rows as JSON")
    p.add_argument("--only", action="append", help="run only suites whose name contains this (outer_step, "
                   "fmu_step, cosim, lockstep, coveragecontrol, study, router, nonconvex, decentralised, hosts); "
                   "repeatable")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.bench.runner import SUITES, machine, run_all, table

    names = [suite.rsplit(".", 1)[-1] for suite in SUITES]
    for only in args.only or ():
        if not any(only in name for name in names):
            raise HetcovError(f"--only {only}: no benchmark suite matches; the suites are {', '.join(names)}")
    rows = run_all(quick=args.quick, only=args.only,
                   progress=lambda msg: print(msg, file=sys.stderr))
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}, "
          f"numpy {info['numpy']}")
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0
