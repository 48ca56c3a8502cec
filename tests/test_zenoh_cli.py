"""`hetcov run --transport zenoh` and `hetcov agent` end to end, with real processes."""

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hetcov.scenario import load_scenario
from hetcov.transport.inprocess import InProcessTransport
from hetcov.scenario.schema import Transport
from hetcov.transport.zenoh import ZenohTransport
from zenoh_support import command_line, drive, gone

ROOT = Path(__file__).resolve().parents[1]
CH3 = ROOT / "configs" / "thesis" / "ch3_uniform_random.yaml"
ENV = dict(os.environ)


def hetcov(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "hetcov.cli", *args], env=ENV, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.slow
def test_run_ch3_through_zenoh_gives_the_in_process_trajectories(tmp_path):
    runs = {}
    for kind in ("inprocess", "zenoh"):
        out = tmp_path / kind
        proc = hetcov("run", str(CH3), "--transport", kind, "--set", "timing.stop_time=2", "--out", str(out),
                      "--quiet")
        assert proc.returncode == 0, proc.stderr
        runs[kind] = (np.load(out / "timeseries.npz"), json.loads((out / "summary.json").read_text()))
    (a, sa), (b, sb) = runs["inprocess"], runs["zenoh"]
    assert a["positions"].shape == b["positions"].shape and a["positions"].shape[0] > 10
    assert np.abs(a["positions"] - b["positions"]).max() < 1e-9
    assert sb["dropped_messages"] == 0 and sb["agents_lost"] == []
    assert sb["cost_final"] == pytest.approx(sa["cost_final"], abs=1e-12)
    assert not (tmp_path / "zenoh" / "bus.json").exists()


@pytest.mark.slow
def test_hetcov_agent_processes_join_a_master_through_bus_json(tmp_path):
    scenario = tmp_path / "three.yaml"
    scenario.write_text("name: three\nagents:\n"
                        "  - {kind: single_integrator, positions: [[1, 1], [8, 2]]}\n"
                        "  - {kind: unicycle, positions: [[4, 7]], headings: [0.5]}\n")
    specs = load_scenario(scenario).agents
    with InProcessTransport() as tr:
        ref, _ = drive(tr, specs, 10)
    run_dir = tmp_path / "run"
    tr = ZenohTransport(Transport.parse({"spawn": False, "start_timeout": 30}), run_dir=run_dir)
    box = {}
    starter = threading.Thread(target=lambda: box.setdefault("poses", tr.start(specs, 0.0)))
    starter.start()
    deadline = time.monotonic() + 20
    while not (run_dir / "bus.json").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    agents = [subprocess.Popen([sys.executable, "-m", "hetcov.cli", "agent", "--scenario", str(scenario),
                                "--id", str(spec.id), "--bus", str(run_dir / "bus.json")], env=ENV,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for spec in specs]
    starter.join(30)
    try:
        poses = [box["poses"]]
        from zenoh_support import setpoints_for
        for k in range(10):
            sp, m = setpoints_for(k, len(specs))
            poses.append(tr.step(k, k * 0.05, 0.05, sp, m).poses)
    finally:
        tr.close()
    codes = [p.wait(10) for p in agents]
    assert codes == [0] * len(agents), [p.stdout.read() for p in agents]
    assert np.array(poses).tobytes() == ref.tobytes()
    assert all(gone(p.pid) for p in agents)


def test_agent_command_errors_are_one_line(tmp_path):
    scenario = tmp_path / "one.yaml"
    scenario.write_text("agents:\n  - {kind: single_integrator, positions: [[1, 1]]}\n")
    proc = hetcov("agent", "--scenario", str(scenario), "--id", "3", "--connect", "tcp/127.0.0.1:9")
    assert proc.returncode == 2 and "has no agent 3" in proc.stderr and proc.stderr.count("\n") == 1
    proc = hetcov("agent", "--scenario", str(scenario), "--id", "0", "--connect", "tcp/127.0.0.1:9",
                  "--wait", "0.5")
    assert proc.returncode == 2 and "cannot reach tcp/127.0.0.1:9" in proc.stderr
    assert proc.stderr.count("\n") == 1


def agent_pids(run_id):
    """{agent id: pid} of the agent processes of one run, from /proc."""
    pids = {}
    for entry in Path("/proc").iterdir():
        argv = command_line(entry.name) if entry.name.isdigit() else None
        if argv and "hetcov.agents.host" in argv and run_id in argv and not gone(int(entry.name)):
            pids[json.loads(argv[argv.index("--spec") + 1])["id"]] = int(entry.name)
    return pids


def start_run(out, *sets):
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(CH3), "--transport", "zenoh",
                             "--out", str(out), "--quiet", *[a for s in sets for a in ("--set", s)]],
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if (out / "bus.json").exists():
            run_id = json.loads((out / "bus.json").read_text())["run_id"]
            pids = agent_pids(run_id)
            if len(pids) == 15 and (out / "agents.csv").exists() and (out / "agents.csv").stat().st_size:
                return proc, pids
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"run did not come up: {proc.stderr.read()}")


@pytest.mark.slow
def test_killing_an_agent_mid_run_is_recorded_and_the_run_completes(tmp_path):
    out = tmp_path / "run"
    proc, pids = start_run(out, "timing.stop_time=30", "timing.tolerance=0")   # run to stop_time
    os.kill(pids[3], 9)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert [a["id"] for a in summary["agents_lost"]] == [3] and 0 < summary["agents_lost"][0]["time"] < 30
    assert [a["alive"] for a in summary["agents"]].count(False) == 1
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert any(e["event"] == "agent_lost" and e["id"] == 3 for e in events)
    assert all(gone(pid) for pid in pids.values())


@pytest.mark.slow
def test_ctrl_c_ends_the_run_and_every_agent(tmp_path):
    out = tmp_path / "run"
    proc, pids = start_run(out, "timing.stop_time=60")
    proc.send_signal(2)
    proc.communicate(timeout=60)
    assert proc.returncode == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["agents_lost"] == []
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and not all(gone(pid) for pid in pids.values()):
        time.sleep(0.05)
    assert all(gone(pid) for pid in pids.values())
    assert not (out / "bus.json").exists()
