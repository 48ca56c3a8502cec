"""Processes hosting several agents (agents/host_process.py): one POSES per host per step, the same
trajectories to the bit, and every agent still checked, lost and rejoined by itself."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from hetcov.agents import bus, keys as K, protocol as P
from hetcov.agents.host_process import parse_ids
from hetcov.scenario import load_scenario
from hetcov.scenario.schema import Transport
from hetcov.transport.zenoh import ZenohTransport
from hetcov.view.follow_zenoh import ZenohFeed
from hetcov.view.scene import Scene
from zenoh_support import drive, gone, make_specs, reference, setpoints_for  # noqa: F401 (fixture)

H = 0.05
ENV = dict(os.environ)


def test_poses_carry_several_agents_signed_once_and_counted_per_host():
    key = bytes(range(32))
    host, master = P.Codec(7, P.host_sender([4, 2, 3]), key), P.Codec(7, P.MASTER, key)
    entries = np.zeros(3, dtype=P.POSE_ENTRY)
    entries["id"] = [2, 3, 4]
    entries["dropped"][1] = [1, 0, 0, 2]
    entries["t"] = 0.25
    entries["pose"] = np.arange(15.0).reshape(3, 5) / 7
    buf = host.poses(5, entries)
    assert len(buf) == P.HEADER.size + 4 + 3 * 68 + P.TAG_SIZE
    msg = master.decode(buf)
    assert (msg.type, msg.k, msg.sender, msg.count) == (P.POSES, 5, P.HOST | 2, 3)
    assert msg.entries.tobytes() == entries.tobytes()              # every double bit for bit
    master.check_replay(msg)
    with pytest.raises(P.ProtocolError) as replay:
        master.check_replay(master.decode(buf))
    assert replay.value.reason == P.REPLAYED
    forged = bytearray(buf)
    forged[P.HEADER.size + 20] ^= 1
    with pytest.raises(P.ProtocolError) as bad:
        master.decode(bytes(forged))
    assert bad.value.reason == P.BAD_SIGNATURE
    short = P.Codec(7, P.HOST | 2).poses(1, entries)[:-10]
    with pytest.raises(P.ProtocolError) as malformed:
        P.Codec(7, P.MASTER).decode(short)
    assert malformed.value.reason == P.MALFORMED
    assert P.QOS[P.POSES] == P.QOS[P.POSE] and P.NAMES[P.POSES] == "POSES" and P.POSES == 9


def test_a_step_of_many_entries_finds_each_agent_as_one_of_few():
    codec = P.Codec(1, P.MASTER)
    ids = np.array([5, 0, 9] + list(range(100, 140)))
    sp, m = np.random.default_rng(0).random((len(ids), 2)), np.arange(len(ids)) / 3
    many = codec.decode(codec.step(0, 0.0, H, ids, sp, m))
    few = codec.decode(codec.step(0, 0.0, H, ids[:3], sp[:3], m[:3]))
    for j, agent_id in enumerate(ids[:3]):
        assert many.entry(int(agent_id)) == few.entry(int(agent_id)) == (sp[j, 0], sp[j, 1], m[j])
    assert many.entry(1) is None and few.entry(1) is None


def test_ids_lists():
    assert parse_ids("0-3") == [0, 1, 2, 3] and parse_ids("7, 0,3,5-6") == [0, 3, 5, 6, 7]
    for bad in ("", "a", "3-1", "-2", "1-", "0-99999999"):
        with pytest.raises(ValueError):
            parse_ids(bad)


def test_processes_setting():
    assert Transport.parse({}).process_count(15, 2) is None
    assert Transport.parse({"processes": "per-core"}).process_count(15, 2) == 2
    assert Transport.parse({"processes": 4}).process_count(3, 2) == 3
    for bad in (0, "per-host", 1.5, True):
        with pytest.raises(ValueError, match="processes"):
            Transport.parse({"processes": bad})


def test_hosts_give_the_in_process_trajectories_to_the_bit(make_specs, tmp_path):
    specs = make_specs(7)
    ref = reference(specs, 20)
    tr = ZenohTransport(Transport.parse({"processes": 2}), run_dir=tmp_path)
    seen = {}

    def look(k, transport):
        if k == 3:
            seen["procs"] = {i: p.pid for i, p in transport._procs.items()}
            seen["logs"] = sorted(p.name for p in (tmp_path / "logs").iterdir())

    try:
        got, results = drive(tr, specs, 20, look)
    finally:
        tr.close()
    assert got.tobytes() == ref.tobytes()
    assert all(r.alive.all() for r in results)
    assert tr.stats["dropped_messages"] == 0
    assert seen["logs"] == ["agents0-3.log", "agents4-6.log", "launcher.log"]
    assert len(set(seen["procs"].values())) == 2 and seen["procs"][0] == seen["procs"][3] != seen["procs"][4]
    assert all(gone(pid) for pid in seen["procs"].values())


def test_forged_and_replayed_poses_change_nothing(make_specs, tmp_path):
    """A session without the run key sends POSES moving every agent by 9: unsigned, signed with
    another key, and a genuine POSES of the run recorded and replayed. All are dropped and counted."""
    specs = make_specs(6)
    ref = reference(specs, 12)
    tr = ZenohTransport(Transport.parse({"processes": 2}), run_dir=tmp_path)
    spy = {}

    def forge(k, transport):
        if k == 2:
            info = json.loads((tmp_path / "bus.json").read_text())
            spy["session"] = s = bus.open_session(bus.make_config("client", connect=info["endpoint"]))
            spy["seen"] = seen = []
            spy["sub"] = s.declare_subscriber(info["keys"]["poses"].format(sender="*"),
                                              bus.callback(lambda sample: seen.append(
                                                  (str(sample.key_expr), sample.payload.to_bytes()))))
            time.sleep(0.3)
        if k == 6:
            info = json.loads((tmp_path / "bus.json").read_text())
            key, genuine = spy["seen"][0]
            sender = P.HEADER.unpack_from(genuine)[4]
            entries = np.zeros(3, dtype=P.POSE_ENTRY)
            entries["id"] = [0, 1, 2]
            entries["pose"] = 9.0
            run_id = int(info["run_id"], 16)
            s = spy["session"]
            for codec in (P.Codec(run_id, sender), P.Codec(run_id, sender, bytes(32))):
                s.put(key, codec.poses(k + 1, entries))
            s.put(key, genuine)
            time.sleep(0.3)

    try:
        got, results = drive(tr, specs, 12, forge)
    finally:
        tr.close()
        spy["sub"].undeclare()
        spy["session"].close()
    assert got.tobytes() == ref.tobytes() and all(r.alive.all() for r in results)
    assert tr.stats["dropped_by_type"] == {"POSES": 3}
    assert tr.stats["dropped_by_reason"] == {P.UNSIGNED: 1, P.BAD_SIGNATURE: 1, P.REPLAYED: 1}


def test_a_faulting_fmu_in_a_host_loses_that_agent_alone(make_specs, tmp_path):
    """A NaN setpoint makes agent 5's fmi2SetReal fail at step 3: the agent leaves the bus as its
    own process does by exiting, the host's other agents step on, with the in-process trajectories."""
    specs = make_specs(6)
    ref = reference(specs, 8)
    outcome = {}
    for processes in ("per-agent", 1):
        tr = ZenohTransport(Transport.parse({"processes": processes}), run_dir=tmp_path / str(processes))
        poses = [tr.start(specs, 0.0)]
        try:
            for k in range(8):
                sp, m = setpoints_for(k, 6)
                if k == 3:
                    sp[5, 0] = np.nan
                result = tr.step(k, k * H, H, sp, m)
                poses.append(result.poses)
            host = tr._procs[0]
            running = host.poll() is None
        finally:
            tr.close()
        lost = [(e["id"], e["time"], e["why"]) for e in tr.stats["agents_lost"]]
        outcome[processes] = (lost, result.alive.tolist(), np.array(poses)[:, :5].tobytes(), running)
    assert outcome["per-agent"] == outcome[1]
    assert outcome[1][0] == [(5, 0.2, "left the bus")] and outcome[1][3]
    assert outcome[1][2] == ref[:, :5].tobytes()
    assert host.returncode == 1
    log = (tmp_path / "1" / "logs" / "agents0-5.log").read_text().splitlines()
    assert [line.split(":")[0] for line in log if line.startswith("hetcov")] == ["hetcov agent 5"], log
    assert "FMU failed at t=0.15: fmi2SetReal failed" in log[-1]


