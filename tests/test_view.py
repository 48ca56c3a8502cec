"""The viewer's parts without a browser: cell outlines, the timeline, the scene, the sources (the
master's hook, a run directory being written, a real zenoh bus) and the HTTP/SSE server. The page in
a real browser: test_view_browser.py."""

import io
import json
import shutil
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
import yaml
from matplotlib.image import imread

from hetcov.agents import bus, keys as K, protocol as P
from hetcov.control.base import OuterDecision
from hetcov.errors import HetcovError
from hetcov.geometry.cells import voronoi_cells
from hetcov.geometry.region import Region
from hetcov.results.rundir import RunRecorder
from hetcov.view import sources, timeline as T
from hetcov.view.follow_zenoh import ZenohFeed, message_decoder, run_key
from hetcov.view.scene import HEAT_RES, Scene
from hetcov.view.server import ViewServer, parse_listen
from hetcov.viz.fields import raster
from hetcov.viz.outlines import euclidean_outlines, geodesic_outlines, label_boundaries
from hetcov.viz.rundata import load_run
from test_viz_fixture import make_run_dir

SQUARE = {"region": {"preset": "square"}, "density": {"kind": "uniform"},
          "timing": {"comm_step": 0.1, "outer_period": 0.2}}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("view")
    return {"plain": make_run_dir(base / "plain", n=7, steps=40),
            "adaptive": make_run_dir(base / "adaptive", n=6, steps=30, adaptive=True),
            "nonconvex": make_run_dir(base / "nonconvex", n=6, steps=30, nonconvex=True)}


def get(url):
    with urllib.request.urlopen(url, timeout=10) as r:
        return r.status, r.headers.get("Content-Type"), r.read()


# ---- cell outlines -------------------------------------------------------------------------------
def test_label_boundaries_are_the_edges_between_labels_merged_along_runs():
    labels = np.array([[0, 0, 1],
                       [0, 0, 1],
                       [2, 2, -1]])              # row 0 at y in [0, 1]; -1 outside: no boundary
    segs = {tuple(map(tuple, s)) for s in label_boundaries(labels, 0.0, 0.0, 1.0, 1.0)}
    assert segs == {((2.0, 0.0), (2.0, 2.0)), ((0.0, 2.0), (2.0, 2.0))}


def test_euclidean_outlines_are_the_ridges_between_live_agents():
    region = Region.from_preset("square")
    rng = np.random.default_rng(4)
    pts = rng.uniform(0.5, 9.5, (9, 2))
    alive = np.ones(9, bool)
    alive[3] = False
    lines = euclidean_outlines(region)(pts, alive)
    live = pts[alive]
    cells = voronoi_cells(live, region)
    assert len(lines) == int((cells.right >= 0).sum()) > 8
    for a, b in lines:                               # every point of a ridge: two nearest live agents tie
        for q in (a, b, 0.5 * (a + b)):
            d = np.sort(np.hypot(*(live - q).T))
            assert d[1] - d[0] < 1e-9
    assert euclidean_outlines(region)(pts[:1], alive[:1]) == []


def test_geodesic_outlines_lie_on_the_bisector_in_a_convex_region():
    region = Region.from_preset("square")
    lines = geodesic_outlines(region, 0.1)(np.array([[2.5, 5.0], [7.5, 4.0]]), np.ones(2, bool))
    pts = np.concatenate(lines)
    # the perpendicular bisector of (2.5, 5) and (7.5, 4): 5 (x - 5) - (y - 4.5) = 0, within a raster cell
    dist = np.abs(5 * (pts[:, 0] - 5) - (pts[:, 1] - 4.5)) / np.hypot(5, 1)
    assert dist.max() < 0.1 * np.sqrt(2)
    assert pts[:, 1].min() == pytest.approx(0) and pts[:, 1].max() == pytest.approx(10)


