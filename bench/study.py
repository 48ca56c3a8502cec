"""Runs per minute of a study of the 15-agent thesis scenario (ch3_uniform_random from seeded random
starts, a fixed simulated time, no convergence stop), with every run in this process (1 worker)
against a Dask LocalCluster of 2 worker processes. The time is the study session's: starting the
workers and running every run (loading the study and drawing its figures are not in it); the
steady rate leaves the start of the workers out."""

import tempfile
from pathlib import Path

import yaml

from hetcov.bench.common import row
from hetcov.study.runner import run_study

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "thesis" / "ch3_uniform_random.yaml"


def study_rate(workers, runs, stop_time):
    """(session seconds, seconds of it starting the workers, runs run) of a study of `runs` random
    starts on `workers` workers."""
    study = {"name": "bench_study", "scenario": str(CONFIG),
             "set": {"timing.stop_time": stop_time, "timing.tolerance": 0},
             "repetitions": {"count": runs, "seed": 1, "random_starts": True}, "fields": ["cost_centroid_final"]}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.yaml"
        path.write_text(yaml.safe_dump(study, sort_keys=False))
        outcome = run_study(path, Path(tmp) / "out", workers=workers, say=lambda text: None)
    assert outcome.ran == runs and outcome.finished == runs, outcome
    return outcome.wall_s, outcome.start_s, outcome.ran


def run(quick=False):
    runs, stop_time = (4, 5.0) if quick else (20, 60.0)
    rows, rate, steady = [], {}, {}
    for workers, what in ((1, "1 worker (this process)"), (2, "2 workers (LocalCluster)")):
        seconds, start, ran = study_rate(workers, runs, stop_time)
        rate[workers], steady[workers] = 60.0 * ran / seconds, 60.0 * ran / (seconds - start)
        rows.append(row("study_thesis_15", 15, f"{what}: ms per run", seconds / ran * 1e3, runs=ran,
                        sim_time=stop_time, runs_per_minute=rate[workers]))
        if workers > 1:
            rows.append(row("study_thesis_15", 15, "  of it starting the workers (once)", start * 1e3))
    for workers in (1, 2):
        plural = "s" if workers > 1 else ""
        rows.append(row("study_thesis_15", 15, f"runs per minute, {workers} worker{plural}", rate[workers]))
        rows.append(row("study_thesis_15", 15, f"  without the start, {workers} worker{plural}", steady[workers]))
    rows.append(row("study_thesis_15", 15, "speed-up, 2 workers / 1", rate[2] / rate[1]))
    rows.append(row("study_thesis_15", 15, "  without the start", steady[2] / steady[1]))
    return rows
