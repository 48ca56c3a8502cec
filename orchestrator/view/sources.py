"""Where the viewer's frames come from.

- `finished_timeline(run_dir)`: a run directory read whole (finished, or stopped), for playback.
- `MasterFeed`: the in-process master's per-step hook (`hetcov run --view`). It keeps only the
  latest sample and the cost rows, so the run loop pays for a copy of the pose array per step.
- `Pump`: takes a feed's latest sample at the display rate and appends it to the live timeline.
- `FileFollower`: tails a run directory that is being written (agents.csv, outer.csv, flushed about
  once a second) and loads the finished run when summary.json appears.
The zenoh subscriber of a distributed run is in follow_zenoh.py.
"""

import json
import threading
import time
from pathlib import Path

import numpy as np
import yaml

from hetcov import contracts as C
from hetcov.errors import HetcovError
from hetcov.scenario import load_scenario
from hetcov.viz.rundata import load_run

from .scene import Scene
from .timeline import Timeline, make_frame

DISPLAY_HZ = 30
MAX_VALUES = 2_000_000           # numbers a finished run's frames send to the page, at most


def _status(summary):
    if not summary:
        return "stopped (no summary.json: killed?)"
    reason = summary.get("reason")
    return f"{summary.get('status', 'unknown')}" + (f": {reason}" if reason else "")