def test_geodesic_outlines_go_around_the_notch():
    """Two agents either side of the notch: the geodesic boundary is not the straight bisector
    through the notch but bends around its floor (y = 5), all of it inside the region."""
    region = Region.from_preset("notch")
    lines = geodesic_outlines(region, 0.1)(np.array([[1.5, 8.0], [8.5, 8.0]]), np.ones(2, bool))
    pts = np.concatenate(lines)
    assert region.contains(pts).all()
    assert pts[:, 1].max() <= 5.0 + 1e-9              # above the notch floor the cells do not touch


# ---- timeline ------------------------------------------------------------------------------------
def _scene(tmp_path, n=3, extra=None):
    kinds = ["single_integrator", "double_integrator", "unicycle"] * n
    return Scene({**SQUARE, **(extra or {})}, tmp_path / "scenario.yaml", list(range(n)), kinds[:n])


def _frame(scene, k, n=3):
    p = np.column_stack([np.arange(n) + 1.0 + 0.01 * k, np.full(n, 2.0)])
    return T.make_frame(scene, k, 0.1 * k, p, np.zeros(n), p + 0.5, np.ones(n, bool), k, p, np.ones(n, bool))


def test_timeline_keeps_frames_in_step_order_and_thins_a_long_live_run(tmp_path, monkeypatch):
    monkeypatch.setattr(T, "MAX_FRAMES", 10)
    scene = _scene(tmp_path)
    tl = T.Timeline(scene, live=True)
    tl.add_frames([_frame(scene, k) for k in range(6)])
    tl.add_frames([_frame(scene, 3), _frame(scene, 6)])          # an old step is ignored
    assert [f.k for f in tl.frames] == list(range(7))
    tl.add_frames([_frame(scene, k) for k in range(7, 12)])
    assert [f.k for f in tl.frames] == [0, 2, 4, 6, 7, 8, 9, 10, 11] and tl.dropped == 3
    u = tl.updates(8, -1.0)
    assert [f["k"] for f in u["frames"]] == [9, 10, 11]
    tl.add_series([(0.0, {"H": 2.0, "H_centroid": 1.0}), (0.2, {"H": 1.5, "H_centroid": 0.9})])
    tl.add_series([(0.2, {"H": 9.0}), (0.4, {"H": 1.2, "H_centroid": 0.8, "param_error": 3.0})])
    assert tl.series == {"t": [0.0, 0.2, 0.4], "H": [2.0, 1.5, 1.2], "H_centroid": [1.0, 0.9, 0.8],
                         "param_error": [None, None, 3.0]}
    assert tl.updates(11, 0.2)["series"] == {"t": [0.4], "H": [1.2], "H_centroid": [0.8], "param_error": [3.0]}


def test_frames_encode_nan_as_null_and_mark_lost_and_outside_agents(tmp_path):
    scene = Scene({"region": {"preset": "notch"}, "density": {"kind": "uniform"}},
                  tmp_path / "s.yaml", [0, 1, 2], ["unicycle"] * 3)
    p = np.array([[1.0, 1.0], [5.0, 8.0], [2.0, 2.0]])             # agent 1 is in the notch (outside)
    sp = np.array([[np.nan, 1.0], [1.0, 1.0], [1.0, 1.0]])
    f = T.make_frame(scene, 4, 0.2, p, np.zeros(3), sp, np.array([True, True, False]), 4, p, np.ones(3, bool))
    assert f.data["sx"][0] is None and f.data["lost"] == [2] and f.data["out"] == [1]
    json.dumps(f.data, allow_nan=False)


def test_cells_are_cached_and_rationed(tmp_path):
    scene = _scene(tmp_path)
    tl = T.Timeline(scene, live=True)
    tl.add_frames([_frame(scene, 0)])
    first = tl.cells(0)
    assert first and tl.cells(0) is first
    assert tl.cells(99) is None
    tl.add_frames([_frame(scene, 1)])
    tl._cells_cost = 60.0                          # the last outline took a minute: wait before the next
    assert tl.cells(1, budget=True) is None and tl.cells(1) is not None


