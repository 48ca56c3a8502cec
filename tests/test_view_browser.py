"""The viewer's page in a real headless browser (Debian's chromium through Playwright): a finished
run plays, pauses, changes speed and scrubs to its last frame with the final H; a live in-process
run (`hetcov run --view`, 200 agents) and a live distributed run (`hetcov view` on its zenoh bus)
are followed within a second; screenshots show a drawing; the frame rate is measured.

Numbers measured here are printed (pytest -s shows them)."""

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from browser_support import Page, browser, drawing_check, free_port, wait_for  # noqa: F401
from hetcov.cosim.master import run as run_master
from hetcov.scenario import load_scenario
from hetcov.transport.factory import make_transport
from hetcov.view.sources import finished_timeline
from hetcov.view.server import ViewServer
from hetcov.viz.rundata import load_run
from test_viz_fixture import make_run_dir

ROOT = Path(__file__).resolve().parents[1]
CH3 = ROOT / "configs" / "thesis" / "ch3_uniform_random.yaml"
TEAM_200 = """name: team200
region: {preset: square}
density:
  kind: gaussian_mixture
  components: [{weight: 1, mean: [2.5, 2.5], sigma: 1.5}, {weight: 1, mean: [7.5, 7.0], sigma: 1.2}]
agents:
  - {kind: single_integrator, count: 67, placement: {random: {seed: 1, min_spacing: 0.05}}}
  - {kind: double_integrator, count: 67, placement: {random: {seed: 2, min_spacing: 0.05}}}
  - {kind: unicycle, count: 66, placement: {random: {seed: 3, min_spacing: 0.05}}}
timing: {comm_step: 0.05, outer_period: 0.05, solver_step: 0.01, stop_time: 60, tolerance: 0}
"""


def number(page, selector):
    """A number the page shows (6 significant digits), e.g. '0.562793' or '1.2000 s'."""
    return float(page.text(selector).split()[0])


def url_from(proc, marker, timeout=60):
    """The page's address from a hetcov process's stderr (read on a thread: a process that prints
    something else and waits must not hang the test)."""
    lines, found = [], queue.Queue()

    def read():
        for line in proc.stderr:
            lines.append(line)
            if marker in line and "http://" in line:
                found.put(line[line.index("http://"):].split()[0])
                return
        found.put(None)

    threading.Thread(target=read, daemon=True).start()
    try:
        url = found.get(timeout=timeout)
    except queue.Empty:
        raise AssertionError(f"no page address within {timeout} s: {''.join(lines)}") from None
    if url is None:
        raise AssertionError(f"no page address ({marker!r}) before the process closed stderr: {''.join(lines)}")
    return url


def sample(page):
    """What the page shows, and the (machine's) time at which the page showed it."""
    h = page.hook()
    h["wall"] = h["now"]
    return h


def check_positions(samples, run, skip=()):
    """Every sampled frame shows the run's positions at its step (but for the agents in `skip`)."""
    for s in samples:
        keep = [i for i in range(run.positions.shape[1]) if i not in s.get("skip", skip)]
        np.testing.assert_allclose(np.array(s["positions"], float)[keep], run.positions[s["k"]][keep], atol=2e-5)
        assert s["t"] == pytest.approx(run.t[s["k"]])


