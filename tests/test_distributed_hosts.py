"""Distributed runs across hosts: Linux network namespaces joined by veth links to a bridge, a
`hetcov router` on one host, the master (`hetcov run`) on another, `hetcov agent` processes spread
over two more, real TCP (or TLS) between the hosts' private addresses. This is the README's
"Runs across machines" recipe, command for command.
"""

import json
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from hetcov.agents.keys import write_key_file
from hetcov.bench.cluster import Cluster, spread_team as team
from hetcov.bench.netns import Network, unavailable
from hetcov.cosim.master import run
from hetcov.scenario import load_scenario
from zenoh_support import gone, make_certificates

HOSTS = ["router", "master", "a", "b"]
WHY_NOT = unavailable()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(WHY_NOT is not None, reason=f"no network namespaces: {WHY_NOT}")]


def alternating_hosts(scenario_path):
    """{agent id: host}: the agents of a scenario alternating between hosts a and b."""
    ids = [spec.id for spec in load_scenario(scenario_path).agents]
    return {i: "a" if i % 2 == 0 else "b" for i in ids}


@pytest.fixture
def net():
    network = Network(HOSTS)
    try:
        yield network
    finally:
        network.close()


@pytest.fixture(scope="module")
def certificates(tmp_path_factory):
    return make_certificates(tmp_path_factory.mktemp("pki"), addresses=("10.77.0.1",))


@pytest.fixture(scope="module")
def teams(tmp_path_factory):
    """teams(n, steps) -> (scenario path, in-process positions, in-process summary), made once."""
    folder, made = tmp_path_factory.mktemp("teams"), {}

    def make(n, steps):
        if (n, steps) not in made:
            path = folder / f"team{n}.yaml"
            path.write_text(yaml.safe_dump(team(n, steps, f"team{n}")))
            summary = run(load_scenario(path), folder / f"team{n}.inprocess")
            made[n, steps] = path, np.load(folder / f"team{n}.inprocess" / "timeseries.npz")["positions"], summary
        return made[n, steps]
    return make


def wait(proc, timeout):
    try:
        out, err = proc.communicate(timeout=timeout)
    except Exception:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f"master did not finish in {timeout} s: {err[-2000:]}")
    return proc.returncode, out, err


@pytest.mark.parametrize("n, security", [(15, "tcp"), (15, "tls"), (15, "password"), (60, "tls+password")])
def test_a_run_through_a_router_loses_nothing_and_equals_the_in_process_run(
        net, tmp_path, certificates, teams, n, security):
    steps = 1000
    scenario, ref_positions, ref_summary = teams(n, steps)
    key = tmp_path / "run.key"
    write_key_file(key)                                   # `hetcov key run.key`, copied to every host
    cluster = Cluster(net, tmp_path / "cluster", tls=certificates if "tls" in security else None,
                      users={"alice": "correct-horse"} if "password" in security else None)
    with cluster:
        cluster.start_router()
        out = tmp_path / "run"
        master = cluster.start_master(scenario, out, key_file=key)
        agents = cluster.start_agents(scenario, alternating_hosts(scenario), key_file=key,
                                      logs=tmp_path)
        code, stdout, stderr = wait(master, 600)
        assert code == 0, stderr[-3000:]
        codes = {i: p.wait(30) for i, p in agents.items()}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == steps
    assert summary["agents_lost"] == [] and all(a["alive"] for a in summary["agents"])
    assert summary["dropped_messages"] == 0 and summary["transport"]["auth"] is True
    positions = np.load(out / "timeseries.npz")["positions"]
    assert positions.shape == (steps + 1, n, 2)
    assert positions.tobytes() == ref_positions.tobytes()            # bit for bit
    assert summary["cost_final"] == ref_summary["cost_final"]
    assert codes == {i: 0 for i in agents}, {i: (tmp_path / f"agent{i}.log").read_text() for i, c in codes.items() if c}
    assert not (out / "bus.json").exists()


def events_of(out):
    path = out / "events.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def sim_time(out):
    """The latest simulation time in agents.csv (written at least once a second)."""
    try:
        lines = (out / "agents.csv").read_text().splitlines()
    except OSError:
        return -1.0
    try:
        return float(lines[-1].split(",")[0]) if len(lines) > 1 else -1.0
    except ValueError:
        return float(lines[-2].split(",")[0]) if len(lines) > 2 else -1.0


