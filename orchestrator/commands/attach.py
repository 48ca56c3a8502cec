"""`hetcov attach RUN_DIR`: a master started again on a running paced decentralised team."""

import json
import sys
from pathlib import Path

from hetcov.contracts import BUS_FILE, SCENARIO_FILE, SUMMARY_FILE, exit_code
from hetcov.errors import HetcovError


def register(sub):
    p = sub.add_parser("attach", help="resume recording a running paced decentralised team",
                       description="Start a master again on a running paced decentralised zenoh team "
                                   "(timing.pace) whose master died: it joins the run named by "
                                   "RUN_DIR/bus.json and records the rest of it into RUN_DIR, after "
                                   "what is there (an `attached` event in events.jsonl marks the gap).")
    p.add_argument("run_dir", metavar="RUN_DIR", type=Path)
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help="the team's router (default: the run's transport.connect)")
    p.add_argument("--key-file", metavar="FILE", help="the run key (default: the one bus.json names)")
    p.add_argument("--quiet", action="store_true", help="no result table")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.commands.run import print_summary
    from hetcov.cosim.paced import is_paced_team, run_paced
    from hetcov.results.reader import read_run
    from hetcov.scenario import load_scenario

    run_dir = args.run_dir
    done = _status(run_dir / SUMMARY_FILE)
    if done is not None:
        raise HetcovError(f"{run_dir}: the run is over ({SUMMARY_FILE} says {done}); nothing to attach to")
    info = _bus_info(run_dir)
    overrides = [f"transport.connect=[{','.join(args.connect)}]"] if args.connect else []
    scenario = load_scenario(run_dir / SCENARIO_FILE, overrides, output_dir=run_dir)
    if not is_paced_team(scenario):
        raise HetcovError(f"{run_dir / SCENARIO_FILE}: not a paced decentralised zenoh team (timing.pace, "
                          f"control.architecture: decentralised, transport.kind: zenoh)")
    if args.key_file:
        info["key_file"], info["auth"] = str(Path(args.key_file).resolve()), True
    try:
        info["recorded_to"] = float(read_run(run_dir)["t"][-1])
    except HetcovError:
        info["recorded_to"] = 0.0
    summary = run_paced(scenario, run_dir, attach=info, progress=not args.quiet and sys.stderr.isatty())
    if not args.quiet:
        print_summary(summary, run_dir)
    if summary["status"] == "fault":
        print(f"hetcov: attached master ended by a fault: {summary['reason']}", file=sys.stderr)
    return exit_code(summary)


def _bus_info(run_dir):
    path = run_dir / BUS_FILE
    if not path.is_file():
        raise HetcovError(f"{path}: no such file (not a zenoh run that is up, or its master ended it)")
    try:
        info = json.loads(path.read_text())
    except ValueError:
        raise HetcovError(f"{path}: not valid JSON") from None
    if not isinstance(info, dict) or "t0" not in info or "run_id" not in info:
        raise HetcovError(f"{path}: not the bus file of a paced team (no t0: its master died before "
                          f"the team started, or the run is not paced)")
    return info


def _status(path):
    try:
        return json.loads(path.read_text()).get("status")
    except (OSError, ValueError, AttributeError):
        return None
