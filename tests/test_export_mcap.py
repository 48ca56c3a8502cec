"""`hetcov export --format mcap`: read back with the `mcap` reader (and the protobuf decoder that
builds its classes from the schemas stored in the file), every number is the run's."""

import json
import math
import shutil
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from mcap.decoder import DecoderFactory as _DecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoder

from hetcov.cli import main as cli
from hetcov.cosim.master import run as run_master
from hetcov.scenario import load_scenario
from hetcov.viz.export_mcap import density_raster
from hetcov.viz.outlines import euclidean_outlines
from hetcov.viz.rundata import load_run
from test_viz_fixture import make_run_dir

ROOT = Path(__file__).resolve().parents[1]


class JsonDecoder(_DecoderFactory):
    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def read_mcap(path):
    """{topic: [(log_time ns, decoded message)]} and {topic: (message encoding, schema name)}."""
    topics, kinds = defaultdict(list), {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[ProtobufDecoder(), JsonDecoder()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            topics[channel.topic].append((message.log_time, decoded))
            kinds[channel.topic] = (channel.message_encoding, schema.name)
    return topics, kinds


def ns(t):
    return int(round(t * 1e9))


@pytest.fixture(scope="module")
def ch3_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap") / "ch3"
    scenario = load_scenario(ROOT / "configs/thesis/ch3_uniform_random.yaml",
                             ["timing.stop_time=2", "timing.outer_period=0.1"])
    run_master(scenario, out_dir=out)
    return out


def test_mcap_round_trip_gives_the_runs_numbers(ch3_run, tmp_path, capsys):
    out = tmp_path / "ch3.mcap"
    assert cli(["export", str(ch3_run), "--format", "mcap", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    run = load_run(ch3_run)
    topics, kinds = read_mcap(out)
    assert kinds == {
        "/agents/poses": ("protobuf", "foxglove.PosesInFrame"),
        "/agents/setpoints": ("protobuf", "foxglove.PosesInFrame"),
        "/agents/state": ("json", "hetcov.AgentState"),
        "/scene/agents": ("protobuf", "foxglove.SceneUpdate"),
        "/scene/cells": ("protobuf", "foxglove.SceneUpdate"),
        "/scene/region": ("protobuf", "foxglove.SceneUpdate"),
        "/density": ("protobuf", "foxglove.Grid"),
        "/costs": ("json", "hetcov.Costs"),
        "/events": ("protobuf", "foxglove.Log")}
    K, n = run.positions.shape[:2]
    poses, setpoints = topics["/agents/poses"], topics["/agents/setpoints"]
    assert len(poses) == len(setpoints) == K == 41
    for k, ((t_ns, msg), (t2, sp)) in enumerate(zip(poses, setpoints)):
        assert t_ns == t2 == ns(run.t[k])
        assert msg.timestamp.seconds * 10**9 + msg.timestamp.nanos == t_ns and msg.frame_id == "world"
        xy = np.array([[p.position.x, p.position.y] for p in msg.poses])
        np.testing.assert_array_equal(xy, run.positions[k])                     # doubles, bit for bit
        heading = np.array([2 * math.atan2(p.orientation.z, p.orientation.w) for p in msg.poses])
        wrap = np.angle(np.exp(1j * (heading - run.headings[k])))
        assert np.abs(wrap).max() < 1e-12
        np.testing.assert_array_equal([[p.position.x, p.position.y] for p in sp.poses], run.setpoints[k])
    states = topics["/agents/state"]
    assert [s["alive"] for _, s in states] == run.alive.tolist()
    assert [s["mass"] for _, s in states] == run.masses.tolist()
    assert states[0][1]["kinds"] == run.kinds.tolist() and states[0][1]["ids"] == run.ids.tolist()
    costs = [m for _, m in topics["/costs"]]
    assert [c["t"] for c in costs] == run.outer_t.tolist()
    assert [c["H"] for c in costs] == run.H.tolist()
    assert [c["H_centroid"] for c in costs] == run.H_centroid.tolist()
    assert costs[-1]["H"] == json.loads((ch3_run / "summary.json").read_text())["cost_final"]

    cells = topics["/scene/cells"]
    assert len(cells) == len(run.outer_t) == 21
    outlines = euclidean_outlines(run.region_geometry)
    for (t_ns, update), t in zip(cells, run.outer_t):
        k = int(np.argmin(np.abs(run.t - t)))
        (entity,) = update.entities
        pts = np.array([[p.x, p.y] for p in entity.lines[0].points]).reshape(-1, 2, 2)
        np.testing.assert_array_equal(pts, np.array(outlines(run.positions[k], run.alive[k])))
        assert t_ns == ns(t) and entity.lines[0].type == 2                        # LINE_LIST

    (_, grid), = topics["/density"]
    Z, (x0, y0), (dx, dy) = density_raster(run)
    assert grid.column_count == Z.shape[1] and grid.cell_size.x == pytest.approx(dx)
    assert (grid.pose.position.x, grid.pose.position.y) == pytest.approx((x0, y0))
    np.testing.assert_array_equal(np.frombuffer(grid.data, "<f4").reshape(Z.shape), Z)
    assert Z.max() == pytest.approx(0.01, rel=1e-6)                              # uniform: 1 / area

    (_, region), = topics["/scene/region"]
    ring = np.array([[p.x, p.y] for p in region.entities[0].lines[0].points])
    np.testing.assert_array_equal(np.sort(ring, axis=0), [[0, 0], [0, 0], [10, 10], [10, 10]])
    agents = topics["/scene/agents"]
    assert len(agents) == K and len(agents[-1][1].entities[0].arrows) == n
    events = [json.loads(m.message)["event"] for _, m in topics["/events"]]
    assert events == [e["event"] for e in run.events] == ["start", "stop"]


def test_mcap_of_adaptive_and_lost_agent_runs(tmp_path):
    """The controller's scalars go to /costs; a lost agent is not alive in /agents/state and
    turns grey in /scene/agents."""
    run_dir = make_run_dir(tmp_path / "adaptive", n=6, steps=20, adaptive=True)
    z = dict(np.load(run_dir / "timeseries.npz"))
    z["alive"][12:, 2] = False
    np.savez(run_dir / "timeseries.npz", **z)
    out = tmp_path / "a.mcap"
    assert cli(["export", str(run_dir), "--format", "mcap", "--out", str(out)]) == 0
    run = load_run(run_dir)
    topics, _ = read_mcap(out)
    costs = [m for _, m in topics["/costs"]]
    assert [c["param_error"] for c in costs] == run.extras["param_error"].tolist()
    alive = np.array([s["alive"] for _, s in topics["/agents/state"]])
    np.testing.assert_array_equal(alive, run.alive)
    arrows = topics["/scene/agents"][15][1].entities[0].arrows
    assert [round(a.color.r, 3) for a in arrows][2] == 0.6 and arrows[0].color.r != 0.6
    cells = topics["/scene/cells"][15][1].entities[0].lines[0].points
    pts = np.array([[p.x, p.y] for p in cells]).reshape(-1, 2, 2)
    live = run.positions[15, [0, 1, 3, 4, 5]]
    for q in pts.mean(axis=1):                        # the lost agent owns no cell boundary
        d = np.sort(np.hypot(*(live - q).T))
        assert d[1] - d[0] < 1e-9


def test_mcap_default_path_and_a_run_without_timeseries(tmp_path):
    run_dir = make_run_dir(tmp_path / "killed", n=4, steps=12, write_npz=False)
    assert cli(["export", str(run_dir), "--format", "mcap"]) == 0
    out = run_dir / "export" / "viz_fixture.mcap"
    topics, _ = read_mcap(out)
    assert len(topics["/agents/poses"]) == len(load_run(run_dir).t)
    shutil.rmtree(run_dir / "export")