@pytest.mark.parametrize("outage", [3.0, 14.0], ids=["short", "longer than the zenoh lease"])
def test_a_link_down_loses_exactly_the_agents_behind_it_and_they_rejoin(net, tmp_path, outage):
    """Short: the TCP connections survive, queued messages arrive late and the agents find they
    were dropped. Longer than zenoh's lease (10 s): the router closes their sessions, they connect
    anew when the link is back. The run is ended by SIGTERM once every agent is back."""
    timeout = 0.8
    scenario = tmp_path / "team15.yaml"
    scenario.write_text(yaml.safe_dump(team(15, 10 ** 6, "team15", transport={"timeout": timeout,
                                                                             "on_agent_loss": "continue"})))
    key = tmp_path / "run.key"
    write_key_file(key)
    hosts = alternating_hosts(scenario)
    behind_b = sorted(i for i, h in hosts.items() if h == "b")
    out = tmp_path / "run"

    def until(condition, what, limit=120):
        deadline = time.monotonic() + limit
        while not condition():
            assert master.poll() is None, master.communicate()[1][-3000:]
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            time.sleep(0.1)

    with Cluster(net, tmp_path / "cluster") as cluster:
        cluster.start_router()
        master = cluster.start_master(scenario, out, key_file=key)
        agents = cluster.start_agents(scenario, hosts, key_file=key, logs=tmp_path)
        until(lambda: sim_time(out) >= 5.0, "the run to be under way")
        cut = time.time()
        net.cut("b")                                     # host b's cable pulled ...
        time.sleep(outage)
        during = sim_time(out)
        mended = time.time()
        net.mend("b")                                    # ... and plugged in again
        until(lambda: len([e for e in events_of(out) if e["event"] == "agent_joined"]) >= len(behind_b),
              "the agents to rejoin", limit=60)
        back = sim_time(out)
        until(lambda: sim_time(out) >= back + 5.0, "steps with everybody back")
        master.send_signal(signal.SIGTERM)
        code, _, stderr = wait(master, 60)
        codes = {i: p.wait(30) for i, p in agents.items()}
    assert code == 143, stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    events = events_of(out)
    lost = [e for e in events if e["event"] == "agent_lost"]
    joined = [e for e in events if e["event"] == "agent_joined"]
    assert summary["status"] == "interrupted" and summary["signal"] == "SIGTERM"
    assert sorted(e["id"] for e in lost) == behind_b                # exactly those, each once
    # silent for `timeout` while asked; those that had answered the step the cut fell into are asked
    # again after timeout / 4 and get a full timeout too: at most 1.25 timeout after the cut
    assert all(cut < e["wall"] <= cut + 1.25 * timeout + 0.5 for e in lost), [e["wall"] - cut for e in lost]
    assert max(e["t"] for e in lost) < during                        # the run went on without them
    assert sorted(e["id"] for e in joined) == behind_b
    assert all(e["wall"] > mended for e in joined)
    assert all(a["alive"] for a in summary["agents"])               # all back in the run at the end
    assert [a["id"] for a in summary["agents_lost"]] == [e["id"] for e in lost]
    assert events[-1]["event"] == "stop" and "SIGTERM" in events[-1]["reason"]
    loss_t = {e["id"]: e["t"] for e in lost}
    join_t = {e["id"]: e["t"] for e in joined}
    ts = np.load(out / "timeseries.npz")
    for i in behind_b:                                               # alive in agents.csv says the same
        row = ts["alive"][:, i]
        k_lost, k_back = round(loss_t[i] / 0.05), round(join_t[i] / 0.05)
        assert row[:k_lost].all() and not row[k_lost:k_back].any() and row[k_back:].all()
        assert np.isnan(ts["velocities"][k_lost:k_back, i]).all()
    assert codes == {i: 0 for i in agents}, {i: (tmp_path / f"agent{i}.log").read_text() for i, c in codes.items() if c}
    for i in behind_b:
        if outage < 10:
            assert "asking to join again" in (tmp_path / f"agent{i}.log").read_text()
    assert all(gone(p.pid) for p in agents.values())