@pytest.mark.slow
def test_finished_run_plays_pauses_and_scrubs_to_the_final_H(browser, tmp_path):
    run_dir = tmp_path / "ch3"
    run_master(load_scenario(CH3, ["timing.stop_time=6"]), out_dir=run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    run = load_run(run_dir)
    with ViewServer(finished_timeline(run_dir), "127.0.0.1", 0) as server:
        page = Page(browser, server.url)
        p = page.page
        h = page.hook()
        assert not h["live"] and h["count"] == len(run.t) == 121
        assert page.text("#mode") == "finished" and "completed" in page.text("#status")
        p.click("#scrub")                                   # a user scrubs: focus the slider, End key
        p.keyboard.press("Home")
        page.wait("h.index === 0")
        assert page.hook()["t"] == 0 and number(page, "#cost-H") == pytest.approx(run.H[0], rel=1e-5)
        p.keyboard.press("End")
        page.wait(f"h.index === {len(run.t) - 1}")
        h = page.hook()
        assert number(page, "#cost-H") == pytest.approx(summary["cost_final"], rel=1e-5)
        assert number(page, "#cost-Hc") == pytest.approx(summary["cost_centroid_final"], rel=1e-5)
        assert h["H"] == summary["cost_final"] and page.text("#clock") == "t = 6.00 s"
        np.testing.assert_allclose(h["positions"], [a["final_position"] for a in summary["agents"]], atol=1e-5)
        time.sleep(0.3)                                     # the cells of the last frame arrive
        colours = drawing_check(p.locator("#map").screenshot())
        p.screenshot(path=str(tmp_path / "finished.png"))

        p.select_option("#speed", "4")
        p.click("#play")                                    # from the end: starts again at t = 0
        time.sleep(0.2)
        t0, w0 = page.hook()["t"], time.monotonic()
        assert t0 < 2.0
        time.sleep(1.0)
        h1, w1 = page.hook(), time.monotonic()
        rate = (h1["t"] - t0) / (w1 - w0)
        assert 2.0 < rate < 5.0, rate                       # 4x real time, give or take the sampling
        p.click("#play")                                    # pause
        still = page.hook()["index"]
        time.sleep(0.4)
        assert page.hook()["index"] == still
        check_positions([page.hook()], run)
        page.close()
    print(f"\nfinished page: {colours} colours; playback at 4x advanced {rate:.2f} s per s")


@pytest.mark.slow
def test_live_in_process_run_of_200_agents_is_followed_within_a_second(browser, tmp_path):
    """`hetcov run --view` with 200 agents: the page follows the run (its frames are the run's
    positions at their step, less than a second old), then shows the finished run, which plays
    smoothly; Ctrl-C ends the command with the run's exit code."""
    scenario = tmp_path / "team200.yaml"
    scenario.write_text(TEAM_200)
    run_dir = tmp_path / "run"
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(scenario), "--out", str(run_dir),
                             "--view", "--listen", f"127.0.0.1:{port}", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = url_from(proc, "watch the run")
        page = Page(browser, url)
        samples, live_fps = [], None
        deadline = time.monotonic() + 180
        while True:
            s = sample(page)
            if not s["live"]:
                break
            assert time.monotonic() < deadline, (s, proc.poll())
            if s["k"] is not None:
                samples.append(s)
            if live_fps is None and len(samples) >= 3:
                live_fps = page.page.evaluate("() => window.__hetcov.measureFps(3)")
            time.sleep(0.3)
        shot = page.page.locator("#map").screenshot()
        page.wait("!h.live && h.count > 200")
        run = load_run(run_dir)
        assert len(samples) >= 5, samples
        check_positions(samples, run)
        ages = [s["age"] for s in samples if s["k"] < len(run.t) - 1]   # the last frame ages once the run ended
        assert max(ages) < 1.0, [(s["k"], round(s["behind"], 3)) for s in samples]
        ks = [s["k"] for s in samples]
        assert ks == sorted(ks) and len(set(ks)) >= 4
        drawing_check(shot)
        h = page.hook()
        assert h["count"] == len(run.t) and page.text("#mode") == "finished"
        page.page.click("#play")
        page.page.select_option("#speed", "1")
        playback = page.page.evaluate("() => window.__hetcov.measureFps(5)")
        page.close()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0
        assert "shows it until Ctrl-C" in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    summary = json.loads((run_dir / "summary.json").read_text())
    print(f"\nlive run of 200 agents: {len(samples)} samples, frame age {min(ages):.3f}-{max(ages):.3f} s "
          f"(mean {np.mean(ages):.3f}); page rAF while following {live_fps['fps']:.1f} fps; "
          f"playback {playback['fps']:.1f} fps, draw {playback['draw_ms_mean']:.2f} ms mean, "
          f"{playback['draw_ms_max']:.1f} ms max; run wall {summary['wall_time_s']:.2f} s for "
          f"{summary['steps']} steps")
    assert playback["fps"] >= 24, playback


@pytest.mark.slow
def test_live_zenoh_run_is_followed_from_its_bus(browser, tmp_path):
    """A distributed run (every agent its own process): `hetcov view RUN_DIR` subscribes to its bus
    through bus.json. The page shows the run's positions at their step, less than a second after
    the master had them; an agent killed mid-run is marked lost; the end shows the finished run.
    The viewer is invisible to the run: no message dropped, nothing lost but the killed agent."""
    run_dir = tmp_path / "zrun"
    scenario = load_scenario(CH3, ["transport.kind=zenoh", "timing.stop_time=120", "timing.tolerance=0"])
    transport = make_transport(scenario, run_dir)
    walls = {}

    def on_step(k, t, poses, decision, alive):
        walls[k] = time.time()

    box = {}
    master = threading.Thread(target=lambda: box.setdefault("summary", run_master(
        scenario, out_dir=run_dir, transport=transport, on_step=on_step)), daemon=True)
    master.start()
    wait_for(lambda: (run_dir / "bus.json").exists() and len(walls) > 0, 60, "the distributed run")
    port = free_port()
    viewer = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "view", str(run_dir), "--listen",
                               f"127.0.0.1:{port}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = url_from(viewer, "zenoh")
        page = Page(browser, url)
        samples, killed_at, lost_after = [], None, None
        deadline = time.monotonic() + 180
        while True:
            s = sample(page)
            if not s["live"]:
                break
            assert time.monotonic() < deadline, s
            if s["k"] is not None:
                # how long the master had had a newer state than the one shown (0: none newer)
                newer = walls.get(s["k"] + 1)
                s["behind"] = s["wall"] - newer if newer is not None and newer < s["wall"] else 0.0
                # from its kill on, the killed agent's last pose on the bus and the master's record of
                # the step it missed may differ; the agent itself is checked by the lost marker
                s["skip"] = (4,) if killed_at is not None else ()
                samples.append(s)
            if killed_at is None and len(samples) >= 4:
                transport._procs[4].kill()
                killed_at = time.monotonic()
            if killed_at is not None and lost_after is None and 4 in s["lost"]:
                lost_after = time.monotonic() - killed_at
            time.sleep(0.25)
        shot = page.page.locator("#map").screenshot()
        page.wait("!h.live && h.count > 100")
        master.join(60)
        run = load_run(run_dir)
        assert len(samples) >= 6, samples
        check_positions(samples, run)
        # the last state is never on the bus (no STEP follows it): the finished run shows it
        ages = [s["behind"] for s in samples if s["k"] < len(run.t) - 2]
        assert max(ages) < 1.0, [(s["k"], round(s["behind"], 3)) for s in samples]
        assert lost_after is not None and lost_after < 2.0, lost_after
        drawing_check(shot)
        summary = box["summary"]
        assert summary["dropped_messages"] == 0
        assert [a["id"] for a in summary["agents_lost"]] == [4]
        assert page.hook()["count"] == len(run.t) and page.text("#mode") == "finished"
        page.close()
        viewer.send_signal(signal.SIGINT)
        assert viewer.wait(30) == 0
    finally:
        if viewer.poll() is None:
            viewer.kill()
            viewer.wait()
        master.join(60)
    print(f"\nzenoh run: {len(samples)} samples, the page behind the master by {min(ages):.3f}-"
          f"{max(ages):.3f} s (mean {np.mean(ages):.3f}); killed agent marked lost after {lost_after:.2f} s")


@pytest.mark.slow
def test_adaptive_and_nonconvex_pages(browser, tmp_path):
    """Adaptive runs show the parameter error and a chosen agent's estimate beside the true
    density; non-convex runs the time outside and who is outside now."""
    adaptive = make_run_dir(tmp_path / "adaptive", n=6, steps=30, adaptive=True)
    with ViewServer(finished_timeline(adaptive), "127.0.0.1", 0) as server:
        page = Page(browser, server.url)
        p = page.page
        assert p.is_visible("#adaptive") and not p.is_visible("#nonconvex")
        run = load_run(adaptive)
        assert number(page, "#param-error") == pytest.approx(run.extras["param_error"][-1], rel=1e-5)
        p.select_option("#agent", "2")
        p.wait_for_function("() => document.getElementById('est-agent').dataset.agent === '2' && "
                            "document.getElementById('est-agent').naturalWidth > 0")
        p.wait_for_function("() => document.getElementById('est-true').naturalWidth > 0")
        scene = finished_timeline(adaptive).scene
        peak = float(page.text("#est-caption").rsplit("peak", 1)[1])
        assert peak == pytest.approx(scene.estimate_png(run.extras["a_hat"][-1][2])[1], rel=1e-5)
        drawing_check(p.locator("#map").screenshot())
        page.close()
    # the thesis' notch with plain clipping: agents leave the region early in the run
    nonconvex = tmp_path / "ch5"
    run_master(load_scenario(ROOT / "configs/thesis/ch5_nonconvex.yaml", ["timing.stop_time=4"]),
               out_dir=nonconvex)
    with ViewServer(finished_timeline(nonconvex), "127.0.0.1", 0) as server:
        page = Page(browser, server.url)
        p = page.page
        run = load_run(nonconvex)
        assert p.is_visible("#nonconvex") and not p.is_visible("#adaptive")
        total = json.loads((nonconvex / "summary.json").read_text())["time_outside"]
        assert number(page, "#time-outside") == pytest.approx(total, rel=1e-5) and total > 0
        d = run.artifacts["excursions"]["outside_distance"]
        k = int(np.argmax((d > 0).sum(axis=1)))             # a frame with an agent outside
        page.page.evaluate(f"() => window.__hetcov.scrubTo({k})")
        page.wait(f"h.index === {k}")
        assert page.text("#n-outside") == str(int((d[k] > 0).sum())) != "0"
        drawing_check(p.locator("#map").screenshot())
        page.close()


@pytest.mark.slow
def test_a_run_started_without_view_is_followed_through_its_files(tmp_path):
    """`hetcov view` on the directory of an in-process run that is being written: frames arrive
    with the files' flushes (about once a second), each the run's numbers; then the finished run."""
    import urllib.request

    scenario = tmp_path / "team.yaml"
    scenario.write_text(TEAM_200)
    run_dir = tmp_path / "run"
    runner = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(scenario), "--out", str(run_dir),
                               "--quiet"])
    wait_for(lambda: (run_dir / "agents.csv").is_file() and (run_dir / "agents.csv").stat().st_size > 30000,
             60, "the run's first flush")
    runner.send_signal(signal.SIGSTOP)               # the viewer must meet the run while it is written
    port = free_port()
    viewer = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "view", str(run_dir), "--listen",
                               f"127.0.0.1:{port}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        try:
            url = url_from(viewer, "following its files")
        finally:
            runner.send_signal(signal.SIGCONT)
        counts, live = [], True
        deadline = time.monotonic() + 180
        while live:
            assert time.monotonic() < deadline, counts[-1:]
            with urllib.request.urlopen(url + "api/run", timeout=10) as r:
                snap = json.loads(r.read())
            live = snap["live"]
            if live:
                counts.append((snap["frame_count"], snap["frames"][-1] if snap["frames"] else None))
            time.sleep(0.3)
        assert runner.wait(60) == 0
        run = load_run(run_dir)
        grown = sorted({c for c, _ in counts})
        assert len(grown) >= 2 and grown[0] < grown[-1], grown
        for _, f in counts:
            if f is not None:
                np.testing.assert_allclose(f["x"], run.positions[f["k"], :, 0], atol=1e-5)
        assert snap["frame_count"] == len(run.t)
        viewer.send_signal(signal.SIGINT)
        assert viewer.wait(30) == 0
    finally:
        for proc in (viewer, runner):
            if proc.poll() is None:
                proc.kill()
                proc.wait()
