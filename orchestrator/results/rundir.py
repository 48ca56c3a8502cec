"""The run directory's writer: written as the run goes, complete up to any interruption.

Files and columns are named in hetcov.contracts (the reader, results/reader.py, uses the same names):
scenario.yaml, events.jsonl and the CSV files are written from the start, the CSV files appended at
least once a second; timeseries.npz, the outer controller's artifacts and summary.json at the end,
also after a fault or an interruption. A run killed outright keeps scenario.yaml, events.jsonl and
the CSV files up to its last flush.
"""

import json
import math
import time
from pathlib import Path

import numpy as np
import yaml

from hetcov import contracts as C

from .manifest import record

FLUSH_SECONDS = 1.0


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, Path):
        return str(value)
    return value


def _csv_rows(samples, ids, kinds):
    """agents.csv rows (AGENT_COLUMNS) of buffered (t, poses, setpoints, masses, alive) samples;
    floats in shortest round-trip form. One repr of a list of tuples keeps the formatting in C
    (per-row Python costs 3x more); kinds are plain identifiers, so their quotes are dropped."""
    n = len(ids)
    t = np.repeat([s[0] for s in samples], n).tolist()
    block = np.concatenate([np.column_stack([p, sp, m]) for _, p, sp, m, _ in samples])
    alive = np.concatenate([a for *_, a in samples]).astype(int).tolist()
    rows = list(zip(t, ids * len(samples), kinds * len(samples), *block.T.tolist(), alive))
    return repr(rows)[2:-2].replace("), (", "\n").replace(", ", ",").replace("'", "") + "\n"


class _Series:
    """Growable stack of equally shaped samples."""

    def __init__(self):
        self.rows = []

    def append(self, value):
        self.rows.append(np.array(value, copy=True))

    def array(self):
        return np.stack(self.rows) if self.rows else np.empty(0)


