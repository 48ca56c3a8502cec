"""Lock-step through a zenoh router: 60 agents, each a `hetcov agent` process, the master on another
host (network namespaces: bench/netns.py; loopback where they cannot be made), for 5000 steps,
without and with message authentication. Per row: median and 99th-percentile time per
communication step, agents lost (must be 0), messages dropped, STEPs repeated, bus stalls.

The master side runs in its own process on the master host (`python -m hetcov.bench.router
--drive ...`) and prints its measurements as JSON.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from hetcov.agents.keys import write_key_file
from hetcov.bench.cluster import Cluster, spread_team
from hetcov.bench.common import row
from hetcov.bench.runner import table
from hetcov.bench.netns import Network, unavailable
from hetcov.scenario import load_scenario
from hetcov.scenario.schema import Transport
from hetcov.transport.zenoh import ZenohTransport

N_AGENTS = 60


def _inputs(k, n):
    i = np.arange(n)
    return np.column_stack([5 + 3 * np.cos(0.02 * k + i), 5 + 3 * np.sin(0.03 * k - i)]), np.ones(n)


def drive(scenario, endpoint, steps, key_file):
    """The master of one measurement: per-step times (ms) and the transport's statistics."""
    specs = load_scenario(scenario).agents
    config = {"connect": endpoint, "spawn": False, "start_timeout": 600, "auth": key_file is not None}
    if key_file:
        config["key_file"] = key_file
    transport = ZenohTransport(Transport.parse(config), run_dir=Path(scenario).parent / "master")
    n, times = len(specs), []
    transport.start(specs, 0.0)
    try:
        for k in range(steps):
            setpoints, masses = _inputs(k, n)
            tick = time.perf_counter()
            transport.step(k, k * 0.05, 0.05, setpoints, masses)
            times.append((time.perf_counter() - tick) * 1e3)
    finally:
        transport.close()
    s = transport.stats
    return {"times": times, "lost": len(s["agents_lost"]), "dropped": s["dropped_messages"],
            "resent": s["resent"], "stalls": s["stalls"], "alive": int(transport.alive().sum())}


def measure(net, folder, steps, auth):
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    scenario = folder / "team.yaml"
    scenario.write_text(yaml.safe_dump(spread_team(N_AGENTS, steps, "router-bench")))
    key = None
    if auth:
        key = folder / "run.key"
        write_key_file(key)
    hosts = {i: ("a" if i % 2 == 0 else "b") for i in range(N_AGENTS)}
    with Cluster(net, folder / "cluster") as cluster:
        cluster.start_router()
        args = [sys.executable, "-m", "hetcov.bench.router", "--drive", scenario, cluster.endpoint, steps,
                key or "-"]
        master = cluster.popen("master", list(map(str, args)), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        cluster.start_agents(scenario, hosts, key_file=key, wait=600)
        out, err = master.communicate(timeout=max(600, steps))
        if master.returncode != 0:
            raise RuntimeError(f"router benchmark master failed: {err.strip().splitlines()[-1:]}")
    return json.loads(out)


def run(quick=False):
    steps = 300 if quick else 5000
    why_not = unavailable()
    where = "2 namespaces" if why_not is None else "loopback"
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for auth in (False, True):
            net = Network(["router", "master", "a", "b"]) if why_not is None else None
            try:
                result = measure(net, Path(folder) / ("auth" if auth else "plain"), steps, auth)
            finally:
                if net is not None:
                    net.close()
            times = np.array(result["times"])
            rows.append(row("router", N_AGENTS, f"via router, {where}, auth {'on' if auth else 'off'}",
                            float(np.median(times)), steps=steps, p99_ms=float(np.percentile(times, 99)),
                            max_ms=float(times.max()), agents_lost=result["lost"],
                            dropped_messages=result["dropped"], resent=result["resent"],
                            stalls=result["stalls"], where=where if why_not is None else f"loopback ({why_not})"))
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(prog="hetcov.bench.router")
    parser.add_argument("--drive", nargs=4, metavar=("SCENARIO", "ENDPOINT", "STEPS", "KEY_FILE"))
    args = parser.parse_args(argv)
    if args.drive:
        scenario, endpoint, steps, key = args.drive
        print(json.dumps(drive(scenario, endpoint, int(steps), None if key == "-" else key)))
        return 0
    print(table(run(quick=True)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
