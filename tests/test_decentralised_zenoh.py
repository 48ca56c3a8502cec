"""Decentralised runs over zenoh: every agent is its own process and takes its own outer step from the
STATE messages it heard over the bus (agents/outer.py); the master only keeps the clock and records.
Over a perfect network they are the centralised run; under a network model they are the in-process
decentralised run with the same model; a killed agent is forgotten after max_age."""

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hetcov.agents import bus, protocol as P
from hetcov.cosim.master import run
from hetcov.errors import ScenarioError
from hetcov.scenario.load import load_scenario
from hetcov.transport.factory import make_transport

REPO = Path(__file__).resolve().parents[1]
THESIS = REPO / "configs" / "thesis"
EXAMPLES = REPO / "configs" / "examples"
ZENOH_KIND = ["transport.kind=zenoh", "transport.timeout=3"]     # the agents wait up to timeout / 2
ZENOH = ["control.architecture=decentralised", *ZENOH_KIND]


def _run(tmp_path, name, config, sets, transport=None, on_step=None):
    d = tmp_path / name
    sc = load_scenario(config, sets, output_dir=d)
    if transport is not None:
        transport = transport(sc, d)
    summary = run(sc, d, transport=transport, on_step=on_step)
    return summary, dict(np.load(d / "timeseries.npz")), d


def _final(summary):
    return np.array([a["final_position"] for a in summary["agents"]])


def _same(ta, tb, keys, tol):
    for key in keys:
        a, b = ta[key], tb[key]
        assert a.shape == b.shape, key
        assert np.array_equal(np.isnan(a), np.isnan(b)), key
        assert np.nanmax(np.abs(a - b), initial=0.0) <= tol, key


def test_state_and_report_messages_round_trip_and_are_checked():
    c = P.Codec(7, 3, key=bytes(32))
    est = np.array([0.1, 2.5, 1e-300])
    msg = c.decode(c.state(4, 3, 0.2, (1.0, 2.0, 0.5, -0.1, 0.2), est))
    assert (msg.type, msg.k, msg.id, msg.t, msg.pose) == (P.STATE, 4, 3, 0.2, (1.0, 2.0, 0.5, -0.1, 0.2))
    assert np.array_equal(msg.estimate, est)
    values = (1.0, 2.0, 0.3, 1.5, 2.5, 1.25, 2.75, float("nan"))
    msg = c.decode(c.report(5, 3, values, (10, 2, 1, 0), ()))
    assert msg.type == P.REPORT and msg.values[:7] == values[:7] and np.isnan(msg.values[7])
    assert msg.counts == (10, 2, 1, 0) and msg.estimate.size == 0
    buf = bytearray(c.state(6, 3, 0.0, (0.0,) * 5, est))
    with pytest.raises(P.ProtocolError, match="bad signature"):
        c.decode(bytes(buf[:-17] + buf[-16:]))               # one estimate byte short
    plain = P.Codec(7, 3)
    short = plain.state(6, 3, 0.0, (0.0,) * 5, est)[:-8]      # says m = 3, carries 2
    with pytest.raises(P.ProtocolError, match="malformed"):
        plain.decode(short)


def test_decentralised_zenoh_needs_spawned_agents():
    with pytest.raises(ScenarioError, match="transport.spawn"):
        load_scenario(THESIS / "ch3_uniform_random.yaml", [*ZENOH, "transport.spawn=false"])


@pytest.mark.slow
@pytest.mark.parametrize("config", ["ch3_uniform_random.yaml", "ch3_bimodal_random.yaml"])
def test_perfect_network_over_zenoh_is_the_centralised_run(tmp_path, config):
    a, ta, _ = _run(tmp_path, "central", THESIS / config, ["control.architecture=centralised"])
    b, tb, _ = _run(tmp_path, "zenoh", THESIS / config, ZENOH)
    assert a["status"] == b["status"] == "converged" and a["steps"] == b["steps"] > 1000
    assert np.abs(_final(a) - _final(b)).max() <= 1e-9
    assert abs(a["cost_final"] - b["cost_final"]) <= 1e-9
    _same(ta, tb, ("positions", "H", "H_centroid", "centroids", "setpoints", "masses"), 1e-9)
    assert np.nanmax(tb["pose_age"]) == 0.0 and np.nanmax(tb["cell_error"]) <= 1e-12
    assert b["network_messages"] == {"sent": 15 * 14 * (b["steps"] + 1), "lost": 0, "out_of_range": 0}
    assert b["dropped_messages"] == 0 and b["states_missed"] == 0


