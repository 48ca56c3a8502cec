"""Run every benchmark side by side in one process and print one table."""

import importlib
import platform

SUITES = ["hetcov.bench.outer_step", "hetcov.bench.fmu_step", "hetcov.bench.cosim", "hetcov.bench.lockstep",
          "hetcov.bench.coveragecontrol", "hetcov.bench.study", "hetcov.bench.router",
          "hetcov.bench.nonconvex", "hetcov.bench.decentralised", "hetcov.bench.hosts"]


def machine():
    import os

    import numpy as np
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "system": platform.platform()}


def run_all(quick=False, only=None, progress=print):
    rows = []
    for name in SUITES:
        if only and not any(o in name for o in only):
            continue
        module = importlib.import_module(name)
        progress(f"[bench] {name} ...")
        rows += module.run(quick=quick)
    return rows


DETAILS = (("p99_ms", "p99 {:.4g} ms"), ("agents_lost", "lost {}"), ("dropped_messages", "dropped {}"),
           ("resent", "resent {}"), ("reference_error", "reference's own error {:.1e}"))


def table(rows):
    lines = [f"{'benchmark':<22} {'n':>5} {'method':<34} {'median_ms':>11} {'error':>10}"]
    for r in rows:
        if r.get("skipped"):
            lines.append(f"{r['benchmark']:<22} {r['n']:>5} {r['method']:<34} skipped: {r['skipped']}")
            continue
        err = "" if r.get("error") is None else f"{r['error']:.1e}"
        detail = ", ".join(text.format(r[key]) for key, text in DETAILS if key in r)
        floor = "" if r.get("floor_ms") is None else \
            f"  floor {r['floor_ms']:g}: {'holds' if r['within_floor'] else 'MISSED'}"
        lines.append(f"{r['benchmark']:<22} {r['n']:>5} {r['method']:<34} {r['median_ms']:>11.4g} "
                     f"{err:>10}{floor}" + (f"  {detail}" if detail else ""))
    return "\n".join(lines)
