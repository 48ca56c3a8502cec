"""Runs that cannot be fooled: a forger process on the bus changes nothing, and agents started from
another scenario (other gains, another FMU) are refused, each with one line naming the difference."""

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from hetcov.agents.bus import free_endpoint
from hetcov.fmus.build import fmu_path
from hetcov.scenario.schema import Transport
from hetcov.transport.zenoh import ZenohTransport
from zenoh_support import drive, gone, make_specs, reference  # noqa: F401 (fixture)

HERE = Path(__file__).resolve().parent


def start_router(endpoint):
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "router", "--listen", endpoint],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert "listening" in proc.stdout.readline()
    return proc


@pytest.mark.slow
def test_a_forger_on_the_bus_changes_nothing_and_every_forgery_is_counted(make_specs, tmp_path):
    specs = make_specs(3)
    steps = 30
    ref = reference(specs, steps)
    endpoint = free_endpoint()
    router = start_router(endpoint)
    ready, trigger, done = tmp_path / "ready", tmp_path / "go", tmp_path / "done"
    forger = subprocess.Popen([sys.executable, str(HERE / "forger.py"), endpoint, str(ready),
                               str(tmp_path / "run" / "bus.json"), str(trigger), str(done)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 30
    while not ready.exists():                 # listening before the run starts: it sees the INITs
        assert forger.poll() is None and time.monotonic() < deadline, forger.stdout.read()
        time.sleep(0.02)
    tr = ZenohTransport(Transport.parse({"connect": endpoint}), run_dir=tmp_path / "run")

    def attack(k, transport):
        if k == 15:
            trigger.touch()
            limit = time.monotonic() + 20
            while not done.exists() and forger.poll() is None and time.monotonic() < limit:
                time.sleep(0.01)
        time.sleep(0.01)

    try:
        got, results = drive(tr, specs, steps, attack)
    finally:
        tr.close()
        if forger.poll() is None:
            forger.kill()
        router.terminate()
        router.wait(10)
    assert forger.wait(10) == 0, forger.stdout.read()
    sent = json.loads(done.read_text())
    assert len(sent) == 12
    assert got.tobytes() == ref.tobytes()                        # nothing moved, bit for bit
    assert all(r.alive.all() and not r.lost for r in results)   # nobody was ended or dropped
    stats = tr.stats
    # per receiver: 3 agents drop each STEP and BYE, agent 1 the INITs, the master the POSE/READY
    assert stats["dropped_by_type"] == {"STEP": 3 * 3, "BYE": 3 * 2, "INIT": 3, "POSE": 3, "READY": 1}
    assert stats["dropped_by_reason"] == {"unsigned": 1, "bad signature": 1, "replayed": 2}
    assert stats["dropped_messages"] == 22
    assert gone(forger.pid)


def write(path, data):
    path.write_text(yaml.safe_dump(data))
    return path


def three(**group_changes):
    groups = [{"kind": "single_integrator", "positions": [[1, 1], [8, 2]], "gains": {"k": 6}},
              {"kind": "unicycle", "positions": [[4, 7]], "headings": [0.5]}]
    for index, change in group_changes.items():
        groups[int(index[1:])].update(change)
    return {"name": "three", "agents": groups,
            "timing": {"stop_time": 2.0, "tolerance": 0.0},
            "transport": {"kind": "zenoh", "spawn": False, "start_timeout": 60}}


@pytest.mark.slow
def test_agents_from_another_scenario_are_refused(tmp_path):
    run_scenario = write(tmp_path / "run.yaml", three())
    other_gains = write(tmp_path / "gains.yaml", three(g0={"gains": {"k": 4}}))
    own_fmu = tmp_path / "unicycle.fmu"
    shutil.copy(fmu_path("unicycle"), own_fmu)
    other_fmu = write(tmp_path / "fmu.yaml", three(g1={"fmu": str(own_fmu)}))
    out = tmp_path / "out"
    master = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(run_scenario), "--out", str(out)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "bus.json").exists():
        assert master.poll() is None and time.monotonic() < deadline, master.communicate()
        time.sleep(0.05)

    def agent(scenario, i):
        return subprocess.Popen([sys.executable, "-m", "hetcov.cli", "agent", "--scenario", str(scenario),
                                 "--id", str(i), "--bus", str(out / "bus.json")],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    good = agent(run_scenario, 1)
    bad_gains, bad_fmu = agent(other_gains, 0), agent(other_fmu, 2)
    out_master, err_master = master.communicate(timeout=120)
    results = {name: (p.wait(30), p.stderr.read()) for name, p in
               (("good", good), ("gains", bad_gains), ("fmu", bad_fmu))}
    assert master.returncode == 0, err_master
    assert results["good"][0] == 0
    code, err = results["gains"]
    assert code == 2 and err.count("\n") == 1, err
    assert "refused" in err and "parameters k: 4.0 here, 6.0 in the run" in err
    code, err = results["fmu"]
    assert code == 2 and err.count("\n") == 1, err
    assert "model: FMU sha256" in err and "hetcov unicycle model" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert [a["alive"] for a in summary["agents"]] == [False, True, False]
    refused = {r["id"]: r["reason"] for r in summary["agents_refused"]}
    assert sorted(refused) == [0, 2] and "k: 4.0 here" in refused[0]
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert sorted(e["id"] for e in events if e["event"] == "agent_refused") == [0, 2]
    assert not any(e["event"] == "agent_joined" for e in events)
    assert "agent 0 refused: " in out_master and "agent 2 refused: " in out_master
    positions = np.load(out / "timeseries.npz")["positions"]
    assert np.all(positions[:, 0] == [1, 1]) and np.all(positions[:, 2] == [4, 7])   # never moved


@pytest.mark.slow
def test_an_agent_without_the_run_key_says_so_in_one_line(tmp_path):
    scenario = write(tmp_path / "run.yaml", three())
    endpoint = free_endpoint()
    out = tmp_path / "out"
    master = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(scenario), "--out", str(out),
                               "--quiet", "--set", f"transport.listen={endpoint}",
                               "--set", "transport.start_timeout=8"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    agents = [subprocess.Popen([sys.executable, "-m", "hetcov.cli", "agent", "--scenario", str(scenario),
                                "--id", str(i), "--connect", endpoint, "--wait", "20"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(3)]
    results = [(p.wait(60), p.stderr.read()) for p in agents]
    master.communicate(timeout=60)
    for code, err in results:
        assert code == 2 and err.count("\n") == 1, err
        assert "the run's messages are signed: give its key (--key-file FILE" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "fault"
