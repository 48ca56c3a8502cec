"""`hetcov agent`: host one agent of a scenario (--id) or several (--ids 0-99, 0,3,5-9) in this
process, on the zenoh bus of a running master."""

import json
from pathlib import Path

from hetcov.errors import HetcovError


def register(sub):
    p = sub.add_parser("agent", help="run agents of a scenario against a running master (zenoh)")
    p.add_argument("--scenario", type=Path, required=True)
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--id", type=int, help="agent id (0-based, scenario order)")
    which.add_argument("--ids", metavar="IDS", help="several agents in this process, e.g. 0-99 or 0,3,5-9: "
                       "each joins, is lost and rejoins by itself; one message answers each step for all")
    p.add_argument("--connect", metavar="ENDPOINT", help="the master's or router's endpoint, e.g. tcp/10.0.0.5:7447")
    p.add_argument("--bus", type=Path, metavar="BUS_JSON",
                   help="take endpoint, key prefix and run id from a running run's bus.json")
    p.add_argument("--run", metavar="RUN_ID", help="run id (16 hex digits) when several runs share the bus")
    p.add_argument("--key-prefix", default=None, help="key prefix (default: the scenario's transport.key_prefix)")
    p.add_argument("--zenoh-config", type=Path, metavar="FILE",
                   help="zenoh configuration file (JSON5): user/password, TLS, ...")
    p.add_argument("--key-file", type=Path, metavar="FILE",
                   help="the run key (mode 0600; default: the key file named in --bus BUS_JSON)")
    p.add_argument("--wait", type=float, default=30.0,
                   help="seconds to wait for the master, also for one that vanished (default 30)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE")
    p.set_defaults(func=main)


def main(args):
    # loaded when the command runs: see hetcov.commands
    from hetcov.agents.host import run_agent
    from hetcov.agents.host_process import parse_ids, run_host
    from hetcov.agents.keys import read_key_file
    from hetcov.scenario import load_scenario
    from hetcov.scenario.schema import key_prefix_problem

    connect, run, prefix, key_file = args.connect, args.run, args.key_prefix, args.key_file
    if args.bus is not None:
        try:
            info = json.loads(Path(args.bus).read_text())
            connect = connect or info["endpoint"]
            run = run or info["run_id"]
            prefix = prefix or info["key_prefix"].rsplit("/", 1)[0]
            if key_file is None and info.get("key_file"):
                key_file = Path(info["key_file"])
        except (OSError, ValueError, KeyError) as exc:
            raise HetcovError(f"{args.bus}: not a hetcov bus.json ({exc})") from None
        if info.get("auth") and key_file is None:
            raise HetcovError(f"{args.bus}: the run is authenticated and names no key file; give --key-file")
    if prefix is not None:
        problem = key_prefix_problem(prefix)
        if problem:
            raise HetcovError(f"--key-prefix: {problem}")
    if not connect:
        raise HetcovError("hetcov agent: give --connect ENDPOINT or --bus RUN/bus.json")
    if run is not None:
        try:
            int(run, 16)
        except ValueError:
            raise HetcovError(f"--run: expected a run id of hex digits, got {run!r}") from None
    if args.wait <= 0:
        raise HetcovError("--wait: expected a positive number of seconds")
    ids = None
    if args.ids is not None:
        try:
            ids = parse_ids(args.ids)
        except ValueError as exc:
            raise HetcovError(f"--ids: {exc}") from None
    key = read_key_file(key_file) if key_file is not None else None
    scenario = load_scenario(args.scenario, args.overrides)
    specs = {spec.id: spec for spec in scenario.agents}
    missing = [i for i in (ids or [args.id]) if i not in specs]
    if missing:
        name = "agent" if len(missing) == 1 else "agents"
        raise HetcovError(f"{args.scenario}: has no {name} {', '.join(map(str, missing[:5]))}"
                          f"{' ...' if len(missing) > 5 else ''} (ids 0..{len(specs) - 1})")
    prefix = prefix or scenario.transport.key_prefix
    plan = None
    if scenario.control.architecture == "decentralised" and scenario.transport.kind == "zenoh":
        from hetcov.cosim.paced import is_paced_team
        if not is_paced_team(scenario):
            raise HetcovError(f"{args.scenario}: a decentralised zenoh team of the lock-step takes only "
                              f"agents its master spawns; agents started by hand join paced teams "
                              f"(timing.pace)")
        if ids is not None:
            raise HetcovError("--ids: a paced team takes one agent per process (--id)")
        from hetcov.agents.outer import Plan           # the geometry: decentralised runs only
        plan = Plan.from_scenario(scenario, wait=0.5 * float(scenario.transport.timeout))
    if ids is not None:
        return run_host([specs[i] for i in ids], connect, run, prefix, args.zenoh_config, args.wait, key=key)
    return run_agent(specs[args.id], connect, run, prefix, args.zenoh_config, args.wait, key=key, plan=plan)
