"""`hetcov agent --id N` while agent N is already in the run says so and exits non-zero; the agent
that holds the id and the run go on undisturbed. Real master, real agent processes, real zenoh."""

import os
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from hetcov.scenario import load_scenario
from hetcov.scenario.schema import Transport
from hetcov.transport.inprocess import InProcessTransport
from hetcov.transport.zenoh import ZenohTransport
from zenoh_support import drive, setpoints_for


def agent(scenario, agent_id, bus):
    return subprocess.Popen([sys.executable, "-m", "hetcov.cli", "agent", "--scenario", str(scenario), "--id",
                             str(agent_id), "--bus", str(bus), "--wait", "20"], env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.slow
def test_a_second_agent_with_the_same_id_is_refused(tmp_path):
    scenario = tmp_path / "two.yaml"
    scenario.write_text("agents:\n  - {kind: single_integrator, positions: [[1, 1], [8, 2]]}\n")
    specs = load_scenario(scenario).agents
    with InProcessTransport() as tr:
        reference, _ = drive(tr, specs, 5)
    run_dir = tmp_path / "run"
    master = ZenohTransport(Transport.parse({"spawn": False, "start_timeout": 30}), run_dir=run_dir)
    box = {}
    starter = threading.Thread(target=lambda: box.setdefault("poses", master.start(specs, 0.0)))
    starter.start()
    deadline = time.monotonic() + 20
    while not (run_dir / "bus.json").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    first = [agent(scenario, spec.id, run_dir / "bus.json") for spec in specs]
    starter.join(30)
    try:
        assert "poses" in box, "the agents did not join"
        second = agent(scenario, 1, run_dir / "bus.json")
        _, err = second.communicate(timeout=60)
        assert second.returncode == 2
        assert err.count("\n") == 1 and err.startswith("hetcov: error: agent 1 is already in this run"), err
        poses = [box["poses"]]
        for k in range(5):
            sp, m = setpoints_for(k, len(specs))
            result = master.step(k, k * 0.05, 0.05, sp, m)
            assert not result.lost
            poses.append(result.poses)
    finally:
        master.close()
    assert [p.wait(10) for p in first] == [0, 0]
    assert np.array(poses).tobytes() == reference.tobytes()