def _scenario(path, shift=0.0):
    groups = "".join(f"  - {{kind: {kind}, positions: [[{1 + i + (shift if i == 4 else 0)}, {2 + 0.5 * i}]]}}\n"
                     for i, kind in enumerate(["single_integrator", "double_integrator", "unicycle"] * 2))
    path.write_text(f"name: hosts\nagents:\n{groups}")
    return path


def _host(scenario, ids, run_dir):
    return subprocess.Popen([sys.executable, "-m", "hetcov.cli", "agent", "--scenario", str(scenario),
                             "--ids", ids, "--bus", str(run_dir / "bus.json")], env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _start(tr, specs, run_dir):
    box = {}
    starter = threading.Thread(target=lambda: box.setdefault("poses", tr.start(specs, 0.0)))
    starter.start()
    deadline = time.monotonic() + 20
    while not (run_dir / "bus.json").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    return starter, box


@pytest.mark.slow
def test_killing_a_host_loses_its_agents_which_rejoin_one_by_one_when_it_comes_back(tmp_path):
    scenario = _scenario(tmp_path / "hosts.yaml")
    specs = load_scenario(scenario).agents
    run_dir = tmp_path / "run"
    tr = ZenohTransport(Transport.parse({"spawn": False, "start_timeout": 30}), run_dir=run_dir)
    starter, box = _start(tr, specs, run_dir)
    first, second = _host(scenario, "0-2", run_dir), _host(scenario, "3,4,5", run_dir)
    starter.join(30)
    again = None
    lost_at = joined_at = None
    try:
        assert "poses" in box and tr.alive().all()
        deadline = time.monotonic() + 30
        for k in range(100000):
            if time.monotonic() > deadline:
                break
            if k == 5:
                first.kill()
                first.wait()
            if lost_at is not None and again is None:
                again = _host(scenario, "0-2", run_dir)
            sp, m = setpoints_for(k, 6)
            result = tr.step(k, k * H, H, sp, m)
            time.sleep(0.01)
            if lost_at is None and not result.alive[:3].any():
                lost_at = k
            if lost_at is not None and result.alive.all():
                joined_at = k
                break
        assert lost_at is not None and joined_at is not None, tr.stats
        for _ in range(5):
            result = tr.step(joined_at + 1, (joined_at + 1) * H, H, *setpoints_for(joined_at + 1, 6))
            joined_at += 1
        assert result.alive.all()
    finally:
        tr.close()
    lost = tr.stats["agents_lost"]
    assert sorted(e["id"] for e in lost) == [0, 1, 2] and all(e["why"] == "left the bus" for e in lost)
    assert sorted(e["id"] for e in tr.stats["agents_joined"]) == [0, 1, 2]
    assert second.wait(10) == 0 and again.wait(10) == 0, (second.stdout.read(), again.stdout.read())


@pytest.mark.slow
def test_a_hosted_agent_of_another_identity_is_refused_alone(tmp_path):
    """The host's scenario starts agent 4 elsewhere: agent 4 answers REFUSE for itself, agents 3 and
    5 of the same process join and step with the run's trajectories."""
    scenario = _scenario(tmp_path / "hosts.yaml")
    other = _scenario(tmp_path / "other.yaml", shift=0.5)
    specs = load_scenario(scenario).agents
    ref = reference(specs, 10)
    run_dir = tmp_path / "run"
    tr = ZenohTransport(Transport.parse({"spawn": False, "start_timeout": 30}), run_dir=run_dir)
    starter, box = _start(tr, specs, run_dir)
    hosts = [_host(scenario, "0-2", run_dir), _host(other, "3-5", run_dir)]
    starter.join(30)
    try:
        poses = [box["poses"]]
        for k in range(10):
            poses.append(tr.step(k, k * H, H, *setpoints_for(k, 6)).poses)
        alive = tr.alive()
    finally:
        tr.close()
    assert alive.tolist() == [True] * 4 + [False, True]
    assert [e["id"] for e in tr.stats["agents_refused"]] == [4]
    assert "start" in tr.stats["agents_refused"][0]["reason"]
    poses = np.array(poses)
    keep = [0, 1, 2, 3, 5]
    assert poses[:, keep].tobytes() == ref[:, keep].tobytes()
    codes = [p.wait(10) for p in hosts]
    assert codes == [0, 2], [p.stdout.read() for p in hosts]


def test_agent_ids_that_the_scenario_lacks_are_one_line(tmp_path):
    scenario = _scenario(tmp_path / "hosts.yaml")
    for ids, text in (("4-9", "has no agents 6, 7, 8, 9"), ("x", "--ids: expected ids like")):
        proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "agent", "--scenario", str(scenario),
                               "--ids", ids, "--connect", "tcp/127.0.0.1:9"], env=ENV, capture_output=True,
                              text=True, timeout=60)
        assert proc.returncode == 2 and text in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


