"""Agents built from several FMUs: our controller and plant FMUs connected reproduce the combined FMU,
libcosim runs the exported SSP packages and agrees with hetcov's stepping of them, the scenario's
`components`/`connections` and `ssp:` groups run in-process and through zenoh, the external
differential-drive plant example, and each bad system gives one line."""

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from hetcov.agents.check import check_agents
from hetcov.agents.fmu_agent import FmuAgent
from hetcov.agents.system import SystemAgent
from hetcov.agents.wiring import CompositionError
from hetcov.contracts import CONTROLLER_MODELS, KINDS, PLANT_MODELS, SPLIT_CONNECTIONS, kind_gains
from hetcov.cosim.master import run
from hetcov.errors import HetcovError
from hetcov.fmus.build import fmu_path
from hetcov.results.reader import read_run
from hetcov.scenario import load_scenario
from tests.test_external_fmus import _load_builder

ROOT = Path(__file__).resolve().parents[1]
CH3 = ROOT / "configs/thesis/ch3_uniform_random.yaml"
EXAMPLE = ROOT / "configs/examples/external_plant.yaml"
LIBCOSIM_RUNNER = """
import json, sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
ssp, steps, starts, setpoint = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3]), json.loads(sys.argv[4])
ex = CosimExecution.from_ssp_file(ssp)
observer = CosimObserver.create_last_value()
ex.add_observer(observer)
override = CosimManipulator.create_override()
ex.add_manipulator(override)
index = {s.name.decode(): s.index for s in ex.slave_infos()}
var = {c: {v.name.decode(): v for v in ex.slave_variables(i)} for c, i in index.items()}
for key, value in starts.items():
    c, n = key.split(".")
    assert ex.real_initial_value(index[c], var[c][n].reference, float(value))
outputs = [var["plant"][n].reference for n in ("x", "y", "heading", "vx", "vy")]
refs = [var["controller"][n].reference for n in ("x_ref", "y_ref")]
rows = []
for k in range(steps):
    assert override.slave_real_values(index["controller"], refs, setpoint)
    assert ex.step(1)
    rows.append(observer.last_real_values(index["plant"], outputs))
print(json.dumps(rows))
"""


def split(kind, coupling="gauss-seidel"):
    """Our controller and plant of `kind`, connected, as a scenario's system."""
    return {"components": [{"name": "controller", "model": CONTROLLER_MODELS[kind]},
                           {"name": "plant", "model": PLANT_MODELS[kind]}],
            "connections": [{"output": a, "input": b} for a, b in SPLIT_CONNECTIONS[kind]],
            "coupling": coupling}


def parameters(kind, solver_step=0.01):
    p = dict(kind_gains(kind), x0=1.0, y0=2.0, heading0=0.4, solver_step=solver_step)
    if kind == "unicycle":
        p["controller"] = 0
    if kind == "double_integrator":
        p.update(vx0=0.5, vy0=-0.3)
    return p


def trajectory(agent, steps=80, h=0.05, target=(6.0, 7.0)):
    agent.initialize()
    try:
        return np.array([agent.step(k * h, h, *target, 1.0) for k in range(steps)])
    finally:
        agent.close()


@pytest.fixture(scope="module")
def external(tmp_path_factory):
    return _load_builder().build(tmp_path_factory.mktemp("system-fmus"))


# --- the split FMUs against the combined FMU -------------------------------------------------------

@pytest.mark.parametrize("kind", KINDS)
def test_model_exchange_coupling_is_the_combined_fmu(kind):
    p = parameters(kind)
    a = trajectory(SystemAgent(split(kind), "split", p, coupling="model-exchange"))
    b = trajectory(FmuAgent(fmu_path(kind), "combined", p))
    assert np.ptp(a[:, 0]) > 1.0
    assert np.abs(a - b).max() < 1e-12


