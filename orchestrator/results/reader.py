"""The run directory's reader: every file the writer (results/rundir.py) makes, by the names in
hetcov.contracts, into plain arrays.

The arrays come from timeseries.npz; a run without it (killed, or interrupted before the end) falls
back to agents.csv and outer.csv, dropping a trailing line or time step cut off mid-write."""

import json
import zipfile
from pathlib import Path

import numpy as np

from hetcov import contracts as C
from hetcov.errors import HetcovError, RecordedFault
from hetcov.scenario.load import YamlError, parse_yaml


def read_run(run_dir) -> dict:
    """The fields of a run directory (the keyword arguments of viz.rundata.RunData)."""
    path = Path(run_dir)
    if path.is_file():
        raise HetcovError(f"{path}: is a file, not a run directory (give the folder that holds "
                          f"{C.SCENARIO_FILE})")
    if not path.is_dir():
        raise HetcovError(f"{path}: not a run directory (no such directory)")
    scenario_file = path / C.SCENARIO_FILE
    if not scenario_file.is_file():
        raise HetcovError(f"{path}: not a hetcov run directory (no {C.SCENARIO_FILE})")
    try:
        scenario = parse_yaml(scenario_file.read_text()) or {}
    except (OSError, UnicodeDecodeError) as exc:
        raise HetcovError(f"{scenario_file}: cannot read: {exc}") from None
    except YamlError as exc:
        raise HetcovError(f"{scenario_file}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(scenario, dict):
        raise HetcovError(f"{scenario_file}: expected a mapping")
    summary = _read_json(path / C.SUMMARY_FILE)
    events = _read_events(path / C.EVENTS_FILE)
    final_estimates = _read_npz(path / C.FINAL_ESTIMATES_FILE)
    artifacts = {p.stem: a for p in sorted(path.glob("*.npz"))
                 if p.name not in (C.TIMESERIES_FILE, C.FINAL_ESTIMATES_FILE)
                 and (a := _read_npz(p)) is not None}
    arrays = _read_npz(path / C.TIMESERIES_FILE)
    data, source = (_from_npz(arrays), "npz") if arrays is not None and "positions" in arrays else (None, "")
    if data is None and (path / C.AGENTS_CSV).is_file():
        data, source = _from_csv(path / C.AGENTS_CSV, path / C.OUTER_CSV), "csv"
    if data is None:
        damaged = " (timeseries.npz is damaged)" if (path / C.TIMESERIES_FILE).exists() else ""
        raise HetcovError(f"{path}: run directory has no trajectories (neither {C.TIMESERIES_FILE} "
                          f"nor {C.AGENTS_CSV}){damaged}")
    if len(data["t"]) == 0:
        if summary.get("status") == "fault":
            raise RecordedFault(f"{path}: nothing to show: the run ended by a fault before its first "
                                f"step: {summary.get('reason') or 'no reason recorded'}")
        raise HetcovError(f"{path}: run directory holds no time steps yet")
    return dict(path=path, summary=summary, scenario=scenario, events=events,
                final_estimates=final_estimates, artifacts=artifacts, source=source, **data)


def _read_json(p):
    if not p.is_file():
        return {}
    try:
        value = json.loads(p.read_text())
    except (ValueError, OSError):
        raise HetcovError(f"{p}: not valid JSON") from None
    if not isinstance(value, dict):
        raise HetcovError(f"{p}: expected a JSON object")
    return value


def _read_events(p):
    events = []
    if p.is_file():
        for line in p.read_text(errors="replace").splitlines():
            try:
                event = json.loads(line)
            except ValueError:
                continue      # a line cut off by an interruption
            if isinstance(event, dict):
                events.append(event)
    return events


def _read_npz(p):
    if not p.is_file():
        return None
    try:
        with np.load(p, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return None           # truncated by a fault: fall back to the CSV files


_MAIN = C.RUN_ARRAYS + ("alive",)


def _from_npz(z):
    """The arrays of timeseries.npz, or None when their shapes do not fit together (a damaged
    file: the reader falls back to the CSV files). A run with no step recorded has empty arrays."""
    if z["positions"].size == 0:
        return {"t": np.zeros(0)}
    if z["positions"].ndim != 3 or z["positions"].shape[2] != 2:
        return None
    K, n = z["positions"].shape[:2]
    Ko = len(z.get("outer_t", ()))
    shapes = {"t": (K,), "headings": (K, n), "velocities": (K, n, 2), "setpoints": (K, n, 2),
              "masses": (K, n), "alive": (K, n), "ids": (n,), "kinds": (n,), "outer_t": (Ko,),
              "H": (Ko,), "H_centroid": (Ko,), "centroids": (Ko, n, 2)}
    if "t" not in z or any(k in z and np.shape(z[k]) != s for k, s in shapes.items()):
        return None
    d = {
        "t": np.asarray(z["t"], float),
        "positions": np.asarray(z["positions"], float),
        "headings": np.asarray(z.get("headings", np.zeros((K, n))), float),
        "velocities": np.asarray(z.get("velocities", np.zeros((K, n, 2))), float),
        "setpoints": np.asarray(z.get("setpoints", np.full((K, n, 2), np.nan)), float),
        "masses": np.asarray(z.get("masses", np.full((K, n), np.nan)), float),
        "alive": np.asarray(z.get("alive", np.ones((K, n))), bool),
        "ids": np.asarray(z.get("ids", np.arange(n))),
        "kinds": np.asarray(z.get("kinds", np.array([C.SINGLE_INTEGRATOR] * n))).astype(str),
        "outer_t": np.asarray(z.get("outer_t", np.zeros(0)), float),
        "H": np.asarray(z.get("H", np.zeros(0)), float),
        "H_centroid": np.asarray(z.get("H_centroid", np.zeros(0)), float),
        "centroids": np.asarray(z["centroids"], float) if "centroids" in z else None,
    }
    d["extras"] = {k: v for k, v in z.items() if k not in _MAIN}
    return d


def read_outer(run_dir):
    """outer.csv of a run as {column: float array} (empty without the file); a line cut off
    mid-write is dropped."""
    header, rows = _read_table(Path(run_dir) / C.OUTER_CSV)
    if not rows:
        return {name: np.empty(0) for name in header}
    try:
        table = np.array(rows, dtype=float)
    except ValueError:
        table = np.array([[_float(v) for v in r] for r in rows], dtype=float)
    return {name: table[:, j] for j, name in enumerate(header)}


def read_stamps(run_dir):
    """stamps.csv of a paced run as {STAMP_SERIES name: (K, n) array} and "t" (K,), or None without
    it; a line or step cut off mid-write is dropped. (Attached segments follow each other.)"""
    header, rows = _read_table(Path(run_dir) / C.STAMPS_CSV)
    if not rows or header != list(C.STAMP_COLUMNS):
        return None
    table = np.array([[_float(v) for v in r] for r in rows], dtype=float)
    ids = np.unique(table[:, 1].astype(int))
    t, index = np.unique(table[:, 0], return_inverse=True)
    whole = np.flatnonzero(np.bincount(index, minlength=len(t)) == len(ids))
    keep = np.isin(index, whole)
    step = np.searchsorted(t[whole], table[keep, 0])
    col = np.searchsorted(ids, table[keep, 1].astype(int))
    out = {"t": t[whole], "ids": ids}
    for j, name in enumerate(C.STAMP_SERIES):
        grid = np.full((len(whole), len(ids)), np.nan)
        grid[step, col] = table[keep, 2 + j]
        out[name] = grid
    return out


def _float(text):
    try:
        return float(text)
    except ValueError:
        return np.nan


def _read_table(p):
    """A CSV written incrementally: header + rows; rows with the wrong field count are dropped."""
    lines = p.read_text().splitlines() if p.is_file() else []
    if not lines:
        return [], []
    header = lines[0].strip().split(",")
    rows = [r.split(",") for r in lines[1:]]
    return header, [r for r in rows if len(r) == len(header)]


def _from_csv(agents_csv, outer_csv):
    header, rows = _read_table(agents_csv)
    missing = [c for c in C.AGENT_COLUMNS if c not in header and c != "alive"]   # runs of 0.1 lack alive
    if missing:
        raise HetcovError(f"{agents_csv}: missing columns {', '.join(missing)}")
    col = {c: header.index(c) for c in header}
    numeric = [c for c in C.AGENT_COLUMNS if c != "kind" and c in header]
    try:
        table = np.array([[float(r[col[c]]) for c in numeric] for r in rows], float).reshape(-1, len(numeric))
    except ValueError:
        raise HetcovError(f"{agents_csv}: non-numeric values") from None
    num = {c: table[:, i] for i, c in enumerate(numeric)}
    ids = np.unique(num["id"].astype(int))
    t_all, t_index = np.unique(num["t"], return_inverse=True)
    counts = np.bincount(t_index, minlength=len(t_all))
    keep_steps = np.flatnonzero(counts == len(ids))       # drop a last step cut off mid-write
    remap = np.full(len(t_all), -1)
    remap[keep_steps] = np.arange(len(keep_steps))
    k = remap[t_index]
    sel = k >= 0
    a = np.searchsorted(ids, num["id"].astype(int))
    K, n = len(keep_steps), len(ids)

    def grid(*cols):
        out = np.full((K, n, len(cols)), np.nan)
        out[k[sel], a[sel]] = np.column_stack([num[c][sel] for c in cols])
        return out if len(cols) > 1 else out[..., 0]

    kinds = np.array([C.SINGLE_INTEGRATOR] * n, dtype=object)
    kinds[a] = [r[col["kind"]] for r in rows]
    d = {"t": t_all[keep_steps], "positions": grid("x", "y"), "headings": grid("heading"),
         "velocities": grid("vx", "vy"), "setpoints": grid("x_ref", "y_ref"), "masses": grid("mass"),
         "alive": grid("alive") > 0.5 if "alive" in num else np.ones((K, n), bool), "ids": ids, "kinds": kinds.astype(str), "centroids": None}
    oh, orows = _read_table(outer_csv)
    try:
        otab = np.array([[float(v) for v in r] for r in orows], float).reshape(len(orows), len(oh))
    except ValueError:
        raise HetcovError(f"{outer_csv}: non-numeric values") from None
    ocols = {c: otab[:, i] for i, c in enumerate(oh)}
    d["outer_t"] = ocols.pop("t", np.zeros(0))
    d["H"] = ocols.pop("H", np.full(len(d["outer_t"]), np.nan))
    d["H_centroid"] = ocols.pop("H_centroid", np.full(len(d["outer_t"]), np.nan))
    d["extras"] = ocols
    return d
