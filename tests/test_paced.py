"""Paced runs (`timing.pace`): in-process the lock-step on the wall clock; a decentralised zenoh team
without a barrier, every agent on its own clock, through a `hetcov router` (agents/paced.py,
cosim/paced.py). Real agent processes, a real router and real zenoh sessions on loopback."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from hetcov.agents import bus, keys as K, protocol as P
from hetcov.control.outer import outer_step
from hetcov.cosim.master import run
from hetcov.results.reader import read_outer, read_run, read_stamps
from hetcov.scenario.load import load_scenario
from zenoh_support import command_line

SCENARIO = """name: paced
agents:
  - kind: single_integrator
    positions: [[1, 1], [2, 1.5], [1.5, 3], [3, 2]]
timing: {stop_time: STOP, comm_step: 0.05, outer_period: 0.05, tolerance: 0}
control: {architecture: decentralised}
"""
H = 0.05


def _scenario(tmp_path, stop):
    path = tmp_path / "paced.yaml"
    path.write_text(SCENARIO.replace("STOP", str(stop)))
    return path


@pytest.fixture(scope="module")
def router():
    endpoint = bus.free_endpoint()
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "router", "--listen", endpoint],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if "listening" not in line:
        proc.kill()
        raise AssertionError(f"router did not start: {line} {proc.stderr.read()}")
    yield endpoint
    proc.terminate()
    proc.wait(5)


def _paced(router, *sets):
    return ["transport.kind=zenoh", f"transport.connect={router}", "transport.timeout=3", *sets]


@pytest.mark.slow
def test_a_paced_in_process_run_is_the_unpaced_run_on_the_wall_clock(tmp_path):
    sets = ["network.delay=0.1", "network.loss=0.2", "network.seed=4"]
    sc = _scenario(tmp_path, 2)
    d1, d2 = tmp_path / "fast", tmp_path / "paced"
    run(load_scenario(sc, sets, output_dir=d1), d1)
    wall = time.monotonic()
    run(load_scenario(sc, [*sets, "timing.pace=2"], output_dir=d2), d2)
    wall = time.monotonic() - wall
    a, b = np.load(d1 / "timeseries.npz"), np.load(d2 / "timeseries.npz")
    for key in ("positions", "H", "centroids", "setpoints", "pose_age", "cell_error"):
        assert np.array_equal(a[key], b[key], equal_nan=True), key
    assert 1.0 <= wall <= 4.0                       # 2 s of simulated time at twice the wall clock


def _ages(tmp_path, router, name, *sets):
    d = tmp_path / name
    sc = load_scenario(_scenario(tmp_path, 3), _paced(router, "timing.pace=1", *sets), output_dir=d)
    summary = run(sc, d)
    assert summary["status"] == "completed" and summary["steps"] == 60, summary["reason"]
    return summary, np.load(d / "timeseries.npz"), d


@pytest.mark.slow
def test_paced_pose_ages_are_real(tmp_path, router):
    """Every agent publishes its pose at its state's time and decides at once: the others' poses it
    holds are of the state before (one communication step old, plus the real latency), and with a
    model delay of 0.1 s that much older."""
    s0, z0, d0 = _ages(tmp_path, router, "plain")
    s1, z1, _ = _ages(tmp_path, router, "delayed", "network.delay=0.1")
    age0, age1 = z0["pose_age"][4:], z1["pose_age"][4:]     # (outer steps, agents), from the REPORTs
    assert np.isfinite(age0).all() and np.isfinite(age1).all()
    print(f"pose age: no model mean {age0.mean():.4f} max {age0.max():.4f}; delay 0.1 mean "
          f"{age1.mean():.4f} max {age1.max():.4f}")
    assert 0.25 * H <= age0.mean() <= H + 0.05 and age0.max() <= H + 0.25
    assert 0.1 + 0.25 * H <= age1.mean() <= 0.1 + H + 0.05 and age1.max() <= 0.1 + H + 0.25
    assert abs((age1.mean() - age0.mean()) - 0.1) <= 0.03
    # the master's record: state, send and receive stamps of every pose it recorded, real latency
    sent, received, lag = z0["pose_sent"], z0["pose_received"], z0["pose_lag"]
    assert sent.shape == received.shape == lag.shape == (61, 4)
    latency = received - sent
    assert (latency >= 0).all() and np.median(latency) <= 0.05
    assert np.array_equal(z0["pose_state"][-1], [60] * 4) and (lag >= -1e-9).all() and lag.max() <= 0.3
    stamps = (d0 / "stamps.csv").read_text().splitlines()
    assert stamps[0] == "t,id,state,sent,received,lag" and len(stamps) == 1 + 61 * 4
    assert s0["network_messages"]["lost"] == 0 and s0["network_messages"]["sent"] > 0


@pytest.mark.slow
def test_pace_two_takes_half_the_wall_time_of_pace_one(tmp_path, router):
    walls = {}
    for pace in (1, 2):
        d = tmp_path / f"pace{pace}"
        sc = load_scenario(_scenario(tmp_path, 3), _paced(router, f"timing.pace={pace}"), output_dir=d)
        summary = run(sc, d)
        assert summary["status"] == "completed" and summary["sim_time"] == 3.0
        walls[pace] = summary["paced_wall_s"]
    print(f"wall time of 3 s simulated: pace 1 {walls[1]:.3f} s, pace 2 {walls[2]:.3f} s")
    assert 2.9 <= walls[1] <= 3.6 and 1.4 <= walls[2] <= 2.1
    assert 0.4 <= walls[2] / walls[1] <= 0.65


def _start_master(tmp_path, router, out, stop, *extra):
    sc = _scenario(tmp_path, stop)
    cmd = [sys.executable, "-m", "hetcov.cli", "run", str(sc), "--out", str(out), "--quiet",
           *[a for s in _paced(router, "timing.pace=1") for a in ("--set", s)], *extra]
    proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            info = json.loads((out / "bus.json").read_text())
            if "t0" in info:
                return proc, info
        except (OSError, ValueError):
            pass
        if proc.poll() is not None:
            raise AssertionError(f"master ended: {proc.stderr.read().decode()}")
        time.sleep(0.1)
    proc.kill()
    raise AssertionError("the paced team did not start within 60 s")


def _agent_pids(run_id):
    """The processes of the agents of one run (their command line names its id)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            cmd = command_line(entry.name) or []
            if "hetcov.agents.host" in cmd and run_id in cmd:
                pids.append(int(entry.name))
    return pids


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


