"""The viewer's record of one run: frames (what the map shows at one communication step) and the
cost series (one row per outer step), filled by one source and read by the page's requests.

Frames are encoded for the page once, when they arrive. A live timeline keeps at most MAX_FRAMES:
beyond that the older half is thinned to every other frame, so that a long run stays light."""

import bisect
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

MAX_FRAMES = 6000
CELL_CACHE = 256
DIGITS = 5


def numbers(a):
    """A float array as a JSON list: rounded, NaN and infinities as null."""
    a = np.asarray(a, float)
    if np.isfinite(a).all():
        return np.round(a, DIGITS).tolist()
    return [None if not np.isfinite(v) else v for v in np.round(a, DIGITS).tolist()]


def scalar(v):
    v = float(v)
    return v if np.isfinite(v) else None


@dataclass
class Frame:
    k: int                      # communication step index
    t: float
    data: dict                  # the page's encoding
    gen_key: int                # step index of the positions the cells are drawn from
    gen_points: np.ndarray      # (n, 2)
    gen_alive: np.ndarray       # (n,) bool
    a_hat: np.ndarray | None = None      # adaptive runs: (n, m) estimates at this frame


def make_frame(scene, k, t, positions, headings, setpoints, alive, gen_key, gen_points, gen_alive,
               a_hat=None, wall=None):
    positions = np.asarray(positions, float)
    setpoints = np.asarray(setpoints, float)
    alive = np.asarray(alive, bool)
    data = {"k": int(k), "t": scalar(t), "g": int(gen_key),
            "x": numbers(positions[:, 0]), "y": numbers(positions[:, 1]), "h": numbers(headings),
            "sx": numbers(setpoints[:, 0]), "sy": numbers(setpoints[:, 1])}
    if wall is not None:
        data["w"] = wall
    if not alive.all():
        data["lost"] = np.flatnonzero(~alive).tolist()
    if scene.nonconvex:
        out = scene.outside(positions)
        if out.any():
            data["out"] = np.flatnonzero(out).tolist()
    return Frame(int(k), float(t), data, int(gen_key), np.asarray(gen_points, float),
                 np.asarray(gen_alive, bool), a_hat)


class Timeline:
    """Thread-safe: sources call add_frames/add_series/finish, the server reads with `since`."""

    def __init__(self, scene, live):
        self.scene = scene
        self.live = live
        self.status = "waiting for the run" if live else ""
        self.cond = threading.Condition()
        self.frames = []
        self.series = {"t": []}
        self.version = 0             # bumps on every change
        self.epoch = 0               # bumps when the whole timeline is replaced (live -> finished)
        self.dropped = 0             # frames thinned away
        self._cells = OrderedDict()
        self._cells_lock = threading.Lock()
        self._cells_cost = 0.0       # seconds the last cell outline took
        self._cells_at = 0.0

    # ---- writing (one source thread) ---------------------------------------------------------
    def add_frames(self, frames):
        with self.cond:
            last = self.frames[-1].k if self.frames else -1
            new = [f for f in frames if f.k > last]
            if not new:
                return
            self.frames.extend(new)
            if self.live and len(self.frames) > MAX_FRAMES:
                half = len(self.frames) // 2
                old = self.frames[:half]
                self.frames = old[::2] + self.frames[half:]
                self.dropped += len(old) - len(old[::2])
            self.version += 1
            self.cond.notify_all()

    def add_series(self, rows):
        """rows: (t, {name: value}) per outer step."""
        if not rows:
            return
        with self.cond:
            s = self.series
            for t, values in rows:
                if s["t"] and t <= s["t"][-1]:
                    continue
                i = len(s["t"])
                s["t"].append(scalar(t))
                for name, v in values.items():
                    col = s.setdefault(name, [None] * i)
                    col.append(scalar(v))
                for name, col in s.items():
                    if len(col) < i + 1:
                        col.append(None)
            self.version += 1
            self.cond.notify_all()

    def set_status(self, text):
        with self.cond:
            self.status = text
            self.version += 1
            self.cond.notify_all()

    def replace(self, other):
        """Take over a finished run's timeline (the live run ended): the page reloads it."""
        with self.cond:
            self.frames, self.series, self.status = other.frames, other.series, other.status
            self.scene = other.scene
            self.live = False
            self.epoch += 1
            self.version += 1
            self.cond.notify_all()
        with self._cells_lock:
            self._cells.clear()

    # ---- reading ----------------------------------------------------------------------------
    def snapshot(self, frame_from=0, series_from=0):
        with self.cond:
            return {"epoch": self.epoch, "live": self.live, "status": self.status,
                    "frames": [f.data for f in self.frames[frame_from:]],
                    "frame_count": len(self.frames),
                    "series": {k: v[series_from:] for k, v in self.series.items()},
                    "series_count": len(self.series["t"]), "version": self.version}

    def updates(self, after_k, after_t):
        """What arrived after frame step `after_k` and series time `after_t`."""
        with self.cond:
            i = bisect.bisect_right(self.frames, after_k, key=lambda f: f.k)
            j = bisect.bisect_right(self.series["t"], after_t)
            return {"epoch": self.epoch, "live": self.live, "status": self.status,
                    "frames": [f.data for f in self.frames[i:]],
                    "series": {k: v[j:] for k, v in self.series.items()},
                    "gen_key": self.frames[-1].gen_key if self.frames else None}

    def frame_at_k(self, k):
        with self.cond:
            i = bisect.bisect_left(self.frames, k, key=lambda f: f.k)
            if i < len(self.frames) and self.frames[i].k == k:
                return self.frames[i]
        return None

    def frame(self, index):
        with self.cond:
            if 0 <= index < len(self.frames):
                return self.frames[index]
        return None

    def frame_by_gen(self, gen_key):
        with self.cond:
            for f in reversed(self.frames):
                if f.gen_key == gen_key:
                    return f
        return None

    def cells(self, gen_key, budget=False):
        """The cell outlines for the generators of `gen_key` (JSON polylines), cached. With `budget`,
        None instead of computing while outlines would take more than a tenth of the wall time."""
        with self._cells_lock:
            if gen_key in self._cells:
                self._cells.move_to_end(gen_key)
                return self._cells[gen_key]
        if budget and time.monotonic() - self._cells_at < 9 * self._cells_cost:
            return None
        frame = self.frame_by_gen(gen_key)
        if frame is None:
            return None
        start = time.monotonic()
        lines = [numbers(np.asarray(p, float).ravel())
                 for p in self.scene.outlines(frame.gen_points, frame.gen_alive)]
        self._cells_at = time.monotonic()
        self._cells_cost = self._cells_at - start
        with self._cells_lock:
            self._cells[gen_key] = lines
            while len(self._cells) > CELL_CACHE:
                self._cells.popitem(last=False)
        return lines

    def wait(self, version, timeout):
        """Block until the timeline changed after `version` (or timeout); returns the version."""
        with self.cond:
            if self.version == version:
                self.cond.wait(timeout)
            return self.version