def test_the_live_view_reads_the_poses_of_hosts(tmp_path):
    """The read-only bus follower of `hetcov view` assembles frame k from the entries of POSES."""
    scene = Scene({"region": {"preset": "square"}, "density": {"kind": "uniform"},
                   "timing": {"comm_step": 0.1, "outer_period": 0.2}}, tmp_path / "s.yaml", [0, 1, 2],
                  ["unicycle"] * 3)
    run_id, key, endpoint = 0x77, K.write_key_file(tmp_path / "run.key"), bus.free_endpoint()
    master = bus.open_session(bus.make_config("peer", listen=[endpoint]))
    prefix = P.run_prefix("hetcov", run_id)
    (tmp_path / "bus.json").write_text(json.dumps({"endpoint": endpoint, "key_prefix": prefix,
                                                   "run_id": f"{run_id:016x}", "auth": True,
                                                   "key_file": str(tmp_path / "run.key")}))
    feed = ZenohFeed(tmp_path / "bus.json", scene)
    keys, boss = P.keys(prefix), P.Codec(run_id, P.MASTER, key)
    host, lone = P.Codec(run_id, P.host_sender([0, 1]), key), P.Codec(run_id, 2, key)
    try:
        time.sleep(0.5)
        for k in range(2):
            entries = np.zeros(2, dtype=P.POSE_ENTRY)
            entries["id"], entries["t"] = [0, 1], 0.1 * k
            entries["pose"] = [[0.5 + k, 1.0, 0.0, 0.0, 0.0], [1.5 + k, 1.0, 0.0, 0.0, 0.0]]
            master.put(keys["poses"].format(sender=host.sender), host.poses(k, entries))
            master.put(keys["pose"].format(id=2), lone.pose(k, 2, 0.1 * k, [2.5 + k, 1.0, 0.0, 0.0, 0.0]))
            master.put(keys["step"], boss.step(k, 0.1 * k, 0.1, np.arange(3), np.full((3, 2), 5.0), np.ones(3)))
        deadline = time.monotonic() + 5
        while (feed.latest is None or feed.latest[0] < 1) and time.monotonic() < deadline:
            time.sleep(0.02)
        k, _, poses, _, alive, _, _, _ = feed.latest
    finally:
        feed.close()
        master.close()
    assert k == 1 and alive.all() and feed.dropped == 0
    np.testing.assert_array_equal(poses[:, 0], [1.5, 2.5, 3.5])


def test_a_stalled_host_is_asked_again_with_one_step_for_all(make_specs, tmp_path):
    """A host of 40 agents stopped for 0.35 s (less than the timeout): the master repeats the STEP
    once on the shared key, not once per agent, the host answers with one POSES, nobody is lost."""
    specs = make_specs(40)
    ref = reference(specs, 10)
    tr = ZenohTransport(Transport.parse({"processes": 1}), run_dir=tmp_path)

    def pause(k, transport):
        if k == 5:
            pid = transport._procs[0].pid
            os.kill(pid, signal.SIGSTOP)
            threading.Timer(0.35, os.kill, (pid, signal.SIGCONT)).start()

    try:
        got, results = drive(tr, specs, 10, pause)
    finally:
        tr.close()
    assert got.tobytes() == ref.tobytes() and all(r.alive.all() for r in results)
    assert 1 <= tr.stats["resent"] <= 3 and tr.stats["dropped_messages"] == 0, tr.stats