def finished_timeline(run_dir):
    run = load_run(run_dir)
    scene = Scene(run.scenario, run.path / C.SCENARIO_FILE, run.ids, run.kinds, run.name)
    tl = Timeline(scene, live=False)
    K, n = run.positions.shape[:2]
    count = int(min(5000, max(300, MAX_VALUES // (5 * max(n, 1)))))
    indices = run.frame_indices(count)
    h = scene.comm_step
    outer_steps = np.searchsorted(run.t, np.asarray(run.outer_t, float) - 1e-9 * max(h, 1.0))
    outer_steps = np.minimum(outer_steps, K - 1)
    a_hat = run.extras.get("a_hat")
    a_hat = np.asarray(a_hat, float) if a_hat is not None and np.ndim(a_hat) == 3 else None
    frames = []
    for k in indices:
        j = int(np.searchsorted(run.outer_t, run.t[k] + 1e-9 * max(h, 1.0), side="right")) - 1
        g = int(outer_steps[j]) if j >= 0 else int(k)
        frames.append(make_frame(scene, k, run.t[k], run.positions[k], run.headings[k],
                                 run.setpoints[k], run.alive[k], g, run.positions[g], run.alive[g],
                                 a_hat[j] if a_hat is not None and j >= 0 else None))
    tl.add_frames(frames)
    names = ["H", "H_centroid"] + [key for key, v in run.extras.items()
                                   if np.ndim(v) == 1 and len(v) == len(run.outer_t)
                                   and np.asarray(v).dtype.kind in "biuf"]
    columns = {"H": run.H, "H_centroid": run.H_centroid, **run.extras}
    tl.add_series([(t, {name: columns[name][j] for name in names}) for j, t in enumerate(run.outer_t)])
    tl.status = _status(run.summary)
    return tl


class MasterFeed:
    """`feed(k, t, poses, decision, alive)` is called by the master after every communication step
    (the master's `on_step`); the pump reads `latest` and `take_rows()` from another thread."""

    def __init__(self):
        self.latest = None
        self._rows = []
        self._taken = 0
        self._decision = None
        self._gen = None

    def __call__(self, k, t, poses, decision, alive):
        if decision is not self._decision:          # a new outer step: its positions make the cells
            self._decision = decision
            self._gen = (k, poses[:, :2].copy(), np.array(alive, bool))
            row = {"H": decision.H, "H_centroid": decision.H_centroid}
            row.update((key, v) for key, v in decision.extras.items() if np.ndim(v) == 0)
            self._rows.append((t, row))
        self.latest = (k, t, poses.copy(), decision.setpoints, np.array(alive, bool), self._gen,
                       decision.extras.get("a_hat"), time.time())

    def take_rows(self):
        end = len(self._rows)
        rows = self._rows[self._taken:end]
        self._taken = end
        return rows


class Pump(threading.Thread):
    """Moves a feed's latest sample into the live timeline DISPLAY_HZ times a second."""

    def __init__(self, feed, timeline):
        super().__init__(daemon=True, name="hetcov-view-pump")
        self.feed, self.timeline = feed, timeline
        self.stopping = threading.Event()

    def run(self):
        last_k = None
        while not self.stopping.wait(1.0 / DISPLAY_HZ):
            last_k = self.once(last_k)

    def once(self, last_k=None):
        """Move the cost rows and the latest frame (unless it is step `last_k`); returns its step."""
        rows = self.feed.take_rows()
        if rows:
            self.timeline.add_series(rows)
        sample = self.feed.latest
        if sample is None or sample[0] == last_k:
            return last_k
        k, t, poses, setpoints, alive, gen, a_hat, wall = sample
        gen_k, gen_points, gen_alive = gen
        frame = make_frame(self.timeline.scene, k, t, poses[:, :2], poses[:, 2], setpoints, alive,
                           gen_k, gen_points, gen_alive, a_hat, wall)
        self.timeline.add_frames([frame])
        if self.timeline.status.startswith("waiting"):
            self.timeline.set_status("running")
        return k

    def stop(self):
        self.stopping.set()
        self.once()


class _Tail:
    """New complete lines of a file that is being appended to."""

    def __init__(self, path):
        self.path = Path(path)
        self.offset = 0
        self.rest = b""
        self.header = None

    def lines(self):
        try:
            with open(self.path, "rb") as f:
                f.seek(self.offset)
                chunk = f.read()
        except FileNotFoundError:
            return []
        self.offset += len(chunk)
        data = self.rest + chunk
        cut = data.rfind(b"\n") + 1
        self.rest = data[cut:]
        lines = data[:cut].decode("utf-8", "replace").splitlines()
        if self.header is None and lines:
            self.header = lines.pop(0).strip().split(",")
        return lines


class FileFollower(threading.Thread):
    """Follows a run directory while it is written; `frames=False` reads only the cost rows (the
    zenoh subscriber brings the frames). When summary.json appears the finished run replaces the
    live timeline."""

    POLL_S = 0.2
    STALL_S = 10.0

    def __init__(self, run_dir, timeline, frames=True):
        super().__init__(daemon=True, name="hetcov-view-files")
        self.dir = Path(run_dir)
        self.timeline = timeline
        self.frames = frames
        self.stopping = threading.Event()
        scene = timeline.scene
        self.index = {int(i): j for j, i in enumerate(scene.ids)}
        self.n = len(scene.ids)
        self._agents = _Tail(self.dir / C.AGENTS_CSV)
        self._outer = _Tail(self.dir / C.OUTER_CSV)
        self._pending = {}
        self._gen = None
        self._grew = time.monotonic()
        self._said_stalled = False
        self.finished = threading.Event()

    def run(self):
        while not self.stopping.is_set():
            try:
                self.poll()
            except HetcovError as exc:
                self.timeline.set_status(f"cannot read the run: {exc}")
            if self.finished.is_set() or self.stopping.wait(self.POLL_S):
                return

    def poll(self):
        done = (self.dir / C.SUMMARY_FILE).is_file()
        size = self._outer.offset + self._agents.offset
        self._read_outer()
        if self.frames:
            self._read_agents()
        now = time.monotonic()
        if self._agents.offset + self._outer.offset > size:
            self._grew = now
        elif self.frames and not done and now - self._grew > self.STALL_S and not self._said_stalled:
            self._said_stalled = True
            self.timeline.set_status(f"no new data for {self.STALL_S:g} s: the run may have stopped "
                                     "without finishing its directory")
        if done:
            self.timeline.replace(finished_timeline(self.dir))
            self.finished.set()

    def _read_outer(self):
        rows = []
        for line in self._outer.lines():
            cells = line.split(",")
            if self._outer.header is None or len(cells) != len(self._outer.header):
                continue
            try:
                values = [float(c) for c in cells]
            except ValueError:
                continue
            row = dict(zip(self._outer.header, values))
            rows.append((row.pop("t"), row))
        self.timeline.add_series(rows)

    def _read_agents(self):
        header = None
        frames = []
        scene = self.timeline.scene
        for line in self._agents.lines():
            header = header or {c: i for i, c in enumerate(self._agents.header or [])}
            cells = line.split(",")
            if len(cells) != len(header):
                continue
            t = cells[header["t"]]
            step = self._pending.setdefault(t, [])
            step.append(cells)
            if len(step) < self.n:
                continue
            del self._pending[t]
            frames.append(self._frame(scene, header, float(t), step))
            for old in [key for key in self._pending if float(key) < float(t)]:
                del self._pending[old]                      # a step cut off mid-write
        if frames:
            self.timeline.add_frames(frames)
            if self.timeline.status.startswith("waiting"):
                self.timeline.set_status("running (following the run directory's files)")

    def _frame(self, scene, header, t, rows):
        table = np.full((self.n, 6), np.nan)
        alive = np.ones(self.n, bool)
        cols = [header[c] for c in ("x", "y", "heading", "x_ref", "y_ref")]
        for cells in rows:
            i = self.index.get(int(float(cells[header["id"]])))
            if i is None:
                continue
            table[i, :5] = [float(cells[c]) for c in cols]
            if "alive" in header:
                alive[i] = cells[header["alive"]].strip() not in ("0", "0.0")
        k = int(round(t / scene.comm_step))
        if self._gen is None or k % scene.outer_every == 0:
            self._gen = (k, table[:, :2].copy(), alive.copy())
        return make_frame(scene, k, t, table[:, :2], table[:, 2], table[:, 3:5], alive, *self._gen)

    def stop(self):
        self.stopping.set()


def live_scene(run_dir):
    """The Scene of a run that is still being written: agents from its scenario.yaml, or (when
    that cannot be rebuilt here, e.g. a user's FMU is elsewhere) from the first step in agents.csv."""
    path = Path(run_dir)
    try:
        scenario = load_scenario(path / C.SCENARIO_FILE)
        ids, kinds = [a.id for a in scenario.agents], [a.kind for a in scenario.agents]
        return Scene(scenario.resolved, path / C.SCENARIO_FILE, ids, kinds, scenario.name)
    except HetcovError:
        pass
    resolved = yaml.safe_load((path / C.SCENARIO_FILE).read_text()) or {}
    deadline = time.monotonic() + 30
    while True:
        tail = _Tail(path / C.AGENTS_CSV)
        lines = tail.lines()
        if tail.header and lines:
            col = {c: i for i, c in enumerate(tail.header)}
            first = lines[0].split(",")[col["t"]]
            rows = [r.split(",") for r in lines if r.split(",")[col["t"]] == first]
            if len(rows) < len(lines):
                return Scene(resolved, path / C.SCENARIO_FILE, [int(float(r[col["id"]])) for r in rows],
                             [r[col["kind"]] for r in rows])
        if time.monotonic() > deadline:
            raise HetcovError(f"{path}: no agents in {C.AGENTS_CSV} within 30 s")
        time.sleep(0.2)


def run_state(run_dir):
    """'finished' (summary.json), 'zenoh' (bus.json: a distributed run is up), 'files' (being
    written), for `hetcov view`."""
    path = Path(run_dir)
    if not path.is_dir():
        raise HetcovError(f"{path}: not a run directory (no such directory)")
    if not (path / C.SCENARIO_FILE).is_file():
        raise HetcovError(f"{path}: not a hetcov run directory (no {C.SCENARIO_FILE})")
    if (path / C.SUMMARY_FILE).is_file():
        return "finished"
    if (path / C.BUS_FILE).is_file():
        return "zenoh"
    return "files"


def read_bus(path):
    try:
        info = json.loads(Path(path).read_text())
        int(info["run_id"], 16)
        info["key_prefix"], info["endpoint"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise HetcovError(f"{path}: not a hetcov bus.json ({exc})") from None
    return info