@pytest.mark.parametrize("kind", KINDS)
def test_co_simulation_couplings_hold_the_command_and_converge_at_first_order(kind):
    """Gauss-Seidel and Jacobi hold the command over each solver_step: the difference to the combined
    FMU halves with the step (first order), and Jacobi's extra micro-step delay makes it larger."""
    errors = {}
    for coupling in ("gauss-seidel", "jacobi"):
        for step in (0.01, 0.005):
            p = parameters(kind, step)
            a = trajectory(SystemAgent(split(kind), "split", p, coupling=coupling))
            b = trajectory(FmuAgent(fmu_path(kind), "combined", p))
            errors[coupling, step] = np.abs(a[:, :2] - b[:, :2]).max()
    for coupling in ("gauss-seidel", "jacobi"):
        ratio = errors[coupling, 0.01] / errors[coupling, 0.005]
        assert 1.7 < ratio < 2.3, (coupling, ratio)
    assert errors["jacobi", 0.01] > errors["gauss-seidel", 0.01]


def _split_scenario(tmp_path, coupling):
    data = yaml.safe_load(CH3.read_text())
    for g in data["agents"]:
        g.update(split(g["kind"], coupling))
    path = tmp_path / f"ch3_split_{coupling}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.slow
def test_controller_and_plant_fmus_reproduce_the_combined_fmus_on_ch3(tmp_path):
    runs = {}
    for name, path in (("combined", CH3), ("split", _split_scenario(tmp_path, "model-exchange"))):
        scenario = load_scenario(path)
        check_agents(scenario.agents, scenario.source)
        run(scenario, tmp_path / name)
        runs[name] = read_run(tmp_path / name)
    a, b = runs["combined"], runs["split"]
    assert a["summary"]["status"] == b["summary"]["status"] == "converged"
    assert a["positions"].shape == b["positions"].shape and len(a["t"]) > 500
    assert np.abs(a["positions"] - b["positions"]).max() < 1e-6        # measured: 9e-14
    assert np.abs(a["velocities"] - b["velocities"]).max() < 1e-6


# --- SSP: hetcov fmus export-ssp, libcosim -----------------------------------------------------------

def hetcov(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hetcov.cli", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ssp")
    out = {}
    for kind in KINDS:
        out[kind] = folder / f"{kind}.ssp"
        proc = hetcov("fmus", "export-ssp", kind, "--out", str(out[kind]))
        assert proc.returncode == 0 and proc.stdout.strip() == str(out[kind]), proc.stderr
    return out


def test_export_ssp_never_overwrites(packages):
    proc = hetcov("fmus", "export-ssp", "unicycle", "--out", str(packages["unicycle"]))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "exists; choose another --out or pass --force" in proc.stderr


