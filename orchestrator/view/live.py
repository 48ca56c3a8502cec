"""Serving the viewer: for a run of this process (`hetcov run --view`) and for a run directory
(`hetcov view RUN_DIR`: finished, being written, or a distributed run on its bus)."""

import sys
import time
from pathlib import Path

from hetcov import contracts as C
from hetcov.agents.keys import read_key_file
from hetcov.errors import HetcovError

from . import sources
from .scene import Scene
from .server import ViewServer, parse_listen
from .timeline import Timeline

DEFAULT_PORT = 8765


def open_server(timeline, listen=None):
    """The server on `listen` (HOST:PORT); without it on 127.0.0.1:8765, or a free port if that is
    taken."""
    if listen is not None:
        host, port = parse_listen(listen, DEFAULT_PORT)
        return ViewServer(timeline, host, port)
    try:
        return ViewServer(timeline, "127.0.0.1", DEFAULT_PORT)
    except HetcovError:
        return ViewServer(timeline, "127.0.0.1", 0)


def _say(text):
    print(f"hetcov view: {text}", file=sys.stderr, flush=True)


def wait_for_interrupt(check=None, every=0.5):
    """Sleep until Ctrl-C; `check()` runs every `every` seconds meanwhile."""
    try:
        while True:
            time.sleep(every)
            if check is not None:
                check()
    except KeyboardInterrupt:
        pass


class LiveView:
    """The page of a run in this process: `feed` is the master's on_step; `finish(run_dir)` shows
    the finished run from its directory and serves it until Ctrl-C."""

    def __init__(self, scenario, listen=None):
        ids = [a.id for a in scenario.agents]
        kinds = [a.kind for a in scenario.agents]
        scene = Scene(scenario.resolved, scenario.source, ids, kinds, scenario.name)
        self.timeline = Timeline(scene, live=True)
        self.feed = sources.MasterFeed()
        self.pump = sources.Pump(self.feed, self.timeline)
        self.server = open_server(self.timeline, listen)
        self.pump.start()
        _say(f"watch the run at {self.server.url}")

    def finish(self, run_dir, linger=True):
        self.pump.stop()
        try:
            self.timeline.replace(sources.finished_timeline(run_dir))
        except HetcovError as exc:
            self.timeline.set_status(f"the run ended; its directory cannot be read: {exc}")
        if linger:
            _say(f"the run has ended; {self.server.url} shows it until Ctrl-C")
            wait_for_interrupt()
        self.close()

    def close(self):
        self.pump.stop()
        self.server.close()


def serve_run_dir(run_dir, listen=None, key_file=None, zenoh_config=None):
    """`hetcov view RUN_DIR` until Ctrl-C."""
    state = sources.run_state(run_dir)
    key = None
    if key_file is not None:
        key = read_key_file(key_file)
    if state == "finished":
        timeline = sources.finished_timeline(run_dir)
    else:
        timeline = Timeline(sources.live_scene(run_dir), live=True)
    server = open_server(timeline, listen)
    feed = pump = files = None
    ended = {}

    def check():
        if feed is None or not feed.ended.is_set() or files.finished.is_set():
            return
        since = ended.setdefault("at", time.monotonic())
        if time.monotonic() - since > 5 and timeline.live and "said" not in ended:
            ended["said"] = True
            timeline.set_status("the master left the bus without finishing the run directory")

    try:
        what = "the finished run"
        if state != "finished":
            files = sources.FileFollower(run_dir, timeline, frames=True)
            files.poll()                             # what the run has written so far
            what = "the run, following its files (updates about once a second)"
            if state == "zenoh" and not files.finished.is_set():
                from .follow_zenoh import ZenohFeed   # zenoh loads only for a distributed run
                try:
                    feed = ZenohFeed(Path(run_dir) / C.BUS_FILE, timeline.scene, key, zenoh_config)
                except HetcovError as exc:
                    if key is not None or zenoh_config is not None:
                        raise
                    _say(f"warning: {exc}; following the run's files instead")
                else:
                    files.frames = False             # frames from the bus from now on
                    pump = sources.Pump(feed, timeline)
                    pump.start()
                    timeline.set_status("running (live from the zenoh bus)")
                    what = "the distributed run, live (zenoh)"
            files.start()
        _say(f"{what} at {server.url} (Ctrl-C to stop)")
        wait_for_interrupt(check)
    finally:
        for part in (pump, files):
            if part is not None:
                part.stop()
        if feed is not None:
            feed.close()
        server.close()
    return 0
