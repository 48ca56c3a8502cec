"""Agent processes hosting several agents each (`transport.processes`) against one process per agent,
on loopback with message authentication: the time per communication step of 1000 agents in one
process per core (one POSES message per process per step, the FMUs of each process stepped in one
native call), and the time to start 15 agents (spawning the processes until every agent answered
its INIT) one process each (forked from the launcher, the default, and each a new interpreter) and
one process per core. `error` is the largest position difference
to the in-process trajectories (0: the same to the bit)."""

import os
import tempfile
import time

import numpy as np

from hetcov.bench.common import row
from hetcov.bench.lockstep import agents, drive
from hetcov.bench.runner import table
from hetcov.contracts import AgentSpec
from hetcov.scenario.schema import Transport
from hetcov.transport.inprocess import InProcessTransport
from hetcov.transport.zenoh import ZenohTransport

FLOOR_STEP_MS = {1000: 15.0}       # one communication step of 1000 agents in per-core hosts
FLOOR_START_S = 1.5                # starting 15 agents


def team(n):
    kinds = ("single_integrator", "double_integrator", "unicycle")
    return [AgentSpec(i, kinds[i % 3], i % 3, None, {"x0": 0.5 + 0.24 * (i % 40), "y0": 0.5 + 0.24 * (i // 40)})
            for i in range(n)]


def _zenoh(settings, specs, steps):
    with tempfile.TemporaryDirectory() as run_dir:
        transport = ZenohTransport(Transport.parse(settings), run_dir=run_dir)
        times, positions = drive(transport, specs, steps)
    return times, positions, transport.stats


def many(n, steps):
    specs = team(n)
    _, p_in = drive(InProcessTransport(), specs, steps)
    times, positions, stats = _zenoh({"processes": "per-core"}, specs, steps)
    median, floor = float(np.median(times)), FLOOR_STEP_MS.get(n)
    return [row("hosts", n, f"zenoh per comm step, {min(n, os.cpu_count() or 1)} hosts", median,
                float(np.abs(positions - p_in).max()), steps=steps, p90_ms=float(np.percentile(times, 90)),
                resent=stats["resent"], dropped_messages=stats["dropped_messages"], floor_ms=floor,
                within_floor=None if floor is None else bool(median <= floor))]


def start_time(settings, specs, repeat):
    """Median seconds from spawning to every agent initialised."""
    samples = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as run_dir:
            transport = ZenohTransport(Transport.parse(settings), run_dir=run_dir)
            tick = time.perf_counter()
            try:
                transport.start(specs, 0.0)
                samples.append(time.perf_counter() - tick)
            finally:
                transport.close()
    return float(np.median(samples))


def starts(repeat):
    """The default (forked from the launcher), then each a new interpreter (`spawn_method: exec`),
    then one process per core."""
    specs = agents()
    rows = []
    for settings, what, floor in (({}, "one process per agent", FLOOR_START_S),
                                  ({"spawn_method": "exec"}, "one process per agent, exec", None),
                                  ({"processes": "per-core"}, "one process per core", FLOOR_START_S)):
        seconds = start_time(settings, specs, repeat)
        rows.append(row("agent_start", len(specs), f"start, {what}", seconds * 1e3,
                        floor_ms=None if floor is None else floor * 1e3,
                        within_floor=None if floor is None else bool(seconds <= floor), repeat=repeat))
    return rows


def run(quick=False):
    return starts(2 if quick else 5) + many(1000, 50 if quick else 300)


if __name__ == "__main__":
    print(table(run(quick=True)))