class _Listener:
    """The agents' TIMED poses, read from the bus with a session of the test's own."""

    def __init__(self, router, info, out):
        key = K.read_key_file(info["key_file"]) if info.get("auth") else None
        self.codec = P.Codec(int(info["run_id"], 16), P.MASTER, key)
        self.poses, self.lock = {}, threading.Lock()
        self.session = zenoh.open(bus.make_config("client", connect=[router]))
        self.sub = self.session.declare_subscriber(P.keys(info["key_prefix"])["state"].format(id="*"),
                                                   bus.callback(self._on))

    def _on(self, sample):
        msg = self.codec.decode(sample.payload.to_bytes())
        with self.lock:
            if msg.type == P.TIMED and msg.k > self.poses.get(msg.id, (-1,))[0]:
                self.poses[msg.id] = (msg.k, np.array(msg.pose[:2]))

    def snapshot(self):
        with self.lock:
            return {i: p for i, p in self.poses.items()}

    def close(self):
        self.sub.undeclare()
        self.session.close()


def _centroid_gap(snapshot, sc):
    points = np.array([snapshot[i][1] for i in sorted(snapshot)])
    return np.linalg.norm(points - outer_step(points, sc.region, sc.density).moments.centroid, axis=1).max(), points


@pytest.mark.slow
def test_a_killed_master_leaves_the_team_covering_and_attach_records_the_rest(tmp_path, router):
    out = tmp_path / "run"
    stop = 14.0
    master, info = _start_master(tmp_path, router, out, stop)
    listener = _Listener(router, info, out)
    try:
        time.sleep(2.0)
        master.send_signal(signal.SIGKILL)
        master.wait(10)
        killed_at = (time.time() - info["t0"])
        pids = _agent_pids(info["run_id"])
        assert len(pids) == 4
        time.sleep(1.0)
        sc = load_scenario(out / "scenario.yaml", output_dir=out)
        first = listener.snapshot()
        gap_before, p_before = _centroid_gap(first, sc)
        time.sleep(2.5)
        later = listener.snapshot()
        gap_after, p_after = _centroid_gap(later, sc)
        assert min(k for k, _ in later.values()) >= max(k for k, _ in first.values()) + 40   # on their clocks
        assert np.abs(p_after - p_before).max() > 1e-3                                       # moving
        assert gap_after < gap_before                                                         # to their centroids
        assert all(_alive(p) for p in pids)
        # the killed master's run directory reads up to its last flush
        partial = read_run(out)
        assert partial["source"] == "csv" and killed_at - 1.6 <= partial["t"][-1] <= killed_at + 0.1
        attach = subprocess.run([sys.executable, "-m", "hetcov.cli", "attach", str(out), "--quiet"],
                                capture_output=True, text=True, timeout=60)
        assert attach.returncode == 0, attach.stderr
    finally:
        listener.close()
        if master.poll() is None:
            master.kill()
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in pids)                  # every agent exited at its stop time
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert [e["event"] for e in events] == ["start", "attached", "stop"]
    gap = events[1]
    whole = read_run(out)
    t = whole["t"]
    assert t[0] == 0.0 and t[-1] == stop and np.all(np.diff(t) > 0)
    assert gap["gap_from"] == pytest.approx(t[t < gap["gap_to"]][-1])
    assert gap["gap_to"] - gap["gap_from"] > 1.0             # nobody recorded in between
    steps = np.round(t / 0.05).astype(int)
    recorded = np.zeros(int(stop / 0.05) + 1, bool)
    recorded[steps] = True
    assert recorded[:int(gap["gap_from"] / 0.05) + 1].all() and recorded[int(gap["gap_to"] / 0.05):].all()
    outer = read_outer(out)
    assert outer["H"][-1] < outer["H"][0]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["attached_at"] == gap["gap_to"]
    assert not (out / "bus.json").exists()
    stamps = read_stamps(out)                                # both segments' send and receive stamps
    assert np.array_equal(stamps["t"], t) and np.isfinite(stamps["pose_sent"]).all()
    assert (stamps["pose_received"] >= stamps["pose_sent"]).all()
    from hetcov.viz.plots import plot_run
    assert {"positions.png", "pacing.png"} <= {p.name for p in plot_run(out)}


