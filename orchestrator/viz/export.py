"""Export a run as CSV (long format, one row per agent and step), as a MATLAB .mat file or as MCAP
(Foxglove's schemas; viz/export_mcap.py)."""

import re
from pathlib import Path

import numpy as np
import scipy.io

from hetcov.contracts import AGENT_COLUMNS, EXPORT_DIR
from hetcov.errors import HetcovError, writing
from hetcov.results.manifest import record

from . import style
from .export_mcap import write_mcap
from .rundata import RunData, load_run

FORMATS = ("csv", "mat", "mcap")
_MATLAB_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,62}$")


def matlab_name(key):
    """A valid MATLAB identifier for `key` (letters, digits, underscore; starts with a letter; <= 63)."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", str(key))
    if not name or not name[0].isalpha():
        name = "v_" + name
    return name[:63]


def mat_variables(run: RunData) -> dict:
    """Every array of the run as MATLAB-readable variables: numeric arrays, char, cell arrays of
    char and one flat `summary` struct (no nested objects MATLAB cannot read)."""
    v = {"name": run.name, "t": run.t, "positions": run.positions, "headings": run.headings,
         "velocities": run.velocities, "setpoints": run.setpoints, "masses": run.masses,
         "alive": run.alive.astype(float),
         "ids": np.asarray(run.ids, float), "kinds": np.array(list(run.kinds), dtype=object),
         "outer_t": run.outer_t, "H": run.H, "H_centroid": run.H_centroid}
    if run.centroids is not None:
        v["centroids"] = run.centroids
    for key, arr in run.extras.items():
        arr = np.asarray(arr)
        if arr.dtype.kind in "biuf":
            v[matlab_name(key)] = arr.astype(float)
    for key, arr in (run.final_estimates or {}).items():
        v[matlab_name("final_" + key)] = np.asarray(arr, float)
    polys = style.polygons_of(run.region)
    v["region_exterior"] = np.asarray(polys[0].exterior.coords)[:-1] if polys else np.zeros((0, 2))
    holes = [np.asarray(r.coords)[:-1] for p in polys for r in p.interiors]
    v["region_holes"] = np.array(holes + [None], dtype=object)[:-1]          # a cell array (maybe empty)
    v["summary"] = _flat_struct(run.summary)
    agents = run.summary.get("agents") or []
    if agents:
        v["agent_final_positions"] = np.array([a.get("final_position", [np.nan, np.nan]) for a in agents], float)
    lost = run.summary.get("agents_lost") or []
    v["agents_lost"] = np.array([[a.get("id", -1), a.get("time", np.nan)] for a in lost], float).reshape(-1, 2)
    scenario_file = run.path / "scenario.yaml"
    v["scenario_yaml"] = scenario_file.read_text() if scenario_file.is_file() else ""
    bad = [k for k in v if not _MATLAB_NAME.match(k)]
    assert not bad, bad
    return v


def _flat_struct(d):
    out = {}
    for key, val in d.items():
        if isinstance(val, bool):
            out[matlab_name(key)] = float(val)
        elif isinstance(val, (int, float)):
            out[matlab_name(key)] = float(val)
        elif isinstance(val, str):
            out[matlab_name(key)] = val
        elif isinstance(val, (list, tuple)) and val and all(isinstance(x, (int, float)) for x in val):
            out[matlab_name(key)] = np.asarray(val, float)
    return out


def export_run(run_dir, fmt, out=None, progress=False) -> list[Path]:
    run = run_dir if isinstance(run_dir, RunData) else load_run(run_dir)
    if fmt not in FORMATS:
        raise HetcovError(f"export: unknown format {fmt!r} (expected {', '.join(FORMATS)})")
    out = Path(out) if out is not None else run.path / EXPORT_DIR / f"{run.name}.{fmt}"
    if fmt == "mat" and out.suffix != ".mat":
        out = out.with_suffix(out.suffix + ".mat")
    with writing(out, "; write the export elsewhere with --out FILE"):
        out.parent.mkdir(parents=True, exist_ok=True)
        if fmt == "mcap":
            written = [write_mcap(run, out, progress)]
        elif fmt == "mat":
            scipy.io.savemat(out, mat_variables(run), oned_as="column", do_compression=True)
            written = [out]
        else:
            written = _write_csv(run, out)
        record(run.path, *written)
    return written


def _write_csv(run, out):
    K, n = run.positions.shape[:2]
    cols = [np.repeat(run.t, n), np.tile(np.asarray(run.ids, float), K),
            run.positions[..., 0].ravel(), run.positions[..., 1].ravel(), run.headings.ravel(),
            run.velocities[..., 0].ravel(), run.velocities[..., 1].ravel(),
            run.setpoints[..., 0].ravel(), run.setpoints[..., 1].ravel(), run.masses.ravel(),
            run.alive.ravel().astype(float)]
    header = list(AGENT_COLUMNS)
    d = run.artifacts.get("excursions", {}).get("outside_distance")
    if d is not None and np.shape(d) == (K, n):
        cols.append(np.asarray(d, float).ravel())
        header.append("outside_distance")
    num = np.column_stack(cols)
    kinds = np.tile(np.asarray(run.kinds).astype(str), K)
    fmt_num = ",".join(["%.10g"] * (num.shape[1] - 2))
    with open(out, "w") as f:
        f.write(",".join(header) + "\n")
        lines = (np.char.mod("%.10g", num[:, 0]).astype(object) + "," + np.char.mod("%d", num[:, 1]).astype(object)
                 + "," + kinds.astype(object) + ","
                 + np.array([fmt_num % tuple(r) for r in num[:, 2:]], dtype=object))
        f.write("\n".join(lines) + "\n")
    outer = out.with_name(out.stem + "_outer.csv")
    ocols = {"t": run.outer_t, "H": run.H, "H_centroid": run.H_centroid}
    for key, arr in run.extras.items():
        arr = np.asarray(arr)
        if arr.ndim == 1 and len(arr) == len(run.outer_t) and arr.dtype.kind in "biuf":
            ocols[key] = arr
    table = np.column_stack([np.asarray(c, float) for c in ocols.values()]) if len(run.outer_t) else \
        np.zeros((0, len(ocols)))
    np.savetxt(outer, table, delimiter=",", header=",".join(ocols), comments="", fmt="%.12g")
    return [out, outer]