@pytest.mark.parametrize("kind", KINDS)
def test_libcosim_runs_the_exported_ssp_as_hetcov_steps_it(packages, kind, tmp_path):
    """libcosim (its own SSP reader and fixed-step master, in a subprocess) and hetcov's Jacobi
    coupling of the same package: the same trajectory to the bit."""
    steps = 300
    starts = {"plant.x0": 1.0, "plant.y0": 2.0, "controller.x_ref": 1.0, "controller.y_ref": 2.0}
    runner = tmp_path / "libcosim_runner.py"
    runner.write_text(LIBCOSIM_RUNNER)
    proc = subprocess.run([sys.executable, str(runner), str(packages[kind]), str(steps), json.dumps(starts),
                           "[5.0, 4.0]"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    libcosim = np.array(json.loads(proc.stdout))
    ns = 10_000_000                                # libcosim's clock: integer nanoseconds
    agent = SystemAgent({"ssp": str(packages[kind])}, "ssp", {"x0": 1.0, "y0": 2.0, "solver_step": 0.01},
                        coupling="jacobi")
    agent.initialize()
    ours = np.array([agent.step(k * ns / 1e9, (k + 1) * ns / 1e9 - k * ns / 1e9, 5.0, 4.0, 1.0)
                     for k in range(steps)])
    agent.close()
    assert np.ptp(ours[:, 0]) > 2.0
    assert np.array_equal(ours, libcosim)


def test_an_ssp_group_runs_like_components(packages, tmp_path):
    text = ("agents:\n  - kind: unicycle\n    positions: [[2, 2], [8, 7]]\n    {system}\n"
            "timing: {{stop_time: 3}}\n")
    inline = yaml.safe_dump(split("unicycle", "jacobi"), default_flow_style=True, width=10_000).strip()[1:-1]
    poses = {}
    for name, system in (("ssp", f"ssp: {packages['unicycle']}\n    coupling: jacobi"),
                         ("components", inline.replace(", connections", "\n    connections")
                          .replace(", coupling", "\n    coupling"))):
        path = tmp_path / f"{name}.yaml"
        path.write_text(text.format(system=system))
        scenario = load_scenario(path)
        check_agents(scenario.agents, scenario.source)
        run(scenario, tmp_path / name)
        poses[name] = read_run(tmp_path / name)["positions"]
    assert poses["ssp"].shape == poses["components"].shape and len(poses["ssp"]) > 10
    assert np.array_equal(poses["ssp"], poses["components"])


# --- bad systems: one line each ----------------------------------------------------------------------

def _rewrite(ssp, out, change=None, drop=None):
    with zipfile.ZipFile(ssp) as z, zipfile.ZipFile(out, "w") as w:
        for item in z.namelist():
            if item == drop:
                continue
            data = z.read(item)
            if item == "SystemStructure.ssd" and change:
                data = data.replace(*change)
            w.writestr(item, data)
    return out


def _refusal(tmp_path, group, name="bad"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"agents": [{"kind": "unicycle", "positions": [[1, 2]], **group}]}))
    proc = hetcov("run", str(path), "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith(f"hetcov: error: {path}: agents.0.") and proc.stdout == ""
    assert not (tmp_path / "run").exists()
    return proc.stderr


def test_missing_fmu_in_the_package(packages, tmp_path):
    bad = _rewrite(packages["unicycle"], tmp_path / "bad.ssp", drop="resources/unicycle_plant.fmu")
    err = _refusal(tmp_path, {"ssp": str(bad)})
    assert ("agents.0.ssp: bad.ssp: component 'plant': its FMU resources/unicycle_plant.fmu is not in the "
            "package; it holds resources/unicycle_controller.fmu") in err


def test_ssp_connection_to_an_unknown_connector(packages, tmp_path):
    bad = _rewrite(packages["unicycle"], tmp_path / "bad.ssp",
                   change=(b'endElement="plant" endConnector="v_cmd"', b'endElement="plant" endConnector="speed"'))
    err = _refusal(tmp_path, {"ssp": str(bad)})
    assert "agents.0.ssp: bad.ssp: connection 4 (controller.v_cmd -> plant.speed): component 'plant' " \
           "declares no connector 'speed'" in err


def test_scenario_connection_to_an_unknown_connector(tmp_path):
    system = split("unicycle")
    system["connections"][2]["output"] = "plant.yaw"
    err = _refusal(tmp_path, system)
    assert "agents.0.connections.2.output: component 'plant' has no variable 'yaw'; its outputs: x, y," in err


def test_causality_mismatch(tmp_path):
    system = split("unicycle")
    system["connections"][3] = {"output": "plant.x0", "input": "plant.v_cmd"}
    err = _refusal(tmp_path, system)
    assert "agents.0.connections.3.output: 'plant.x0' is a parameter; a connection goes from an output " \
           "to an input" in err


def test_type_mismatch(tmp_path, external):
    system = split("unicycle")
    system["components"].append({"name": "counter", "fmu": str(external["ExtSingleIntegrator.fmu"])})
    system["connections"][0] = {"output": "counter.steps", "input": "controller.x"}
    system["mapping"] = {"set": {"counter.u_x_target": 0, "counter.u_y_target": 0}}
    err = _refusal(tmp_path, system)
    assert "agents.0.connections.0.input: type mismatch: 'counter.steps' is Integer, 'controller.x' is Real" in err


def test_unconnected_input(tmp_path):
    system = split("unicycle")
    del system["connections"][4]
    err = _refusal(tmp_path, system)
    assert "agents.0.connections: input 'plant.omega_cmd' is not connected" in err


def test_algebraic_loop_through_an_fmu_without_declared_dependencies(tmp_path, external):
    group = yaml.safe_load(EXAMPLE.read_text())["agents"][2]
    group["components"][1]["fmu"] = str(external["ExtDiffDrive.fmu"])
    del group["components"][1]["feedthrough"]
    group = {k: v for k, v in group.items() if k not in ("positions", "headings", "kind")}
    err = _refusal(tmp_path, group)
    assert "agents.0.connections: algebraic loop: " in err
    assert "plant declares no output dependencies" in err and "`feedthrough: false`" in err


def test_composition_errors_name_the_field():
    system = split("single_integrator")
    system["connections"].append({"output": "plant.x", "input": "controller.x"})
    with pytest.raises(CompositionError) as err:
        SystemAgent(system, "s", parameters("single_integrator"))
    assert err.value.field == "connections.4.input" and "driven already, by plant.x -> controller.x" in str(err.value)


# --- the external differential-drive plant --------------------------------------------------------

def test_diff_drive_wheels_follow_their_setpoints_with_the_motor_lag(external):
    """Constant commands: each wheel speed w(t) = w* (1 - exp(-t/tau)), so straight ahead the distance
    is r w* (t - tau (1 - exp(-t/tau)))."""
    from fmpy import simulate_fmu
    v, r, tau, t_end = 0.5, 0.1, 0.3, 2.0
    result = simulate_fmu(str(external["ExtDiffDrive.fmu"]), stop_time=t_end, step_size=0.01, output_interval=0.01,
                          start_values={"cmd_speed": v, "motor_tau": tau, "wheel_radius": r},
                          output=["pos_e", "pos_n", "wheel_l", "wheel_r"])
    t = result["time"]
    w = v / r * (1 - np.exp(-t / tau))
    assert np.abs(result["wheel_l"] - w).max() < 1e-9 and np.abs(result["wheel_r"] - w).max() < 1e-9
    assert np.abs(result["pos_e"] - v * (t - tau * (1 - np.exp(-t / tau)))).max() < 1e-9
    assert np.abs(result["pos_n"]).max() == 0.0
    limited = simulate_fmu(str(external["ExtDiffDrive.fmu"]), stop_time=1.0, step_size=0.01,
                           start_values={"cmd_speed": 5.0, "motor_tau": 0.0, "wheel_max": 10.0},
                           output=["pos_e", "wheel_r"])
    assert limited["wheel_r"][-1] == 10.0 and limited["pos_e"][-1] == pytest.approx(1.0, abs=1e-12)


@pytest.fixture(scope="module")
def example_dir(tmp_path_factory, external):
    d = tmp_path_factory.mktemp("external-plant")
    shutil.copy(EXAMPLE, d / EXAMPLE.name)
    (d / "configs/examples/fmus").mkdir(parents=True)
    shutil.copy(external["ExtDiffDrive.fmu"], d / "configs/examples/fmus/ExtDiffDrive.fmu")
    return d


@pytest.mark.slow
def test_external_plant_example_with_and_without_the_lag(example_dir, monkeypatch):
    monkeypatch.chdir(example_dir)
    finals = {}
    for tau in (0.3, 0.0):
        out = example_dir / f"tau{tau}"
        proc = hetcov("run", EXAMPLE.name, "--out", str(out), "--quiet", "--set",
                      f"agents.2.components.1.set.motor_tau={tau}", "--set", "timing.stop_time=30", cwd=example_dir)
        assert proc.returncode == 0, proc.stderr
        r = read_run(out)
        speed = np.hypot(*np.moveaxis(r["velocities"][:, 10:], -1, 0))
        assert speed.max() <= 0.1 * 10.0 * (1 + 1e-9) + 0.05     # wheel_max bounds v (finite differences)
        finals[tau] = r["positions"][:, 10:]
    assert np.abs(finals[0.3] - finals[0.0]).max() > 0.1             # the lag changes the paths


@pytest.mark.slow
def test_a_system_group_through_zenoh_gives_the_in_process_trajectories(example_dir):
    runs = {}
    for kind in ("inprocess", "zenoh"):
        out = example_dir / f"z_{kind}"
        proc = hetcov("run", EXAMPLE.name, "--transport", kind, "--set", "timing.stop_time=2", "--out", str(out),
                      "--quiet", cwd=example_dir)
        assert proc.returncode == 0, proc.stderr
        runs[kind] = np.load(out / "timeseries.npz")["positions"]
    assert runs["inprocess"].shape == runs["zenoh"].shape and len(runs["zenoh"]) > 10
    assert np.abs(runs["inprocess"] - runs["zenoh"]).max() < 1e-9


def test_scenario_keys_of_a_system(tmp_path):
    with pytest.raises(HetcovError, match="coupling: is for a system of FMUs"):
        load_scenario(CH3, ["agents.0.coupling=jacobi"])
    system = split("double_integrator")
    del system["coupling"]
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"agents": [{"kind": "double_integrator", "positions": [[1, 2]], **system}]}))
    (spec,) = load_scenario(path).agents
    assert spec.fmu is None and spec.system["coupling"] == "gauss-seidel"
    assert spec.system["components"][0] == {"name": "controller", "fmu": None, "model": "double_integrator_controller",
                                            "set": {}, "feedthrough": None}
    assert spec.parameters["k1"] == 3.0 and spec.parameters["k2"] == 2.0