@pytest.mark.slow
def test_stop_on_master_loss_ends_the_agents_within_the_stated_time(tmp_path, router):
    out = tmp_path / "run"
    master, info = _start_master(tmp_path, router, out, 30, "--stop-on-master-loss", "1")
    time.sleep(1.0)
    pids = _agent_pids(info["run_id"])
    assert len(pids) == 4
    master.send_signal(signal.SIGKILL)
    master.wait(10)
    killed = time.monotonic()
    while any(_alive(p) for p in pids) and time.monotonic() < killed + 15:
        time.sleep(0.05)
    took = time.monotonic() - killed
    print(f"agents exited {took:.2f} s after the master was killed (--stop-on-master-loss 1)")
    assert not any(_alive(p) for p in pids)
    assert took <= 1.0 + 4.0              # zenoh's lease notices the master's loss, then 1 s
    for log in (out / "logs").glob("agent*.log"):
        assert "master gone for 1 s" in log.read_text()


@pytest.mark.slow
def test_agents_started_by_hand_join_a_paced_team_also_late(tmp_path, router):
    """`hetcov agent` builds the team's plan from the scenario; the master repeats START every second,
    so an agent started after the team began joins at the current state."""
    out, stop = tmp_path / "run", 10
    sc = _scenario(tmp_path, stop)
    sets = [a for s in _paced(router, "timing.pace=1", "transport.spawn=false", "transport.start_timeout=15")
            for a in ("--set", s)]
    master = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(sc), "--out", str(out),
                               "--quiet", *sets], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE)
    agents = []
    try:
        deadline = time.monotonic() + 30
        while not (out / "bus.json").is_file() and time.monotonic() < deadline:
            time.sleep(0.1)

        def agent(i):
            return subprocess.Popen([sys.executable, "-m", "hetcov.cli", "agent", "--scenario", str(sc),
                                     *sets, "--id", str(i), "--bus", str(out / "bus.json")],
                                    stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        agents = [agent(i) for i in range(3)]
        deadline = time.monotonic() + 40
        while "t0" not in json.loads((out / "bus.json").read_text()) and time.monotonic() < deadline:
            assert master.poll() is None, master.stderr.read().decode()
            time.sleep(0.1)
        time.sleep(1.5)
        agents.append(agent(3))
        assert master.wait(60) == 0, master.stderr.read().decode()
        codes = [a.wait(20) for a in agents]
    finally:
        for p in [master, *agents]:
            if p.poll() is None:
                p.kill()
                p.wait()
    assert codes == [0, 0, 0, 0], [a.stderr.read().decode() for a in agents]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    joined = {e["id"]: e["time"] for e in summary.get("agents_joined", [])}
    assert joined[3] > 1.0              # (on a loaded machine the first ones may join after START too)
    z = np.load(out / "timeseries.npz")
    alive = z["alive"]
    assert not alive[0, 3] and alive[-1].all() and alive[0].sum() == 3 - len(set(joined) - {3})
    assert np.isfinite(z["pose_age"][-1]).all()


@pytest.mark.slow
def test_attach_to_a_team_that_ended_is_one_line_and_leaves_the_run_directory_alone(tmp_path, router):
    d = tmp_path / "done"
    run(load_scenario(_scenario(tmp_path, 0.5), _paced(router, "timing.pace=1"), output_dir=d), d)
    again = subprocess.run([sys.executable, "-m", "hetcov.cli", "attach", str(d)], capture_output=True,
                           text=True, timeout=60)
    assert again.returncode == 2 and "the run is over (summary.json says completed)" in again.stderr
    gone = tmp_path / "gone"                 # killed master, team ended since: bus.json left behind
    gone.mkdir()
    (gone / "scenario.yaml").write_text((d / "scenario.yaml").read_text())
    (gone / "events.jsonl").write_text('{"t": 0.0, "event": "start"}\n')
    (gone / "bus.json").write_text(json.dumps({"run_id": "00000000000abcde", "t0": time.time() - 5,
                                               "key_prefix": "hetcov/00000000000abcde", "auth": False}))
    before = {p.name: p.read_bytes() for p in gone.iterdir()}
    attach = subprocess.run([sys.executable, "-m", "hetcov.cli", "attach", str(gone)], capture_output=True,
                            text=True, timeout=60)
    assert attach.returncode == 2 and attach.stderr.count("\n") == 1, attach.stderr
    assert "no agent of run 00000000000abcde heard" in attach.stderr and "has the team ended?" in attach.stderr
    assert {p.name: p.read_bytes() for p in gone.iterdir()} == before
