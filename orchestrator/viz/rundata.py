"""Read a run directory (docs/DESIGN.md, "Run directory") into one `RunData` object.

The arrays come from timeseries.npz; an interrupted run without it falls back to agents.csv and
outer.csv (incomplete trailing lines and time steps are dropped). Region, density and cells are
rebuilt from scenario.yaml through the scenario and geometry modules."""

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import yaml

from hetcov.errors import HetcovError


AGENT_COLUMNS = ("t", "id", "kind", "x", "y", "heading", "vx", "vy", "x_ref", "y_ref", "mass")
KIND_ORDER = ("single_integrator", "double_integrator", "unicycle")


@dataclass
class RunData:
    path: Path
    summary: dict
    scenario: dict                     # the resolved scenario.yaml
    events: list
    t: np.ndarray                      # (K,)
    positions: np.ndarray              # (K, n, 2)
    headings: np.ndarray               # (K, n)
    velocities: np.ndarray             # (K, n, 2)
    setpoints: np.ndarray              # (K, n, 2)
    masses: np.ndarray                 # (K, n)
    ids: np.ndarray                    # (n,)
    kinds: np.ndarray                  # (n,) str
    outer_t: np.ndarray                # (Ko,)
    H: np.ndarray                      # (Ko,)
    H_centroid: np.ndarray             # (Ko,)
    centroids: np.ndarray | None       # (Ko, n, 2) or None (csv fallback)
    extras: dict = field(default_factory=dict)   # param_error, a_hat, a_true, outside_distance, ...
    final_estimates: dict | None = None
    artifacts: dict = field(default_factory=dict)  # other *.npz of the outer controller, e.g. excursions
    source: str = "npz"                # "npz" | "csv"

    @property
    def name(self):
        return self.summary.get("name") or self.scenario.get("name") or self.path.name

    @property
    def n(self):
        return len(self.ids)

    @property
    def status(self):
        return self.summary.get("status", "interrupted" if not self.summary else "unknown")

    @property
    def is_adaptive(self):
        return "param_error" in self.extras or "a_hat" in self.extras

    @property
    def is_nonconvex(self):
        return "outside_distance" in self.extras or "excursions" in self.artifacts or bool(self.scenario.get("nonconvex")) \
            or not self._region_obj.is_convex

    @cached_property
    def _scenario_obj(self):
        """The Scenario from orchestrator.scenario, or None where it cannot be rebuilt here."""
        from hetcov.scenario import load_scenario
        try:
            return load_scenario(self.path / "scenario.yaml")
        except (HetcovError, OSError, ValueError, KeyError, TypeError):
            return None

    @cached_property
    def _region_and_density(self):
        sc = self._scenario_obj
        if sc is not None:
            return sc.region, sc.density
        from hetcov.scenario.load import region_and_density
        return region_and_density(self.scenario, self.path / "scenario.yaml")

    @property
    def _region_obj(self):
        return self._region_and_density[0]

    @cached_property
    def region(self):
        """The region as a shapely polygon (holes included)."""
        return self._region_obj.polygon

    @cached_property
    def density(self):
        """phi(q): (k, 2) -> (k,), the true density as the run used it."""
        return self._region_and_density[1]

    def cells(self, points):
        """Voronoi cells of `points` in the region: (E, 4) edges [x0, y0, x1, y1] and (E,) owners.
        Rows with NaN (lost agents) get no cell; owners index the original rows."""
        points = np.asarray(points, float)
        ok = np.isfinite(points).all(axis=1)
        index = np.flatnonzero(ok)
        from hetcov.geometry.cells import voronoi_cells
        c = voronoi_cells(points[ok], self._region_obj)
        edges, owner = np.asarray(c.edges, float).reshape(-1, 4), np.asarray(c.owner, int)
        return edges, index[owner] if len(owner) else owner

    def basis_features(self):
        """(features(q) -> (k, m)) for adaptive runs, or None: from final_estimates.npz, else the density."""
        fe = self.final_estimates or {}
        if "centers" in fe and "sigma" in fe:
            centers = np.asarray(fe["centers"], float).reshape(-1, 2)
            sigma = float(np.asarray(fe["sigma"]).ravel()[0])

            def features(q):
                q = np.asarray(q, float).reshape(-1, 2)
                d2 = ((q[:, None, :] - centers[None]) ** 2).sum(-1)
                return np.exp(-d2 / (2 * sigma**2)) / (2 * np.pi * sigma**2)
            return features
        return getattr(self.density, "features", None)

    def frame_indices(self, count):
        """At most `count` indices into t, evenly spread, first and last included."""
        K = len(self.t)
        if K <= count:
            return np.arange(K)
        return np.unique(np.linspace(0, K - 1, count).round().astype(int))