def test_ssp_system_connectors_with_linear_transformations(packages, tmp_path):
    """System connectors of an SSP package, reached through connections with linear transformations
    (controller.x_ref = 2 goal_x + 1, east = 0.5 plant.x), mapped back by the contract's scale and
    offset: the same agent as the package without them."""
    connectors = (b'<ssd:Connectors><ssd:Connector name="goal_x" kind="input"><ssc:Real/></ssd:Connector>'
                  b'<ssd:Connector name="east" kind="output"><ssc:Real/></ssd:Connector></ssd:Connectors>')
    wires = (b'<ssd:Connection startConnector="goal_x" endElement="controller" endConnector="x_ref">'
             b'<ssc:LinearTransformation factor="2" offset="1"/></ssd:Connection>'
             b'<ssd:Connection startElement="plant" startConnector="x" endConnector="east">'
             b'<ssc:LinearTransformation factor="0.5"/></ssd:Connection></ssd:Connections>')
    with zipfile.ZipFile(packages["unicycle"]) as z:
        ssd = z.read("SystemStructure.ssd")
    head, rest = ssd.split(b"<ssd:Elements>", 1)
    ssd = head + connectors + b"<ssd:Elements>" + rest.replace(b"</ssd:Connections>", wires, 1)
    outer = _rewrite(packages["unicycle"], tmp_path / "outer.ssp", change=(
        zipfile.ZipFile(packages["unicycle"]).read("SystemStructure.ssd"), ssd))
    mapping = {"inputs": {"x_ref": {"name": "goal_x", "scale": 2.0, "offset": 1.0}},
               "outputs": {"x": {"name": "east", "scale": 2.0}}}
    p = parameters("unicycle")
    a = trajectory(SystemAgent({"ssp": str(outer)}, "outer", p, mapping=mapping))
    b = trajectory(SystemAgent({"ssp": str(packages["unicycle"])}, "plain", p))
    assert np.ptp(a[:, 0]) > 1.0
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
