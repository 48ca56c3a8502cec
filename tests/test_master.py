"""The co-simulation master with real FMUs: run directory contents, stability argument, faults."""

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from hetcov.cosim.master import run
from hetcov.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent

REQUIRED = ["cost_initial", "cost_final", "cost_centroid_initial", "cost_centroid_final",
            "converged", "sim_time", "steps", "wall_time_s", "agents", "status", "reason"]


def write(tmp_path, spec, name="s.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(spec))
    return path


def mixed_team(stop_time=3.0, comm_step=0.05, outer_period=0.05, **extra):
    return {"name": "mixed",
            "agents": [{"kind": "single_integrator", "count": 2, "positions": [[1, 1], [2, 8]]},
                       {"kind": "double_integrator", "count": 2, "positions": [[8, 2], [5, 5.5]]},
                       {"kind": "unicycle", "count": 2, "positions": [[9, 9], [4, 2]],
                        "headings": [0.0, 2.0]}],
            "timing": {"comm_step": comm_step, "outer_period": outer_period,
                       "stop_time": stop_time, "solver_step": 0.01, "tolerance": 0.0},
            **extra}


def test_run_directory_is_complete_and_consistent(tmp_path):
    scenario = load_scenario(write(tmp_path, mixed_team()))
    out = tmp_path / "run"
    summary = run(scenario, out_dir=out)
    assert summary["status"] == "completed"
    on_disk = json.loads((out / "summary.json").read_text())
    for key in REQUIRED:
        assert key in on_disk
    assert on_disk["steps"] == 60 and abs(on_disk["sim_time"] - 3.0) < 1e-12
    assert [a["kind"] for a in on_disk["agents"]] == ["single_integrator"] * 2 + \
        ["double_integrator"] * 2 + ["unicycle"] * 2
    data = np.load(out / "timeseries.npz")
    n, K = 6, 61
    assert data["positions"].shape == (K, n, 2) and data["t"].shape == (K,)
    assert data["H"].shape == data["H_centroid"].shape == data["outer_t"].shape
    assert np.allclose(np.diff(data["t"]), 0.05)
    np.testing.assert_allclose(data["positions"][-1], [a["final_position"] for a in on_disk["agents"]])
    np.testing.assert_allclose(data["positions"][0], scenario.initial_poses[:, :2])
    with open(out / "agents.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == K * n
    last = [r for r in rows if float(r["t"]) == data["t"][-1]]
    np.testing.assert_allclose([[float(r["x"]), float(r["y"])] for r in last], data["positions"][-1],
                               rtol=0, atol=1e-15)
    outer = np.genfromtxt(out / "outer.csv", delimiter=",", names=True)
    np.testing.assert_allclose(outer["H"], data["H"])
    assert on_disk["cost_centroid_final"] < on_disk["cost_centroid_initial"]
    assert all(data["H_centroid"] <= data["H"] + 1e-12)
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert events[0]["event"] == "start" and events[-1]["event"] == "stop"


def test_single_integrators_decrease_H_monotonically(tmp_path):
    spec = {"agents": [{"kind": "single_integrator", "count": 8, "placement": {"random": {"seed": 3}}}],
            "timing": {"comm_step": 0.01, "outer_period": 0.01, "stop_time": 2.0,
                       "solver_step": 0.0025, "tolerance": 0.0}}
    summary = run(load_scenario(write(tmp_path, spec)), out_dir=tmp_path / "run")
    data = np.load(tmp_path / "run" / "timeseries.npz")
    H, Hc = data["H"], data["H_centroid"]
    assert H[-1] - Hc[-1] < 0.05 * (H[0] - Hc[0])
    assert np.all(np.diff(H) <= 1e-12 * H[0]), np.diff(H).max()
    assert summary["cost_final"] == pytest.approx(H[-1])


def test_double_integrators_decrease_energy_with_mass_input(tmp_path):
    spec = {"agents": [{"kind": "double_integrator", "count": 6, "placement": {"random": {"seed": 5}}}],
            "timing": {"comm_step": 0.005, "outer_period": 0.005, "stop_time": 2.0,
                       "solver_step": 0.0025, "tolerance": 0.0},
            "control": {"mass_input": "cell"}}
    scenario = load_scenario(write(tmp_path, spec))
    run(scenario, out_dir=tmp_path / "run")
    data = np.load(tmp_path / "run" / "timeseries.npz")
    k1 = 3.0
    speed2 = (data["velocities"] ** 2).sum(axis=(1, 2))
    assert np.allclose(data["outer_t"], data["t"])
    V = k1 * data["H"] + 0.5 * speed2
    floor = k1 * data["H_centroid"][-1]
    assert V[-1] - floor < 0.7 * (V[0] - floor)
    assert np.all(np.diff(V) <= 1e-6 * V[0]), np.diff(V).max()


def test_jump_mode_is_lloyd_and_needs_no_fmu(tmp_path):
    spec = mixed_team(stop_time=20, comm_step=1.0, outer_period=1.0,
                      control={"move": "jump"})
    summary = run(load_scenario(write(tmp_path, spec)), out_dir=tmp_path / "run")
    Hc = np.load(tmp_path / "run" / "timeseries.npz")["H_centroid"]
    assert np.all(np.diff(Hc) <= 1e-12)
    assert summary["cost_centroid_final"] < summary["cost_centroid_initial"]


@pytest.mark.slow
def test_ctrl_c_leaves_a_complete_run_directory(tmp_path):
    spec = mixed_team(stop_time=100000.0)
    path = write(tmp_path, spec)
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(path),
                             "--out", str(out), "--quiet"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not (out / "outer.csv").exists() and time.time() < deadline:
        time.sleep(0.1)
    time.sleep(1.5)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:         # it did not stop: never leave a run of 100000 s behind
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and "Ctrl-C" in summary["reason"]
    data = np.load(out / "timeseries.npz")
    assert data["positions"].shape[0] == summary["steps"] + 1
    assert "Traceback" not in err


@pytest.mark.slow
def test_thesis_uniform_random_beats_the_thesis_cost(tmp_path):
    scenario = load_scenario(ROOT / "configs" / "thesis" / "ch3_uniform_random.yaml")
    summary = run(scenario, out_dir=tmp_path / "run")
    assert summary["converged"], summary["reason"]
    assert summary["cost_centroid_final"] < 0.57348


def test_a_diverging_agent_ends_the_run_as_a_fault_with_everything_written(tmp_path):
    # RK4 at k * solver_step = 5 is unstable: the FMU's state grows by ~13x a step
    spec = {"agents": [{"kind": "single_integrator", "positions": [[1, 1], [8, 8]], "gains": {"k": 100}}],
            "timing": {"comm_step": 0.05, "solver_step": 0.05, "stop_time": 60, "tolerance": 0}}
    out = tmp_path / "run"
    from hetcov.cli import main
    assert main(["run", str(write(tmp_path, spec)), "--out", str(out), "--quiet"]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "fault" and "diverged" in summary["reason"]
    assert 0 < summary["steps"] < 1200
    data = np.load(out / "timeseries.npz")
    assert data["positions"].shape[0] == summary["steps"] + 1
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert events[-1]["event"] == "fault" and events[-1]["reason"] == summary["reason"]


@pytest.mark.parametrize("mass_input", ["one", "cell"])
def test_thesis_double_integrators_lyapunov_needs_the_cell_mass(tmp_path, mass_input):
    """The thesis configs' double integrators use M = 1 (its Simulink model). Under it
    k1 H + 1/2 sum |v|^2 is not a Lyapunov function: from the thesis' random start it rises by more
    than 1 within the first second. With the cell mass (the law eq. 3.11's proof covers) it never rises."""
    src = yaml.safe_load((ROOT / "configs" / "thesis" / "ch3_uniform_random.yaml").read_text())
    assert src["control"]["mass_input"] == "one"
    spec = {**src, "agents": [src["agents"][1]], "control": {**src["control"], "mass_input": mass_input},
            "timing": {"comm_step": 0.005, "outer_period": 0.005, "solver_step": 0.0025, "stop_time": 1.5,
                       "tolerance": 0.0}}
    assert spec["agents"][0]["kind"] == "double_integrator"
    run(load_scenario(write(tmp_path, spec)), out_dir=tmp_path / "run")
    data = np.load(tmp_path / "run" / "timeseries.npz")
    V = 3.0 * data["H"] + 0.5 * (data["velocities"] ** 2).sum(axis=(1, 2))
    if mass_input == "one":
        assert V.max() - V[0] > 1.0
    else:
        assert np.all(np.diff(V) <= 1e-6 * V[0]), np.diff(V).max()