@pytest.mark.slow
def test_adaptive_consensus_over_zenoh_is_the_centralised_run(tmp_path):
    sets = ["timing.stop_time=100"]
    a, ta, da = _run(tmp_path, "central", EXAMPLES / "ch4_adaptive_consensus.yaml", sets)
    b, tb, db = _run(tmp_path, "zenoh", EXAMPLES / "ch4_adaptive_consensus.yaml", [*sets, *ZENOH])
    assert a["steps"] == b["steps"] == 2000
    assert np.abs(_final(a) - _final(b)).max() <= 1e-9
    ea, eb = (np.load(d / "final_estimates.npz")["a_hat"] for d in (da, db))
    assert ea.shape == (15, 10) and np.abs(ea - eb).max() <= 1e-9
    assert ta["a_hat"].shape == (11, 15, 10)
    _same(ta, tb, ("positions", "H", "a_hat", "param_error", "H_estimated", "centroids"), 1e-9)
    assert np.ptp(eb[:, 0]) > 0                                     # the agents' estimates differ
    assert abs(a["parameter_error_final"] - b["parameter_error_final"]) <= 1e-9


@pytest.mark.slow
def test_a_network_model_over_zenoh_is_the_in_process_decentralised_run(tmp_path):
    sets = ["control.architecture=decentralised", "timing.stop_time=4", "network.delay=0.1",
            "network.jitter=0.07", "network.loss=0.2", "network.range=4", "network.max_age=0.5",
            "network.seed=3"]
    a, ta, _ = _run(tmp_path, "inprocess", THESIS / "ch3_uniform_random.yaml", sets)
    b, tb, _ = _run(tmp_path, "zenoh", THESIS / "ch3_uniform_random.yaml", [*sets, *ZENOH_KIND])
    assert a["steps"] == b["steps"] == 80
    _same(ta, tb, ("positions", "H", "centroids", "setpoints", "masses", "cell_error"), 0.0)
    _same(ta, tb, ("pose_age",), 1e-12)
    assert a["network_messages"] == b["network_messages"]
    lost, far = b["network_messages"]["lost"], b["network_messages"]["out_of_range"]
    assert lost > 0 and far > 0
    assert np.nanmax(tb["pose_age"]) > 0.1 and np.nanmax(tb["cell_error"]) > 1e-3


@pytest.mark.slow
def test_adaptive_under_a_network_model_over_zenoh_is_the_in_process_run(tmp_path):
    sets = ["control.architecture=decentralised", "timing.stop_time=6", "timing.outer_period=1",
            "network.delay=0.1", "network.loss=0.3", "network.max_age=0.5", "network.seed=5"]
    a, ta, _ = _run(tmp_path, "inprocess", EXAMPLES / "ch4_adaptive_consensus.yaml", sets)
    b, tb, _ = _run(tmp_path, "zenoh", EXAMPLES / "ch4_adaptive_consensus.yaml", [*sets, *ZENOH_KIND])
    _same(ta, tb, ("positions", "H", "a_hat", "centroids", "cell_error"), 0.0)
    assert a["network_messages"] == b["network_messages"]


def _start_router(endpoint):
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "router", "--listen", endpoint],
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    line = proc.stdout.readline()
    if "listening" not in line:
        proc.kill()
        raise AssertionError(f"router did not start: {line} {proc.stderr.read()}")
    return proc


@pytest.mark.slow
def test_agents_hear_each_other_through_a_hetcov_router(tmp_path):
    endpoint = bus.free_endpoint()
    router = _start_router(endpoint)
    try:
        sets = ["timing.stop_time=1"]
        a, ta, _ = _run(tmp_path, "central", THESIS / "ch3_uniform_random.yaml", sets)
        b, tb, _ = _run(tmp_path, "routed", THESIS / "ch3_uniform_random.yaml",
                        [*sets, *ZENOH, f"transport.connect={endpoint}"])
    finally:
        router.terminate()
        router.wait(5)
    assert b["steps"] == 20
    _same(ta, tb, ("positions", "H", "centroids"), 1e-9)
    assert b["network_messages"]["sent"] == 15 * 14 * 21 and np.nanmax(tb["pose_age"]) == 0.0


@pytest.mark.slow
def test_a_killed_agent_is_forgotten_after_max_age_and_the_others_carry_on(tmp_path):
    h, max_age, kill_at = 0.05, 0.5, 20
    made = {}

    def transport(sc, d):
        made["t"] = make_transport(sc, d)
        return made["t"]

    def on_step(k, t, poses, decision, alive):
        if k == kill_at:
            made["t"]._procs[4].kill()

    sets = [*ZENOH, "timing.stop_time=3", f"network.max_age={max_age}", "timing.tolerance=0"]
    s, ts, _ = _run(tmp_path, "kill", THESIS / "ch3_uniform_random.yaml", sets, transport, on_step)
    assert s["status"] == "completed" and [e["id"] for e in s["agents_lost"]] == [4]
    lost_t = s["agents_lost"][0]["time"]
    assert kill_at * h <= lost_t <= kill_at * h + 1.0
    alive, t = ts["alive"], ts["outer_t"]
    assert not alive[-1, 4] and alive[-1].sum() == 14
    err = ts["cell_error"]
    assert np.all(np.isnan(err[t > lost_t + h, 4]))                # no cell for the lost agent
    stale = (t > lost_t + h) & (t < kill_at * h + max_age - h)
    assert stale.any() and np.nanmax(err[stale]) > 1e-3            # its last pose still held
    fresh = t > lost_t + max_age + 2 * h
    assert fresh.sum() > 20 and np.nanmax(err[fresh]) <= 1e-12      # forgotten: the true cells again
    assert np.nanmax(ts["pose_age"][fresh]) == 0.0