# ---- scene ----------------------------------------------------------------------------------------
def test_density_image_is_transparent_outside_the_region(tmp_path):
    scene = Scene({"region": {"preset": "L-obstacle"}, "density": {"kind": "gaussian_mixture",
                   "components": [{"weight": 1, "mean": [6, 6], "sigma": 1.5}]}},
                  tmp_path / "s.yaml", [0], ["unicycle"])
    img = imread(io.BytesIO(scene.density_png()))
    X, Y, inside, _ = raster(scene.region.polygon, HEAT_RES)
    assert img.shape[:2] == X.shape
    np.testing.assert_array_equal(img[::-1, :, 3] > 0, inside)
    lum = img[..., :3].sum(axis=2)[::-1]
    near, far = np.unravel_index(np.argmin(np.hypot(X - 6, Y - 6)), X.shape), (5, X.shape[1] - 5)
    assert lum[near] < lum[far]                    # the colour map darkens where phi is high
    js = scene.as_json()
    assert not js["density"]["uniform"] and js["nonconvex"]
    ring = np.asarray(js["blocked"][0]).reshape(-1, 2)          # the L cut out of the square, one polygon
    x, y = ring[:, 0], ring[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert len(js["blocked"]) == 1 and area == pytest.approx(10 / 3 * 5 / 3 + 2.5 * 5)


def test_estimate_image_of_the_true_weights_equals_an_agent_with_them(runs):
    run = load_run(runs["adaptive"])
    scene = Scene(run.scenario, run.path / "scenario.yaml", run.ids, run.kinds)
    weights = np.asarray(run.scenario["density"]["weights"], float)
    png, peak = scene.estimate_png(None)
    assert (png, peak) == scene.estimate_png(weights)
    half, half_peak = scene.estimate_png(weights * 0.5)
    same = np.abs(imread(io.BytesIO(half)) - imread(io.BytesIO(png))).max()
    assert same <= 1.01 / 255 and half_peak == pytest.approx(peak / 2)   # own scale: the shape, and its peak
    one_peak = weights.copy()
    one_peak[0] = 0.1
    assert scene.estimate_png(one_peak)[0] != png
    X, Y, inside, _ = raster(scene.region.polygon, HEAT_RES)
    q = np.column_stack([X[inside], Y[inside]])
    assert peak == pytest.approx((run.density.features(q) @ weights).max())


# ---- sources ---------------------------------------------------------------------------------------
def test_finished_timeline_holds_the_runs_numbers(runs):
    for kind in ("plain", "adaptive", "nonconvex"):
        run = load_run(runs[kind])
        tl = sources.finished_timeline(runs[kind])
        assert not tl.live and tl.status.startswith("completed")
        assert [f.k for f in tl.frames] == list(range(len(run.t)))
        for f in tl.frames[::7]:
            np.testing.assert_allclose(f.data["x"], run.positions[f.k, :, 0], atol=1e-5)
            np.testing.assert_allclose(f.data["sy"], run.setpoints[f.k, :, 1], atol=1e-5)
            assert f.gen_key == f.k                # the fixture has an outer step every step
        np.testing.assert_array_equal(tl.series["H"], run.H)
        if kind == "adaptive":
            np.testing.assert_array_equal(tl.frames[-1].a_hat, run.extras["a_hat"][-1])
            np.testing.assert_array_equal(tl.series["param_error"], run.extras["param_error"])
        if kind == "nonconvex":
            d = run.artifacts["excursions"]["outside_distance"]
            for f in tl.frames:
                assert f.data.get("out", []) == np.flatnonzero(d[f.k] > 0).tolist()


def test_finished_timeline_draws_cells_from_the_last_outer_step(tmp_path):
    """outer_period = 3 comm steps: frames between outer steps draw the cells of the last one."""
    from hetcov.cosim.master import run as run_master
    from hetcov.scenario import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text("agents: [{kind: single_integrator, positions: [[1, 1], [8, 2], [4, 7]]}]\n"
                    "timing: {comm_step: 0.1, outer_period: 0.3, stop_time: 1.0, tolerance: 0}\n")
    run_master(load_scenario(path), out_dir=tmp_path / "run")
    tl = sources.finished_timeline(tmp_path / "run")
    assert [f.gen_key for f in tl.frames] == [0, 0, 0, 3, 3, 3, 6, 6, 6, 9, 10]
    data = load_run(tmp_path / "run")
    f = tl.frames[5]
    np.testing.assert_array_equal(f.gen_points, data.positions[3])


def test_master_feed_records_every_outer_step_and_hands_over_the_latest(tmp_path):
    scene = _scene(tmp_path)
    feed = sources.MasterFeed()
    tl = T.Timeline(scene, live=True)
    pump = sources.Pump(feed, tl)
    poses = np.zeros((3, 5))
    decisions = []
    for k in range(6):
        if k % 2 == 0:
            decisions.append(OuterDecision(setpoints=np.full((3, 2), k), masses=np.ones(3),
                                           centroids=np.zeros((3, 2)), H=10.0 - k, H_centroid=5.0,
                                           extras={"param_error": float(k), "a_hat": np.ones((3, 2))}))
        poses = poses + 1.0
        feed(k, 0.1 * k, poses, decisions[-1], np.ones(3, bool))
        if k in (2, 5):
            pump.once()
    assert feed.latest[0] == 5
    assert [f.k for f in tl.frames] == [2, 5]
    assert tl.frames[1].gen_key == 4 and tl.frames[1].gen_points[0, 0] == 5.0
    assert tl.frames[1].data["x"] == [6.0, 6.0, 6.0] and tl.frames[1].data["sx"] == [4.0] * 3
    assert tl.series["t"] == [0.0, 0.2, 0.4] and tl.series["H"] == [10.0, 8.0, 6.0]
    assert tl.series["param_error"] == [0.0, 2.0, 4.0] and "a_hat" not in tl.series
    poses[:] = -1.0                                  # the feed copied the poses it was given
    assert tl.frames[1].data["x"] == [6.0, 6.0, 6.0]


def test_file_follower_reads_a_run_directory_as_the_writer_fills_it(tmp_path, runs):
    """The real writer, flushed in two parts, then finished: frames and costs arrive, then the
    finished run replaces the live timeline."""
    src = load_run(runs["plain"])
    run_dir = tmp_path / "growing"
    resolved = yaml.safe_load((runs["plain"] / "scenario.yaml").read_text())
    rec = RunRecorder(run_dir, resolved, src.ids.tolist(), src.kinds.tolist())
    scene = sources.live_scene(run_dir)
    tl = T.Timeline(scene, live=True)
    follower = sources.FileFollower(run_dir, tl)

    def write(ks):
        for k in ks:
            poses = np.column_stack([src.positions[k], src.headings[k], src.velocities[k]])
            rec.outer_sample(src.t[k], OuterDecision(setpoints=src.setpoints[k], masses=src.masses[k],
                                                     centroids=src.setpoints[k], H=src.H[k],
                                                     H_centroid=src.H_centroid[k]))
            rec.agents_sample(src.t[k], poses, src.setpoints[k], src.masses[k])
        rec.flush()

    write(range(0, 15))
    follower.poll()
    assert [f.k for f in tl.frames] == list(range(15)) and tl.live
    with open(run_dir / "agents.csv", "a") as f:
        f.write("1.5,0,single_integrator,1.0,")        # a line cut off mid-write: not read yet
    follower.poll()
    assert len(tl.frames) == 15
    np.testing.assert_allclose(tl.frames[14].data["y"], src.positions[14, :, 1], atol=1e-5)
    np.testing.assert_array_equal(tl.series["H"], src.H[:15])
    follower.STALL_S = 0.0                          # nothing new since: the page says so
    follower.poll()
    assert tl.status.startswith("no new data")
    rec.finish({"name": "growing", "status": "completed", "reason": "test"})
    follower.poll()
    assert follower.finished.is_set() and not tl.live and tl.epoch == 1


# ---- zenoh ----------------------------------------------------------------------------------------
def test_zenoh_feed_assembles_frames_from_the_bus(tmp_path):
    """A real zenoh bus: a 'master' session publishes POSE and STEP messages as an authenticated run
    does; the feed builds frame k on STEP k from the poses of state k, the live set from the STEP's
    list. The key comes from the key file bus.json names; forged, unsigned, replayed and foreign
    messages are dropped and change nothing."""
    scene = Scene({**SQUARE}, tmp_path / "s.yaml", [0, 1, 2], ["unicycle"] * 3)   # outer every 2 steps
    run_id = 0x1234
    key = K.write_key_file(tmp_path / "run.key")
    endpoint = bus.free_endpoint()
    master = bus.open_session(bus.make_config("peer", listen=[endpoint]))
    prefix = P.run_prefix("hetcov", run_id)
    (tmp_path / "bus.json").write_text(json.dumps({"endpoint": endpoint, "key_prefix": prefix,
                                                   "run_id": f"{run_id:016x}", "auth": True,
                                                   "key_file": str(tmp_path / "run.key")}))
    feed = ZenohFeed(tmp_path / "bus.json", scene)
    keys = P.keys(prefix)
    boss = P.Codec(run_id, P.MASTER, key)
    agents = {i: P.Codec(run_id, i, key) for i in range(3)}
    forger = P.Codec(run_id, 0, K.new_key())
    try:
        time.sleep(0.5)

        def state(k, ids):
            for i in ids:
                master.put(keys["pose"].format(id=i),
                           agents[i].pose(k, i, 0.1 * k, [i + 0.1 * k, 2.0, 0.5, 0.0, 0.0]))

        def step(k, ids):
            master.put(keys["step"], boss.step(k, 0.1 * k, 0.1, np.array(ids),
                                               np.array([[9.0, float(k)]] * len(ids)), np.ones(len(ids))))

        state(0, [0, 1, 2])
        step(0, [0, 1, 2])
        replay = agents[0].pose(1, 0, 0.1, [0.1, 2.0, 0.5, 0.0, 0.0])
        master.put(keys["pose"].format(id=0), replay)
        state(1, [1, 2])
        master.put(keys["pose"].format(id=0), replay)                                  # replayed
        master.put(keys["pose"].format(id=0), P.Codec(run_id + 1, 0, key).pose(1, 0, 0.1, [7] * 5))  # another run
        master.put(keys["pose"].format(id=0), forger.pose(1, 0, 0.1, [7] * 5))         # wrong key
        master.put(keys["pose"].format(id=0), P.Codec(run_id, 0).pose(1, 0, 0.1, [7] * 5))  # unsigned
        master.put(keys["step"], b"garbage")
        step(1, [0, 2])                                  # agent 1 lost at step 1
        wait = time.monotonic() + 5
        while (feed.latest is None or feed.latest[0] < 1) and time.monotonic() < wait:
            time.sleep(0.02)
        k, t, poses, setpoints, alive, gen, _, _ = feed.latest
        assert k == 1 and t == pytest.approx(0.1)
        np.testing.assert_array_equal(poses[:, 0], [0.1, 1.1, 2.1])    # a lost agent: its last pose, as the master keeps it
        np.testing.assert_array_equal(alive, [True, False, True])
        np.testing.assert_array_equal(setpoints[[0, 2]], [[9.0, 1.0], [9.0, 1.0]])
        assert gen[0] == 0 and gen[1][1, 0] == 1.0        # cells from the outer step 0
        assert feed.dropped == 5
        step(2, [0, 2])                                  # the STEP before the poses it was made from
        time.sleep(0.3)
        assert feed.latest[0] == 1
        state(2, [0, 2])
        wait = time.monotonic() + 5
        while feed.latest[0] < 2 and time.monotonic() < wait:
            time.sleep(0.02)
        assert feed.latest[0] == 2 and feed.latest[2][:, 0].tolist() == [0.2, 1.1, 2.2]
        assert feed.latest[5][0] == 2 and feed.incomplete == 0      # an outer step: new cells
        master.put(keys["step"], boss.bye(2))
        assert feed.ended.wait(5)
    finally:
        feed.close()
        master.close()


def test_the_feed_of_an_authenticated_run_needs_its_key(tmp_path):
    info = {"endpoint": "tcp/127.0.0.1:1", "key_prefix": "hetcov/00", "run_id": "00", "auth": True}
    with pytest.raises(HetcovError, match="authenticated; give --key-file"):
        run_key(info, "bus.json")
    (tmp_path / "open.key").write_text(K.new_key().hex())
    (tmp_path / "open.key").chmod(0o644)
    with pytest.raises(HetcovError, match="accessible to others"):
        run_key({**info, "key_file": str(tmp_path / "open.key")}, "bus.json")
    key = K.write_key_file(tmp_path / "run.key")
    assert run_key({**info, "key_file": str(tmp_path / "run.key")}, "bus.json") == key
    assert run_key({**info, "auth": False}, "bus.json") is None
    decode = message_decoder(7)                          # an unauthenticated run
    assert decode(P.Codec(7, P.MASTER).bye(3)).type == P.BYE
    with pytest.raises(P.ProtocolError):
        decode(P.Codec(7, P.MASTER, key).bye(3))         # signed, and nothing to check it with


# ---- server ----------------------------------------------------------------------------------------
def test_server_serves_the_page_the_run_and_its_pictures(runs):
    tl = sources.finished_timeline(runs["adaptive"])
    with ViewServer(tl, "127.0.0.1", 0) as server:
        url = server.url
        status, ctype, body = get(url)
        assert status == 200 and b"viewer.js" in body and ctype.startswith("text/html")
        assert b"requestAnimationFrame" in get(url + "static/viewer.js")[2]
        scene = json.loads(get(url + "api/scene")[2])
        assert scene["adaptive"] and scene["n"] == 6 and not scene["nonconvex"]
        run = json.loads(get(url + "api/run")[2])
        assert not run["live"] and len(run["frames"]) == 31 and len(run["series"]["H"]) == 31
        cells = json.loads(get(url + "api/cells?g=30")[2])
        assert cells["g"] == 30 and len(cells["lines"]) >= 5
        for path in ("api/density.png", "api/estimate.png?agent=-1", "api/estimate.png?agent=2&k=30"):
            assert get(url + path)[2][:8] == b"\x89PNG\r\n\x1a\n"
        with urllib.request.urlopen(url + "api/estimate.png?agent=2&k=30") as r:
            a_hat = tl.frame_at_k(30).a_hat[2]
            assert float(r.headers["X-Hetcov-Peak"]) == tl.scene.estimate_png(a_hat)[1]
        for path, code in (("api/cells?g=999", 404), ("api/cells?g=x", 400), ("nothing", 404),
                           ("static/../x", 404), ("api/estimate.png?agent=99&k=3", 404)):
            with pytest.raises(urllib.error.HTTPError) as err:
                get(url + path)
            assert err.value.code == code, path


def test_events_stream_pushes_new_frames_and_the_switch_to_the_finished_run(tmp_path, runs):
    scene = _scene(tmp_path)
    tl = T.Timeline(scene, live=True)
    tl.add_frames([_frame(scene, 0)])
    got = []
    with ViewServer(tl, "127.0.0.1", 0) as server:
        def listen():
            with urllib.request.urlopen(server.url + "api/events?k=0&epoch=0", timeout=10) as r:
                for line in r:
                    got.append(line.decode().strip())
                    if line.startswith(b"event: reload"):
                        return

        reader = threading.Thread(target=listen, daemon=True)
        reader.start()
        time.sleep(0.3)
        tl.add_frames([_frame(scene, 1), _frame(scene, 2)])
        tl.add_series([(0.1, {"H": 1.0, "H_centroid": 0.5})])
        time.sleep(0.5)
        tl.replace(sources.finished_timeline(runs["plain"]))
        reader.join(5)
    data = [json.loads(line[6:]) for line in got if line.startswith("data: {\"epoch")]
    ks = [f["k"] for d in data for f in d["frames"]]
    assert ks == [1, 2]
    assert any(d.get("series", {}).get("H") == [1.0] for d in data)
    assert any("cells" in d for d in data)
    assert got[-1] == "event: reload"


def test_listen_addresses():
    assert parse_listen("127.0.0.1:9000", 1) == ("127.0.0.1", 9000)
    assert parse_listen(":0", 1) == ("127.0.0.1", 0)
    assert parse_listen("0.0.0.0", 8765) == ("0.0.0.0", 8765)
    assert parse_listen("[::1]:80", 1) == ("::1", 80)
    for bad in ("host:x", "h:70000"):
        with pytest.raises(HetcovError, match="--listen"):
            parse_listen(bad, 1)


# ---- command line ------------------------------------------------------------------------------------
def hetcov(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "hetcov.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.slow
def test_view_command_errors_are_one_line(tmp_path, runs):
    busy = ViewServer(sources.finished_timeline(runs["plain"]), "127.0.0.1", 0)
    try:
        port = busy.httpd.server_address[1]
        cases = [(["view", str(tmp_path / "none")], "no such directory"),
                 (["view", str(tmp_path)], "no scenario.yaml"),
                 (["view", str(runs["plain"]), "--listen", "127.0.0.1:x"], "--listen"),
                 (["view", str(runs["plain"]), "--listen", f"127.0.0.1:{port}"], "cannot listen"),
                 (["view", str(runs["plain"]), "--key-file", str(tmp_path / "k")], "key file"),
                 (["run", "x.yaml", "--listen", "127.0.0.1:0"], "only with --view")]
        for args, text in cases:
            proc = hetcov(*args)
            assert proc.returncode == 2, (args, proc.stderr)
            lines = proc.stderr.strip().splitlines()
            assert len(lines) == 1 and text in lines[0], (args, proc.stderr)
    finally:
        busy.close()


def test_master_calls_on_step_with_every_recorded_step(tmp_path):
    from hetcov.cosim.master import run as run_master
    from hetcov.scenario import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text("agents: [{kind: unicycle, positions: [[1, 1], [8, 2]]}]\n"
                    "timing: {comm_step: 0.1, outer_period: 0.2, stop_time: 1.0, tolerance: 0}\n")
    seen = []
    run_master(load_scenario(path), out_dir=tmp_path / "run",
               on_step=lambda k, t, poses, d, alive: seen.append((k, t, poses[:, :2].copy(), d.H)))
    data = load_run(tmp_path / "run")
    assert [s[0] for s in seen] == list(range(11))
    np.testing.assert_array_equal(np.array([s[2] for s in seen]), data.positions)
    np.testing.assert_array_equal([s[1] for s in seen], data.t)
    assert [s[3] for s in seen][::2] == data.H.tolist()[:6]


@pytest.mark.slow
def test_a_stale_bus_json_falls_back_to_the_files(tmp_path):
    """A distributed run whose master died: bus.json is left behind, nothing listens there. The
    viewer says so and shows what the files hold."""
    import signal

    run_dir = make_run_dir(tmp_path / "killed", n=5, steps=20, write_npz=False)
    (run_dir / "bus.json").write_text(json.dumps({"endpoint": bus.free_endpoint(), "run_id": "00000000000000ab",
                                                  "key_prefix": "hetcov/00000000000000ab"}))
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "view", str(run_dir), "--listen", "127.0.0.1:0"],
                            stderr=subprocess.PIPE, text=True)
    try:
        warning = proc.stderr.readline()
        assert "cannot reach the run's bus" in warning and "following the run's files instead" in warning
        url = proc.stderr.readline().split(" at ")[1].split()[0]
        snap = json.loads(get(url + "api/run")[2])
        assert snap["live"] and snap["frame_count"] == 21
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0