class RunRecorder:
    """Collects the samples of one run; writes them to `run_dir` if given (None: memory only)."""

    def __init__(self, run_dir, resolved_scenario, ids, kinds, append=False):
        """`append`: go on with the CSV files and events of a run already there (`hetcov attach`);
        its scenario.yaml stays."""
        self.dir = Path(run_dir) if run_dir is not None else None
        self.ids = np.asarray(ids, dtype=int)
        self.kinds = np.asarray(kinds, dtype=str)
        self.series = {name: _Series() for name in C.SERIES + ("alive",)}
        self.outer = {name: _Series() for name in C.OUTER_SERIES}
        self.outer_scalar_names = None
        self._agent_buffer = []
        self._outer_buffer = []
        self._last_flush = time.monotonic()
        self._stamps_csv, self._stamp_buffer, self.stamps = None, [], None
        self.append = bool(append)
        if self.dir is not None and append:
            self._events = open(self.dir / C.EVENTS_FILE, "a")
            self._agents_csv = open(self.dir / C.AGENTS_CSV, "a")
            self._outer_csv = None
            header = (self.dir / C.OUTER_CSV).read_text().split("\n", 1)[0].strip().split(",") \
                if (self.dir / C.OUTER_CSV).is_file() else []
            if header[:len(C.OUTER_COLUMNS)] == list(C.OUTER_COLUMNS):
                self.outer_scalar_names = header[len(C.OUTER_COLUMNS):]
                self._outer_csv = open(self.dir / C.OUTER_CSV, "a")
        elif self.dir is not None:
            self.dir.mkdir(parents=True, exist_ok=True)
            (self.dir / C.MANIFEST_FILE).touch()
            record(self.dir, *(self.dir / name for name in (C.SCENARIO_FILE, C.EVENTS_FILE, C.AGENTS_CSV)))
            with open(self.dir / C.SCENARIO_FILE, "w") as f:
                yaml.safe_dump(_jsonable(resolved_scenario), f, sort_keys=False)
            self._events = open(self.dir / C.EVENTS_FILE, "w")
            self._agents_csv = open(self.dir / C.AGENTS_CSV, "w")
            self._agents_csv.write(",".join(C.AGENT_COLUMNS) + "\n")
            self._outer_csv = None

    def event(self, t, name, **fields):
        assert name in C.EVENTS, name
        if self.dir is not None:
            self._events.write(json.dumps(_jsonable({"t": t, "event": name, **fields})) + "\n")
            self._events.flush()

    def agents_sample(self, t, poses, setpoints, masses, alive=None):
        """One communication step: poses (n, 5), setpoints (n, 2), masses (n,), alive (n,) bool.
        A row of an agent that is not alive (lost, or not joined yet) keeps the position and heading
        it was last seen with; its velocity is unknown and written as NaN."""
        alive = np.ones(len(poses), bool) if alive is None else np.asarray(alive, bool)
        if not alive.all():
            poses = np.array(poses, dtype=float)
            poses[~alive, 3:5] = np.nan
        s = self.series
        s["t"].append(t)
        s["positions"].append(poses[:, :2])
        s["headings"].append(poses[:, 2])
        s["velocities"].append(poses[:, 3:5])
        s["setpoints"].append(setpoints)
        s["masses"].append(masses)
        s["alive"].append(alive)
        if self.dir is not None:
            self._agent_buffer.append((t, poses.copy(), np.array(setpoints), np.array(masses),
                                       alive.copy()))
            self._maybe_flush()

    @property
    def steps_recorded(self):
        return len(self.series["t"].rows)

    @property
    def outer_steps_recorded(self):
        return len(self.outer["H"].rows)

    def outer_sample(self, t, decision):
        o = self.outer
        o["outer_t"].append(t)
        o["H"].append(decision.H)
        o["H_centroid"].append(decision.H_centroid)
        o["centroids"].append(decision.centroids)
        scalars = {}
        for key, value in decision.extras.items():
            if np.ndim(value) == 0:
                scalars[key] = float(value)
            o.setdefault(key, _Series()).append(value)
        if self.dir is not None:
            if self.outer_scalar_names is None:
                self.outer_scalar_names = list(scalars)
                record(self.dir, self.dir / C.OUTER_CSV)
                self._outer_csv = open(self.dir / C.OUTER_CSV, "w")
                self._outer_csv.write(",".join(list(C.OUTER_COLUMNS) + self.outer_scalar_names)
                                      + "\n")
            row = [t, decision.H, decision.H_centroid] + [scalars.get(k, math.nan)
                                                          for k in self.outer_scalar_names]
            self._outer_buffer.append(",".join(repr(float(v)) for v in row))
            self._maybe_flush()

    def stamps_sample(self, t, stamps, t0):
        """Paced teams: the pose of each agent recorded at t, `stamps` (n, 4) of its state index, own
        time, wall-clock send and receive time (NaN: none heard); t0 the team's wall-clock start.
        Called before `agents_sample` of the same t, which writes both, the stamps first: every t in
        agents.csv has its stamps, also in a run killed at any moment."""
        stamps = np.asarray(stamps, float)
        row = np.column_stack([stamps[:, 0], stamps[:, 2] - t0, stamps[:, 3] - t0, t - stamps[:, 1]])
        if self.stamps is None:
            self.stamps = {name: _Series() for name in C.STAMP_SERIES}
        for name, column in zip(C.STAMP_SERIES, row.T):
            self.stamps[name].append(column)
        if self.dir is not None:
            if self._stamps_csv is None:
                path = self.dir / C.STAMPS_CSV
                fresh = not (self.append and path.is_file())
                record(self.dir, path)
                self._stamps_csv = open(path, "w" if fresh else "a")
                if fresh:
                    self._stamps_csv.write(",".join(C.STAMP_COLUMNS) + "\n")
            self._stamp_buffer.append((t, row))          # written with the agents' row of t

    def flush(self):
        """Write what is buffered to the CSV files now."""
        if self.dir is not None:
            self._maybe_flush(force=True)

    def _maybe_flush(self, force=False):
        now = time.monotonic()
        if not force and now - self._last_flush < FLUSH_SECONDS:
            return
        self._last_flush = now
        if self._stamp_buffer and self._stamps_csv is not None:     # first: every t in agents.csv has them
            lines = []
            for t, row in self._stamp_buffer:
                lines += [",".join([repr(float(t)), str(int(i))] + [repr(float(v)) for v in r])
                          for i, r in zip(self.ids.tolist(), row)]
            self._stamps_csv.write("\n".join(lines) + "\n")
            self._stamps_csv.flush()
            self._stamp_buffer.clear()
        if self._agent_buffer:
            self._agents_csv.write(_csv_rows(self._agent_buffer, self.ids.tolist(), self.kinds.tolist()))
            self._agents_csv.flush()
            self._agent_buffer.clear()
        if self._outer_buffer and self._outer_csv is not None:
            self._outer_csv.write("\n".join(self._outer_buffer) + "\n")
            self._outer_csv.flush()
            self._outer_buffer.clear()

    def arrays(self):
        arrays = {name: series.array() for name, series in self.series.items()}
        arrays.update({name: series.array() for name, series in self.outer.items()})
        arrays.update({name: series.array() for name, series in (self.stamps or {}).items()})
        arrays["ids"] = self.ids
        arrays["kinds"] = self.kinds
        return arrays

    def finish(self, summary, artifacts=None):
        if self.dir is None:
            return
        self._maybe_flush(force=True)
        if self.append:          # the reader joins the segments from the CSV files
            record(self.dir, *(self.dir / name for name in (*(artifacts or {}), C.SUMMARY_FILE)))
            self._write_summary(summary, artifacts)
            return
        record(self.dir, *(self.dir / name for name in (C.TIMESERIES_FILE, *(artifacts or {}), C.SUMMARY_FILE)))
        np.savez_compressed(self.dir / C.TIMESERIES_FILE, **self.arrays())
        self._write_summary(summary, artifacts)

    def _write_summary(self, summary, artifacts):
        for name, content in (artifacts or {}).items():
            np.savez_compressed(self.dir / name, **content)
        with open(self.dir / C.SUMMARY_FILE, "w") as f:
            json.dump(_jsonable(summary), f, indent=2)
            f.write("\n")
        for handle in (self._agents_csv, self._outer_csv, self._stamps_csv, self._events):
            if handle is not None:
                handle.close()
