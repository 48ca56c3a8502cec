"""An adaptive scenario end to end: real FMUs through the master, the run directory it writes."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "hetcov.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_consensus_example_writes_estimates(tmp_path):
    out = tmp_path / "run"
    res = run_cli("run", "configs/examples/ch4_adaptive_consensus.yaml", "--out", str(out),
                  "--set", "timing.stop_time=20", "--quiet")
    assert res.returncode == 0, res.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "completed"
    assert s["parameter_error_final"] < s["parameter_error_initial"]
    assert s["estimate_spread_final"] >= 0
    with open(out / "outer.csv") as f:
        rows = list(csv.DictReader(f))
    err = np.array([float(r["param_error"]) for r in rows])
    assert len(err) == s["outer_steps"] and err[-1] < err[0]
    ts = np.load(out / "timeseries.npz")
    assert ts["a_hat"].shape == (len(rows), 15, 10)            # 9 Gaussians and the constant
    fe = np.load(out / "final_estimates.npz")
    np.testing.assert_allclose(fe["a_hat"], ts["a_hat"][-1])
    assert fe["a_true"][0] == pytest.approx(1000.0) and fe["a_hat"][:, :9].min() >= 0.1
    assert fe["a_true"][9] == pytest.approx(2.1727e-6 * 100) and fe["a_hat"][:, 9].min() >= 2.1727e-4
    assert fe["centers"].shape == (9, 2) and float(fe["sigma"]) == 1.8
    assert float(fe["constant_basis"]) == pytest.approx(0.01) and float(fe["constant"]) == 0.0
    assert {"H_estimated"} <= set(rows[0]) and s["cost_estimated_final"] == pytest.approx(
        float(rows[-1]["H_estimated"]))


def test_bad_adaptive_input_is_one_line_exit_2(tmp_path):
    res = run_cli("run", "configs/thesis/ch4_adaptive_random.yaml", "--out", str(tmp_path / "r"),
                  "--set", "adaptive.a_min=5", "--quiet")
    assert res.returncode == 2
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert "a_min" in res.stderr
