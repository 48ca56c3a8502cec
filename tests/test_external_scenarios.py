"""The example scenarios with external FMUs: their mapping blocks check and run, and the whole
scenario runs through the master, in-process and through zenoh."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from hetcov.agents.check import check_agents
from hetcov.contracts import AgentSpec
from hetcov.cosim.master import run
from hetcov.scenario import load_scenario
from hetcov.transport.inprocess import InProcessTransport
from tests.test_external_fmus import _load_builder

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ("external_pythonfmu.yaml", "external_fmi3.yaml")


@pytest.fixture(scope="module")
def example_dir(tmp_path_factory):
    """A folder laid out like the repository: the examples and freshly built FMUs in
    configs/examples/fmus (fmu: paths are relative to the current directory, the folder itself)."""
    d = tmp_path_factory.mktemp("examples")
    for name in EXAMPLES:
        shutil.copy(ROOT / "configs/examples" / name, d / name)
    _load_builder().build(d / "configs/examples/fmus")
    return d


def specs_of(path):
    data = yaml.safe_load(path.read_text())
    specs = []
    for gi, group in enumerate(data["agents"]):
        for x, y in group["positions"]:
            if "fmu" not in group:
                continue
            params = dict(group.get("gains", {}), x0=x, y0=y, heading0=0.0, solver_step=0.01)
            specs.append(AgentSpec(len(specs), group["kind"], gi, path.parent / group["fmu"], params,
                                   group.get("mapping")))
    return specs


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_mappings_check_and_run(example_dir, name):
    specs = specs_of(example_dir / name)
    check_agents(specs, source=example_dir / name)
    transport = InProcessTransport()
    poses = transport.start(specs, 0.0)
    start = np.array([[s.parameters["x0"], s.parameters["y0"]] for s in specs])
    assert np.allclose(poses[:, :2], start, atol=1e-12)
    target = np.full((len(specs), 2), 5.0)
    for k in range(40):
        result = transport.step(k, 0.05 * k, 0.05, target, np.ones(len(specs)))
    transport.close()
    gains = np.array([s.parameters["k"] for s in specs])
    expected = target + (start - target) * np.exp(-gains * 2.0)[:, None]
    assert np.max(np.abs(result.poses[:, :2] - expected)) < 1e-6
    assert np.allclose(np.linalg.norm(result.poses[:, 3:5], axis=1),
                       np.linalg.norm(result.poses[:, :2] - target, axis=1) * gains, rtol=0.15)   # derived: backward differences


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_scenario_runs_through_the_master(example_dir, name, tmp_path, monkeypatch):
    monkeypatch.chdir(example_dir)
    scenario = load_scenario(example_dir / name, ["timing.stop_time=3"])
    check_agents(scenario.agents, source=scenario.source)
    summary = run(scenario, out_dir=tmp_path / "run")
    assert summary["status"] in ("completed", "converged"), summary["reason"]
    assert summary["cost_final"] < summary["cost_initial"]


@pytest.mark.slow
def test_external_fmus_run_the_same_through_zenoh(example_dir, tmp_path):
    # each transport in its own `hetcov run` process, as a user runs them (a pythonfmu3 FMU loaded
    # into the same process as a later zenoh session corrupts the heap at interpreter exit)
    import subprocess
    import sys

    path = example_dir / "external_fmi3.yaml"
    positions = {}
    for kind in ("inprocess", "zenoh"):
        out = tmp_path / kind
        proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "run", str(path), "--quiet",
                               "--out", str(out), "--transport", kind, "--set", "timing.stop_time=2"],
                              cwd=example_dir, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        positions[kind] = np.load(out / "timeseries.npz")["positions"]
    assert positions["zenoh"].shape == positions["inprocess"].shape
    assert np.max(np.abs(positions["zenoh"] - positions["inprocess"])) < 1e-9
