"""Whole in-process co-simulation of a 15-agent thesis scenario (60 s simulated, comm_step 0.05,
outer step every comm_step), wall time split into geometry, FMU stepping and bookkeeping; and the
time per communication step at scale (200 and 1000 agents), the FMUs stepped in one native call
(the default) and, for comparison, one agent at a time through fmpy: the `error` of the native row
is the largest difference of the final positions between the two (0: the same to the bit)."""

import tempfile
import time
from pathlib import Path

import numpy as np

from hetcov.bench.common import row
from hetcov.cosim import master
from hetcov.scenario import load_scenario
from hetcov.transport.inprocess import InProcessTransport

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "thesis" / "ch3_uniform_random.yaml"
FLOOR_STEP_MS = {1000: 9.0}         # whole in-process communication step
FLOOR_FMU_MS = {1000: 1.0}          # stepping every agent's FMU once
NO_STOP = ["timing.comm_step=0.05", "timing.outer_period=0.05", "timing.tolerance=0"]


def thesis_cosim(stop_time=60.0):

    scenario = load_scenario(CONFIG, NO_STOP + [f"timing.stop_time={stop_time}"])
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        summary = master.run(scenario, out_dir=Path(out) / "run")
        total = time.perf_counter() - start
    parts = summary["timing_breakdown_s"]
    rows = [row("cosim_thesis_15", 15, "in-process total, files included", total * 1e3,
                steps=summary["steps"], sim_time=summary["sim_time"])]
    for part, seconds in parts.items():
        rows.append(row("cosim_thesis_15", 15, f"  {part.removesuffix('_s')}", seconds * 1e3))
    rows.append(row("cosim_thesis_15", 15, "  writing the run directory at the end",
                    (total - sum(parts.values())) * 1e3))
    ratio = (parts["fmu_s"] + parts["bookkeeping_s"]) / parts["geometry_s"]
    rows.append(row("cosim_thesis_15", 15, "(fmu + bookkeeping) / geometry", ratio))
    return rows


def _scale_run(path, native):
    summary = master.run(load_scenario(path), out_dir=None, transport=InProcessTransport(native=native))
    steps = max(1, summary["steps"])
    parts = {k.removesuffix("_s"): v * 1e3 / steps for k, v in summary["timing_breakdown_s"].items()
             if k != "start_s"}
    final = np.array([a["final_position"] for a in summary["agents"]])
    return summary, parts, final


def scale(n, steps):
    import yaml

    third = n // 3
    groups = [("single_integrator", n - 2 * third), ("double_integrator", third),
              ("unicycle", third)]
    spec = {"name": f"scale_{n}",
            "agents": [{"kind": kind, "count": count, "placement": {"random": {"seed": g + 1, "min_spacing": 0.02}}}
                       for g, (kind, count) in enumerate(groups)],
            "timing": {"comm_step": 0.05, "outer_period": 0.05, "stop_time": steps * 0.05,
                       "tolerance": 0.0}}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"scale_{n}.yaml"
        path.write_text(yaml.safe_dump(spec))
        summary, parts, final = _scale_run(path, native=True)
        _, plain_parts, plain_final = _scale_run(path, native=False)
    per_step = sum(parts.values())
    floor, fmu_floor = FLOOR_STEP_MS.get(n), FLOOR_FMU_MS.get(n)
    rows = [row("cosim_scale", n, "in-process per comm step", per_step, floor_ms=floor,
                within_floor=None if floor is None else bool(per_step <= floor))]
    for part, value in parts.items():
        extra = {}
        if part == "fmu":
            extra["error"] = float(np.abs(final - plain_final).max())
            if fmu_floor:
                extra.update(floor_ms=fmu_floor, within_floor=bool(value <= fmu_floor))
        rows.append(row("cosim_scale", n, f"  {part} per comm step", value, **extra))
    rows.append(row("cosim_scale", n, "  fmu per comm step, one agent at a time", plain_parts["fmu"]))
    rows.append(row("cosim_scale", n, "start (instantiate FMUs)",
                    summary["timing_breakdown_s"]["start_s"] * 1e3))
    return rows


def run(quick=False):
    rows = thesis_cosim(10.0 if quick else 60.0)
    for n in ([200] if quick else [200, 1000]):
        rows += scale(n, 5 if quick else 20)
    return rows
