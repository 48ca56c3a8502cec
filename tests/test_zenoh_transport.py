"""ZenohTransport against InProcessTransport with real agent processes on loopback."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from hetcov.agents import bus, protocol as P
from hetcov.agents.host import spec_to_json
from hetcov.errors import RunFault
from hetcov.scenario.schema import Transport
from hetcov.transport.zenoh import ZenohTransport
from zenoh_support import drive, gone, make_specs, reference, setpoints_for, stop  # noqa: F401 (fixture)

ROOT = Path(__file__).resolve().parents[1]
H = 0.05

def test_same_trajectories_as_in_process_and_bus_json(make_specs, tmp_path):
    specs = make_specs(4)
    ref = reference(specs, 20)
    tr = ZenohTransport(Transport.parse({"kind": "zenoh"}), run_dir=tmp_path)
    seen = {}

    def look(k, transport):
        if k == 3:
            seen.update(json.loads((tmp_path / "bus.json").read_text()))
            seen["pids"] = [p.pid for p in transport._procs.values()]

    try:
        got, results = drive(tr, specs, 20, look)
    finally:
        tr.close()
    assert np.abs(got - ref).max() < 1e-9
    assert got.tobytes() == ref.tobytes()                  # bit for bit, in fact
    assert all(r.alive.all() and r.lost == [] for r in results)
    assert tr.stats["dropped_messages"] == 0
    assert seen["endpoint"].startswith("tcp/127.0.0.1:")
    assert seen["key_prefix"] == f"hetcov/{seen['run_id']}" and seen["protocol"] == P.PROTOCOL_VERSION
    assert not (tmp_path / "bus.json").exists()            # only while the run is up
    assert len(seen["pids"]) == 4 and all(gone(pid) for pid in seen["pids"])


def test_killed_agent_is_detected_within_a_second_and_the_run_goes_on(make_specs, tmp_path):
    specs = make_specs(3)
    ref = reference(specs, 10)
    tr = ZenohTransport(Transport.parse({"on_agent_loss": "continue"}), run_dir=tmp_path)
    timing = {}
    try:
        poses = [tr.start(specs, 0.0)]
        for k in range(10):
            if k == 4:
                tr._procs[1].kill()
                killed = time.monotonic()
            sp, m = setpoints_for(k, 3)
            result = tr.step(k, k * H, H, sp, m)
            if result.lost:
                timing["detect"] = time.monotonic() - killed
                timing["lost"] = (k, result.lost)
            poses.append(result.poses)
    finally:
        tr.close()
    poses = np.array(poses)
    assert timing["lost"][1] == [1] and timing["detect"] < 1.0
    assert result.alive.tolist() == [True, False, True]
    assert tr.stats["agents_lost"][0]["id"] == 1
    survivors = [0, 2]
    assert np.abs(poses[:, survivors] - ref[:, survivors]).max() < 1e-9


def test_silent_agent_times_out_and_stop_policy_raises(make_specs, tmp_path):
    specs = make_specs(3)
    tr = ZenohTransport(Transport.parse({"on_agent_loss": "stop", "timeout": 0.4}), run_dir=tmp_path)
    try:
        tr.start(specs, 0.0)
        sp, m = setpoints_for(0, 3)
        tr.step(0, 0.0, H, sp, m)
        stop(tr._procs[2].pid)                          # alive for the OS, silent on the bus
        start = time.monotonic()
        with pytest.raises(RunFault, match="agent 2 lost"):
            result = tr.step(1, H, H, sp, m)
            a = tr._agents[2]                           # (what the master saw, should this fail)
            print(f"not lost: {result.lost}, {result.alive}, agent 2 last {a.last}, present {a.present}, "
                  f"{time.monotonic() - start:.3f} s, stats {tr.stats}")
        assert time.monotonic() - start < 1.0
        pids = [p.pid for p in tr._procs.values()]
    finally:
        tr.close()
    assert all(gone(pid) for pid in pids)


@pytest.mark.slow
def test_garbage_on_the_run_keys_is_counted_and_changes_nothing(make_specs, tmp_path):
    specs = make_specs(3)
    ref = reference(specs, 8)
    tr = ZenohTransport(Transport.parse({"auth": False}), run_dir=tmp_path)
    session = None

    def inject(k, transport):
        nonlocal session
        if k != 2:
            return
        info = json.loads((tmp_path / "bus.json").read_text())
        assert info["auth"] is False and info["key_file"] is None
        session = bus.open_session(bus.make_config("client", connect=info["endpoint"]))
        prefix, run = info["key_prefix"], int(info["run_id"], 16)
        master, other = P.Codec(run, P.MASTER), P.Codec(run ^ 1, P.MASTER)
        agent0, agent7 = P.Codec(run, 0), P.Codec(run ^ 5, 7)
        session.put(f"{prefix}/step", b"\x00garbage")                                  # 3 agents x 1
        session.put(f"{prefix}/step", other.step(k, 0.0, H, [0, 1, 2], np.zeros((3, 2)), np.ones(3)))  # 3
        session.put(f"{prefix}/to/1", master.init(0, 1, 0.0, b"{}")[:-3])              # agent 1: 1
        session.put(f"{prefix}/pose/0", b"hc\x02")                                    # master: 1
        session.put(f"{prefix}/pose/0", agent0.pose(1, 0, H, [9.0] * 5))               # stale: 1
        session.put(f"{prefix}/pose/2", agent0.pose(k + 1, 0, H, [9.0] * 5))           # wrong key: 1
        session.put(f"{prefix}/pose/7", agent7.pose(k + 1, 7, H, [9.0] * 5))           # foreign: 1
        time.sleep(0.3)

    try:
        got, _ = drive(tr, specs, 8, inject)
    finally:
        tr.close()
        if session is not None:
            session.close()
    assert got.tobytes() == ref.tobytes()
    assert tr.stats["dropped_messages"] == 3 + 3 + 1 + 4
    assert tr.stats["dropped_by_type"] == {"STEP": 3, "INIT": 1, "POSE": 3, "other": 3 + 1}


@pytest.mark.parametrize("method", ["fork", "exec"])
def test_spawned_agents_get_the_run_key_privately(make_specs, tmp_path, method):
    specs = make_specs(2)
    tr = ZenohTransport(Transport.parse({"spawn_method": method}), run_dir=tmp_path)
    try:
        tr.start(specs, 0.0)
        info = json.loads((tmp_path / "bus.json").read_text())
        key_file = Path(info["key_file"])
        assert info["auth"] is True and key_file == (tmp_path / "run.key").resolve()
        assert (key_file.stat().st_mode & 0o777) == 0o600
        key_hex = key_file.read_text().strip()
        assert bytes.fromhex(key_hex) == tr.codec.key
        for proc in tr._procs.values():
            argv = Path(f"/proc/{proc.pid}/cmdline").read_bytes()
            environ = Path(f"/proc/{proc.pid}/environ").read_bytes()
            assert key_hex.encode() not in argv and key_hex.encode() not in environ
            assert b"--spawned" in argv and b"hetcov.agents.host" in argv
            if method == "fork":                 # the launcher's child, its command line as its title
                parent = int(Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
                assert parent == tr._launcher.proc.pid
        sp, m = setpoints_for(0, 2)
        assert tr.step(0, 0.0, H, sp, m).alive.all()
    finally:
        tr.close()
    assert not key_file.exists() and not (tmp_path / "bus.json").exists()


def _host(spec, endpoint, *extra):
    env = dict(os.environ)
    return subprocess.Popen([sys.executable, "-m", "hetcov.agents.host", "--spec", spec_to_json(spec),
                             "--connect", endpoint, "--wait", "20", *extra], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


@pytest.mark.slow
def test_external_agents_and_a_late_joiner(make_specs, tmp_path):
    specs = make_specs(3)
    endpoint = bus.free_endpoint()
    tr = ZenohTransport(Transport.parse({"spawn": False, "listen": endpoint, "start_timeout": 3}), run_dir=tmp_path)
    import threading
    box = {}
    starter = threading.Thread(target=lambda: box.setdefault("poses", tr.start(specs, 0.0)))
    starter.start()
    while not (tmp_path / "bus.json").exists():
        time.sleep(0.02)
    key = ("--key-file", str(tmp_path / "run.key"))
    early = [_host(spec, endpoint, *key) for spec in specs[:2]]  # agents find the run on the bus themselves
    starter.join(10)
    late = None
    try:
        assert box["poses"].shape == (3, 5)
        alive_log = []
        for k in range(30):
            if k == 3:
                late = _host(specs[2], endpoint, "--run", f"{tr.run_id:016x}", *key)
            sp, m = setpoints_for(k, 3)
            result = tr.step(k, k * H, H, sp, m)
            alive_log.append(bool(result.alive[2]))
            if alive_log[-1] and alive_log.count(True) > 2:
                break
            time.sleep(0.1)
    finally:
        tr.close()
    procs = early + ([late] if late else [])
    codes = [p.wait(5) for p in procs]
    assert codes == [0] * len(procs), [p.stdout.read() for p in procs]
    assert alive_log[:3] == [False] * 3 and alive_log[-1]
    assert tr.stats["agents_joined"][0]["id"] == 2
    assert tr.stats["dropped_messages"] == 0, (tr._dropped, tr._agents)


MASTER = textwrap.dedent('''
    import sys, time, json
    import numpy as np
    from hetcov.contracts import AgentSpec
    from hetcov.scenario.schema import Transport
    from hetcov.transport.zenoh import ZenohTransport
    specs = [AgentSpec(**s) for s in json.loads(sys.argv[1])]
    tr = ZenohTransport(Transport(), run_dir=sys.argv[2])
    try:
        tr.start(specs, 0.0)
        print(json.dumps([p.pid for p in tr._procs.values()]), flush=True)
        k = 0
        while True:
            tr.step(k, k * 0.05, 0.05, np.full((len(specs), 2), 5.0), np.ones(len(specs)))
            k += 1
            time.sleep(0.02)
    except KeyboardInterrupt:
        pass
    finally:
        tr.close()
''')


@pytest.mark.slow
@pytest.mark.parametrize("how", ["SIGKILL", "SIGINT"])
def test_agents_exit_when_the_master_dies_or_is_interrupted(make_specs, tmp_path, how):
    specs = [{"id": s.id, "kind": s.kind, "group": s.group, "fmu": None if s.fmu is None else str(s.fmu),
              "parameters": s.parameters} for s in make_specs(3)]
    env = dict(os.environ)
    master = subprocess.Popen([sys.executable, "-c", MASTER, json.dumps(specs), str(tmp_path)],
                              env=env, stdout=subprocess.PIPE, text=True)
    try:
        pids = json.loads(master.stdout.readline())
        time.sleep(0.3)
        master.send_signal(getattr(signal, how))
        master.wait(5)
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and not all(gone(pid) for pid in pids):
            time.sleep(0.05)
        assert all(gone(pid) for pid in pids)
    finally:
        if master.poll() is None:
            master.kill()


def test_an_agent_that_cannot_start_is_a_clear_fault(make_specs, tmp_path):
    specs = make_specs(2)
    (tmp_path / "broken.fmu").write_bytes(b"not a zip file")
    specs[1] = dataclasses.replace(specs[1], fmu=tmp_path / "broken.fmu")
    tr = ZenohTransport(Transport(), run_dir=tmp_path)
    start = time.monotonic()
    with pytest.raises(RunFault, match="agent 1 process exited with code .* before joining: .*broken.fmu"):
        tr.start(specs, 0.0)
    assert time.monotonic() - start < 20
    assert not (tmp_path / "bus.json").exists() and tr._procs == {}
    assert not (tmp_path / "run.key").exists()
    specs[1] = dataclasses.replace(specs[1], fmu=tmp_path / "missing.fmu")
    with pytest.raises(RunFault, match="agent 1: cannot read its FMU .*missing.fmu"):
        ZenohTransport(Transport(), run_dir=tmp_path).start(specs, 0.0)


def test_a_slow_answer_is_asked_again_and_nobody_is_lost(make_specs, tmp_path):
    """An agent that stalls for less than the timeout: the master repeats its STEP (and asks the
    others again), the step completes when it answers, and nobody is lost."""
    import threading
    specs = make_specs(3)
    ref = reference(specs, 4)
    tr = ZenohTransport(Transport.parse({"timeout": 0.8}), run_dir=tmp_path)
    try:
        poses = [tr.start(specs, 0.0)]
        for k in range(4):
            if k == 2:
                os.kill(tr._procs[2].pid, signal.SIGSTOP)
                threading.Timer(0.4, os.kill, (tr._procs[2].pid, signal.SIGCONT)).start()
            sp, m = setpoints_for(k, 3)
            result = tr.step(k, k * H, H, sp, m)
            assert result.alive.all() and result.lost == []
            poses.append(result.poses)
    finally:
        tr.close()
    assert np.array(poses).tobytes() == ref.tobytes()
    assert tr.stats["resent"] >= 3 and tr.stats["agents_lost"] == []


class _LosingPublisher:
    """One of the master's publishers whose puts in a time window are lost, as a zenoh queue that
    overflows under load drops them: the master cannot tell."""

    def __init__(self, publisher, window):
        self._publisher, self._window, self.lost = publisher, window, 0

    def put(self, payload):
        start, end = self._window
        if start[0] is not None and start[0] + end[0] <= time.monotonic() < start[0] + end[1]:
            self.lost += 1
            return
        self._publisher.put(payload)


def test_a_lost_repeat_to_an_agent_that_had_answered_is_repeated_again(make_specs, tmp_path):
    """One agent stops answering, so timeout / 4 later the master asks it and the others again (the
    probe), and the probe of agent 1 is lost on the way out: agent 1 is asked again until it is
    heard, and only the silent agent is lost."""
    specs = make_specs(3)
    timeout = 0.8
    tr = ZenohTransport(Transport.parse({"timeout": timeout, "on_agent_loss": "continue"}), run_dir=tmp_path)
    armed = [None]
    window = (armed, (0.5 * timeout / 4, 1.5 * timeout / 4))      # around the first repeat only
    try:
        tr.start(specs, 0.0)
        tr._to[1] = _LosingPublisher(tr._to[1], window)
        for k in range(4):
            sp, m = setpoints_for(k, 3)
            if k == 2:
                stop(tr._procs[2].pid)
                armed[0] = time.monotonic()
            result = tr.step(k, k * H, H, sp, m)
            if k == 2:
                armed[0] = None
                assert result.lost == [2], tr.stats["agents_lost"]
        lost_repeats = tr._to[1].lost
        assert result.alive.tolist() == [True, True, False]
    finally:
        tr.close()                                               # (the lost agent 2 was killed)
    assert lost_repeats == 1


def test_a_drained_subscriber_hands_on_every_sample_in_order_and_ends_with_it(capfd):
    """The master's answers come through a channel drained by one thread: in order, past a handler
    that raised on one sample, and the thread ends when the subscriber is undeclared."""
    import threading
    session = bus.open_session(bus.make_config("peer", listen=[bus.free_endpoint()]))
    seen, names = [], []

    def handle(sample):
        seen.append(sample.payload.to_bytes())
        names.append(threading.current_thread().name)
        if seen[-1] == b"3":
            raise RuntimeError("a handler's bug")

    try:
        sub = bus.drained_subscriber(session, "drain/test/*", handle, "drain test")
        pub = session.declare_publisher("drain/test/a")
        for i in range(200):
            pub.put(b"%d" % i)
        deadline = time.monotonic() + 5
        while len(seen) < 200 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert seen == [b"%d" % i for i in range(200)] and set(names) == {"drain test"}
        sub.undeclare()
        deadline = time.monotonic() + 5
        while any(t.name == "drain test" for t in threading.enumerate()) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not any(t.name == "drain test" for t in threading.enumerate())
    finally:
        session.close()
    assert "a handler's bug" in capfd.readouterr().err