def load_run(run_dir) -> RunData:
    path = Path(run_dir)
    if not path.is_dir():
        raise HetcovError(f"{path}: not a run directory (no such directory)")
    if not (path / "scenario.yaml").is_file():
        raise HetcovError(f"{path}: not a hetcov run directory (no scenario.yaml)")
    try:
        scenario = yaml.safe_load((path / "scenario.yaml").read_text()) or {}
    except yaml.YAMLError as exc:
        raise HetcovError(f"{path / 'scenario.yaml'}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(scenario, dict):
        raise HetcovError(f"{path / 'scenario.yaml'}: expected a mapping")
    summary = _read_json(path / "summary.json")
    events = _read_events(path / "events.jsonl")
    final_estimates = _read_npz(path / "final_estimates.npz")
    artifacts = {p.stem: a for p in sorted(path.glob("*.npz"))
                 if p.name not in ("timeseries.npz", "final_estimates.npz") and (a := _read_npz(p)) is not None}
    arrays = _read_npz(path / "timeseries.npz")
    if arrays is not None and "positions" in arrays:
        data = _from_npz(arrays)
        source = "npz"
    elif (path / "agents.csv").is_file():
        data = _from_csv(path / "agents.csv", path / "outer.csv")
        source = "csv"
    else:
        raise HetcovError(f"{path}: run directory has no trajectories (neither timeseries.npz nor agents.csv)")
    if len(data["t"]) == 0:
        raise HetcovError(f"{path}: run directory holds no time steps yet")
    return RunData(path=path, summary=summary, scenario=scenario, events=events,
                   final_estimates=final_estimates, artifacts=artifacts, source=source, **data)


def _read_json(p):
    if not p.is_file():
        return {}
    try:
        return json.loads(p.read_text())
    except ValueError:
        raise HetcovError(f"{p}: not valid JSON") from None


def _read_events(p):
    events = []
    if p.is_file():
        for line in p.read_text().splitlines():
            try:
                events.append(json.loads(line))
            except ValueError:
                continue      # a line cut off by an interruption
    return events


def _read_npz(p):
    if not p.is_file():
        return None
    try:
        with np.load(p, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError):
        return None           # truncated by a fault: fall back to the CSV files


_NPZ_MAIN = ("t", "positions", "headings", "velocities", "setpoints", "masses", "ids", "kinds",
             "outer_t", "H", "H_centroid", "centroids")


def _from_npz(z):
    K, n = z["positions"].shape[:2]
    d = {
        "t": np.asarray(z["t"], float),
        "positions": np.asarray(z["positions"], float),
        "headings": np.asarray(z.get("headings", np.zeros((K, n))), float),
        "velocities": np.asarray(z.get("velocities", np.zeros((K, n, 2))), float),
        "setpoints": np.asarray(z.get("setpoints", np.full((K, n, 2), np.nan)), float),
        "masses": np.asarray(z.get("masses", np.full((K, n), np.nan)), float),
        "ids": np.asarray(z.get("ids", np.arange(n))),
        "kinds": np.asarray(z.get("kinds", np.array(["single_integrator"] * n))).astype(str),
        "outer_t": np.asarray(z.get("outer_t", np.zeros(0)), float),
        "H": np.asarray(z.get("H", np.zeros(0)), float),
        "H_centroid": np.asarray(z.get("H_centroid", np.zeros(0)), float),
        "centroids": np.asarray(z["centroids"], float) if "centroids" in z else None,
    }
    d["extras"] = {k: v for k, v in z.items() if k not in _NPZ_MAIN}
    return d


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
    missing = [c for c in AGENT_COLUMNS if c not in header]
    if missing:
        raise HetcovError(f"{agents_csv}: missing columns {', '.join(missing)}")
    col = {c: header.index(c) for c in header}
    numeric = [c for c in AGENT_COLUMNS if c != "kind"]
    try:
        table = np.array([[float(r[col[c]]) for c in numeric] for r in rows], float).reshape(-1, len(numeric))
    except ValueError:
        raise HetcovError(f"{agents_csv}: non-numeric values") from None
    num = {c: table[:, i] for i, c in enumerate(numeric)}
    ids = np.unique(num["id"].astype(int))
    t_all, t_index = np.unique(num["t"], return_inverse=True)
    counts = np.bincount(t_index, minlength=len(t_all))
    complete = counts == len(ids)
    keep_steps = np.flatnonzero(complete)           # drop a last step cut off mid-write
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

    kinds = np.array(["single_integrator"] * n, dtype=object)
    kinds[a] = [r[col["kind"]] for r in rows]
    d = {"t": t_all[keep_steps], "positions": grid("x", "y"), "headings": grid("heading"),
         "velocities": grid("vx", "vy"), "setpoints": grid("x_ref", "y_ref"), "masses": grid("mass"),
         "ids": ids, "kinds": kinds.astype(str), "centroids": None}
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
