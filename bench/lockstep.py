"""Lock-step overhead of the zenoh transport: 15 agent processes on loopback against in-process,
time per communication step (median over the steps), with message authentication (the default) and
without, and with zenoh's default runtime threads in the agents instead of one; same inputs, and the
largest position difference to the in-process trajectories as `error` (the protocol passes float64
untouched: 0)."""

import contextlib
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from hetcov.bench.common import row
from hetcov.bench.runner import table
from hetcov.contracts import AgentSpec
from hetcov.scenario import load_scenario
from hetcov.scenario.schema import Transport
from hetcov.transport.inprocess import InProcessTransport
from hetcov.transport.zenoh import ZenohTransport

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "thesis" / "ch3_uniform_random.yaml"
FLOOR_MS = 1.5


def agents(n=15):
    """The thesis scenario's agents when it loads, else n agents of mixed kinds on a line."""
    try:
        specs = load_scenario(CONFIG).agents
        if len(specs) == n:
            return specs
    except Exception:
        pass
    kinds = ("single_integrator", "double_integrator", "unicycle")
    return [AgentSpec(i, kinds[i % 3], i % 3, None, {"x0": 0.5 + 0.6 * i, "y0": 1.0 + 0.5 * (i % 4)})
            for i in range(n)]


def inputs(k, n):
    i = np.arange(n)
    return np.column_stack([5 + 3 * np.cos(0.02 * k + i), 5 + 3 * np.sin(0.03 * k - i)]), np.ones(n)


def drive(transport, specs, steps, h=0.05):
    """Per-step wall times (ms) and the positions after every step."""
    n = len(specs)
    transport.start(specs, 0.0)
    times, positions = [], []
    try:
        for k in range(steps):
            setpoints, masses = inputs(k, n)
            tick = time.perf_counter()
            result = transport.step(k, k * h, h, setpoints, masses)
            times.append((time.perf_counter() - tick) * 1e3)
            positions.append(result.poses[:, :2].copy())
            if not result.alive.all():
                raise RuntimeError(f"agents {np.flatnonzero(~result.alive).tolist()} lost during the benchmark")
    finally:
        transport.close()
    return np.array(times), np.array(positions)


@contextlib.contextmanager
def default_runtime():
    """Agents spawned meanwhile run zenoh's default runtimes (six threads) instead of the one thread
    the master gives them (a user's ZENOH_RUNTIME stands; `()` is zenoh's defaults). This process's own
    runtime started with its first session and is not changed."""
    before = os.environ.get("ZENOH_RUNTIME")
    os.environ["ZENOH_RUNTIME"] = "()"
    try:
        yield
    finally:
        if before is None:
            del os.environ["ZENOH_RUNTIME"]
        else:
            os.environ["ZENOH_RUNTIME"] = before


def run(quick=False):

    specs = agents()
    n, steps = len(specs), 100 if quick else 600
    t_in, p_in = drive(InProcessTransport(), specs, steps)
    with tempfile.TemporaryDirectory() as run_dir:
        tick = time.perf_counter()
        transport = ZenohTransport(Transport(), run_dir=run_dir)
        t_z, p_z = drive(transport, specs, steps)
        total_s = time.perf_counter() - tick
    with tempfile.TemporaryDirectory() as run_dir:
        t_plain, p_plain = drive(ZenohTransport(Transport.parse({"auth": False}), run_dir=run_dir), specs, steps)
    with tempfile.TemporaryDirectory() as run_dir, default_runtime():
        t_threads, p_threads = drive(ZenohTransport(Transport(), run_dir=run_dir), specs, steps)
    error = float(max(np.abs(p - p_in).max() for p in (p_z, p_plain, p_threads)))
    med_in, med_z, med_plain = float(np.median(t_in)), float(np.median(t_z)), float(np.median(t_plain))
    return [
        row("lockstep", n, "in-process per comm step", med_in, steps=steps),
        row("lockstep", n, "zenoh per comm step", med_z, error, steps=steps,
            p90_ms=float(np.percentile(t_z, 90)), wall_incl_start_close_s=total_s),
        row("lockstep", n, "zenoh per comm step, auth off", med_plain, error, steps=steps,
            p90_ms=float(np.percentile(t_plain, 90))),
        row("lockstep", n, "zenoh per comm step, zenoh's default threads", float(np.median(t_threads)), error,
            steps=steps, p90_ms=float(np.percentile(t_threads, 90))),
        row("lockstep", n, "zenoh overhead per comm step", med_z - med_in, floor_ms=FLOOR_MS,
            within_floor=bool(med_z - med_in <= FLOOR_MS)),
    ]


if __name__ == "__main__":
    print(table(run(quick=True)))
