"""The run directory: what the writer writes, the reader reads, from the CSV files as from the arrays;
and a run killed outright is still plotted, reported, exported and compared."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hetcov import contracts as C
from hetcov.cli import main as cli
from hetcov.cosim.master import run
from hetcov.scenario import load_scenario
from hetcov.viz.rundata import load_run

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "configs" / "thesis" / "ch3_uniform_random.yaml"


def test_csv_and_arrays_agree_exactly(tmp_path):
    out = tmp_path / "r"
    run(load_scenario(SCENARIO, ["timing.stop_time=3"]), out_dir=out)
    header = (out / C.AGENTS_CSV).read_text().splitlines()[0].split(",")
    assert tuple(header) == C.AGENT_COLUMNS
    from_npz = load_run(out)
    (out / C.TIMESERIES_FILE).unlink()
    from_csv = load_run(out)
    assert from_npz.source == "npz" and from_csv.source == "csv"
    for name in ("t", "positions", "headings", "velocities", "setpoints", "masses", "alive", "ids",
                 "outer_t", "H", "H_centroid"):
        np.testing.assert_array_equal(getattr(from_csv, name), getattr(from_npz, name), err_msg=name)
    assert list(from_csv.kinds) == list(from_npz.kinds) == [a.kind for a in load_scenario(SCENARIO).agents]


def _wait_for_rows(path, rows, proc, timeout=60):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stderr.read()
        if path.is_file() and path.read_text().count("\n") > rows:
            return
        time.sleep(0.1)
    raise AssertionError(f"{path} did not reach {rows} rows")


@pytest.mark.slow
def test_a_killed_run_plots_reports_exports_and_compares(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(SCENARIO), "--out", str(out),
                             "--quiet", "--set", "timing.stop_time=1000", "--set", "timing.tolerance=0"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_rows(out / C.AGENTS_CSV, 15 * 40, proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (out / C.TIMESERIES_FILE).exists() and not (out / C.SUMMARY_FILE).exists()
    data = load_run(out)
    assert data.source == "csv" and data.n == 15 and len(data.t) >= 40 and len(data.H) >= 40
    assert cli(["plot", str(out)]) == 0
    assert {p.stem for p in (out / C.PLOTS_DIR).glob("*.png")} == {"density", "positions", "cost_map", "cost_vs_time", "cost_vs_iteration"}
    assert cli(["report", str(out)]) == 0 and (out / "report.html").stat().st_size > 10_000
    assert cli(["export", str(out), "--format", "csv"]) == 0
    assert cli(["export", str(out), "--format", "mat"]) == 0
    other = tmp_path / "done"
    run(load_scenario(SCENARIO, ["timing.stop_time=2"]), out_dir=other)
    assert cli(["compare", str(out), str(other), "--out", str(tmp_path / "cmp")]) == 0
    assert (tmp_path / "cmp" / "compare.csv").read_text().count("\n") == 3


def test_rows_of_a_lost_agent_keep_its_last_position_and_have_no_velocity(tmp_path):
    from hetcov.results.rundir import RunRecorder
    rec = RunRecorder(tmp_path, {"name": "x"}, [0, 1], ["unicycle", "unicycle"])
    poses = np.array([[1.0, 2.0, 0.5, 0.3, -0.1], [4.0, 5.0, 1.0, 0.2, 0.2]])
    rec.agents_sample(0.0, poses, np.zeros((2, 2)), np.ones(2), np.array([True, True]))
    rec.agents_sample(0.05, poses, np.zeros((2, 2)), np.ones(2), np.array([True, False]))
    rec.finish({"status": "completed"})
    lines = (tmp_path / C.AGENTS_CSV).read_text().splitlines()
    assert lines[4] == "0.05,1,unicycle,4.0,5.0,1.0,nan,nan,0.0,0.0,1.0,0"
    assert lines[3].startswith("0.05,0,unicycle,1.0,2.0,0.5,0.3,-0.1,")
    assert poses[1, 3] == 0.2                                    # the caller's array is untouched
    run_data = load_run(tmp_path)
    assert np.isnan(run_data.velocities[1, 1]).all() and run_data.positions[1, 1].tolist() == [4.0, 5.0]
    assert run_data.alive[1].tolist() == [True, False]