@pytest.mark.slow
def test_the_bench_counts_every_byte_the_layouts_say():
    from hetcov.bench import decentralised

    n, steps = 15, 20
    rows = decentralised.zenoh_rows(quick=True, sizes=(n,))
    assert [r["method"] for r in rows] == [
        "centralised: ms per comm step", "centralised: payload bytes per step",
        "decentralised: ms per comm step", "decentralised: payload bytes per step"]
    assert all(r["steps"] == steps and r["agents_lost"] == 0 for r in rows[::2])
    head, tag = P.HEADER.size, P.TAG_SIZE
    step = head + 20 + 28 * n + tag                          # t, h, count, then n entries
    bye = head + tag
    pose, ready = head + 68 + tag, head + 68 + 32 + tag
    report, state = head + 4 + 64 + 32 + 4 + tag, head + 4 + 8 + 40 + 4 + tag
    central, dec = rows[1]["totals"], rows[3]["totals"]
    assert central["step"] == dec["step"] == steps * step + bye    # repeated STEPs go to <P>/to/<id>
    assert central["state"] == 0

    def layout(total, once, each):
        """Whole messages of the layout's size, as many as the layout says give or take one per agent
        (repeats under load, and a queue toward the tap may drop one)."""
        return total % each == 0 and abs(total - once) <= n * each

    assert layout(central["pose"], n * steps * pose, pose)
    assert layout(dec["pose"], n * steps * (pose + report), pose + report)
    assert layout(dec["state"], n * steps * state, state)


def test_the_live_feed_shows_the_setpoints_the_agents_reported(tmp_path):
    """A decentralised master's STEP carries no setpoints (NaN); the feed of `hetcov view` takes each
    agent's own from its REPORT."""
    import json

    from hetcov.agents import keys as K
    from hetcov.view.follow_zenoh import ZenohFeed
    from hetcov.view.scene import Scene

    scene = Scene({"region": {"preset": "square"}, "density": {"kind": "uniform"},
                   "agents": [{"kind": "unicycle", "positions": [[1, 1], [2, 2]]}]},
                  tmp_path / "s.yaml", [0, 1], ["unicycle"] * 2)
    run_id, key, endpoint = 0x77, K.write_key_file(tmp_path / "run.key"), bus.free_endpoint()
    master = bus.open_session(bus.make_config("peer", listen=[endpoint]))
    prefix = P.run_prefix("hetcov", run_id)
    (tmp_path / "bus.json").write_text(json.dumps({"endpoint": endpoint, "key_prefix": prefix,
                                                   "run_id": f"{run_id:016x}", "auth": True,
                                                   "key_file": str(tmp_path / "run.key")}))
    feed = ZenohFeed(tmp_path / "bus.json", scene)
    keys, boss = P.keys(prefix), P.Codec(run_id, P.MASTER, key)
    agents = {i: P.Codec(run_id, i, key) for i in range(2)}
    try:
        time.sleep(0.5)
        for i in range(2):
            master.put(keys["pose"].format(id=i), agents[i].report(0, i, (3.0 + i, 4.0, 1, 3, 4, 3, 4, 0),
                                                                   (1, 0, 0, 0), ()))
            master.put(keys["pose"].format(id=i), agents[i].pose(0, i, 0.0, [i + 1.0, 1.0, 0, 0, 0]))
        master.put(keys["step"], boss.step(0, 0.0, 0.1, np.array([0, 1]), np.full((2, 2), np.nan),
                                           np.full(2, np.nan)))
        wait = time.monotonic() + 5
        while feed.latest is None and time.monotonic() < wait:
            time.sleep(0.02)
        np.testing.assert_array_equal(feed.latest[3], [[3.0, 4.0], [4.0, 4.0]])
    finally:
        feed.close()
        master.close()


@pytest.mark.slow
def test_a_stopped_agent_is_waited_for_at_most_half_the_timeout_and_the_others_are_not_lost(tmp_path):
    import signal
    made = {}

    def transport(sc, d):
        made["t"] = make_transport(sc, d)
        return made["t"]

    def on_step(k, t, poses, decision, alive):
        if k == 10:
            made["t"]._procs[7].send_signal(signal.SIGSTOP)      # on the bus, silent

    # a timeout of 2 s (the others wait 1 s for its STATE): room for a loaded machine's slow answers
    sets = ["control.architecture=decentralised", "transport.kind=zenoh", "timing.stop_time=2",
            "timing.tolerance=0", "transport.timeout=2"]
    s, ts, d = _run(tmp_path, "stop", THESIS / "ch3_uniform_random.yaml", sets, transport, on_step)
    assert s["status"] == "completed" and [e["id"] for e in s["agents_lost"]] == [7]
    assert ts["alive"][-1].sum() == 14 and s["states_missed"] >= 14
    logs = " ".join((d / "logs" / f"agent{i}.log").read_text() for i in range(15) if i != 7)
    assert "no STATE of agents [7]" in logs
