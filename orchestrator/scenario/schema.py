"""The scenario field tables: every key, its type, default and allowed values, one table per section.

A table maps key -> Field. `check(data, table, path, err)` validates one mapping against its table and
returns it with every default filled in. Sections owned by other features (adaptive, nonconvex,
transport) are plain tables here too: add a key by adding a row.
"""

import difflib
import math
from dataclasses import dataclass

from hetcov.density.factory import KIND_KEYS

REQUIRED = object()

from hetcov.contracts import CONTROLLERS, GAIN_DEFAULTS, KIND_GAINS, KINDS  # noqa: F401
PRESETS = ("square", "notch", "L-obstacle")


@dataclass(frozen=True)
class Field:
    type: str                    # number | int | bool | str | list | dict | points | point | any
    default: object = None       # REQUIRED, a value, or None (absent stays None)
    choices: tuple = ()
    positive: bool = False       # > 0
    nonneg: bool = False         # >= 0
    nullable: bool = False       # an explicit null is allowed
    table: dict | None = None    # nested table for dicts (or for each item of a list of dicts)
    union: tuple = ()            # alternative types, e.g. ("bool", "dict") for `heuristic: true`
    doc: str = ""


def F(type_, default=None, **kw):
    return Field(type_, default, **kw)


# ---- top level -----------------------------------------------------------------------------------
REGION = {
    "preset": F("str", choices=PRESETS, doc="a named region (SPEC section 6); default square [0,10]^2"),
    "exterior": F("points", doc="polygon vertices [[x, y], ...] (instead of preset)"),
    "holes": F("list", default=[], doc="obstacles: a list of vertex lists inside the exterior"),
}

COMPONENT = {
    "weight": F("number", 1.0, positive=True, doc="mixture weight"),
    "mean": F("point", REQUIRED, doc="[x, y]"),
    "sigma": F("number", positive=True, doc="isotropic standard deviation (or give cov)"),
    "cov": F("list", doc="full covariance [[a, b], [b, c]], symmetric positive definite"),
}

DENSITY = {
    "kind": F("str", "uniform", choices=("uniform", "gaussian_mixture", "basis"), doc="importance density"),
    "normalise": F("bool", True, doc="scale so that the integral over the region is 1"),
    "value": F("number", positive=True, doc="uniform: the constant value (matters only without normalise)"),
    "components": F("list", table=COMPONENT, doc="gaussian_mixture: the components"),
    "centers": F("points", doc="basis: Gaussian basis centres [[x, y], ...]"),
    "sigma": F("number", positive=True, doc="basis: common standard deviation"),
    "weights": F("list", doc="basis: the weights a (one per centre, >= 0)"),
    "constant": F("number", 0.0, nonneg=True, doc="basis: constant added to K(q)^T a"),
}

# the density keys each kind uses (the rest must be absent)
DENSITY_KIND_KEYS = {kind: tuple(sorted(keys - {"kind", "normalise"})) for kind, keys in KIND_KEYS.items()}

RANDOM_PLACEMENT = {
    "seed": F("int", 0, doc="random seed (same seed, same starts)"),
    "min_spacing": F("number", 0.3, nonneg=True, doc="minimum distance between any two agents"),
    "margin": F("number", 0.0, nonneg=True, doc="minimum distance from the region boundary"),
}
PLACEMENT = {"random": F("dict", {}, table=RANDOM_PLACEMENT, doc="uniform rejection sampling in the region")}

AGENT = {
    "kind": F("str", REQUIRED, choices=KINDS, doc="agent kinematics"),
    "count": F("int", positive=True, doc="number of agents (default: number of positions)"),
    "positions": F("points", doc="initial positions [[x, y], ...] inside the region"),
    "placement": F("dict", table=PLACEMENT, doc="instead of positions, e.g. {random: {seed: 1}}; default {random: {}}"),
    "headings": F("list", doc="initial headings in rad, one per agent (default 0)"),
    "velocities": F("points", doc="double_integrator: initial velocities [[vx, vy], ...]"),
    "gains": F("dict", {}, doc="FMU gains of the kind (k; k1, k2; k3, gamma, h, omega_max, v_max), "
                              "default Table 3.1"),
    "controller": F("str", choices=tuple(CONTROLLERS), doc="unicycle inner controller (default polar)"),
    "fmu": F("str", doc="your own FMU (path relative to the scenario file)"),
    "mapping": F("dict", doc="with fmu: its variable names for the contract variables"),
}

TIMING = {
    "comm_step": F("number", 0.05, positive=True, doc="communication step of the master (s)"),
    "outer_period": F("number", 0.05, positive=True, doc="outer-controller period, a multiple of comm_step"),
    "stop_time": F("number", 60.0, positive=True, doc="end of the run (s)"),
    "solver_step": F("number", 0.01, positive=True, doc="FMU internal fixed step; should divide comm_step"),
    "tolerance": F("number", 1e-3, nonneg=True, doc="converged: every agent this close to its centroid (0: run to stop_time)"),
    "rest_tolerance": F("number", 1e-3, positive=True, doc="... and slower than this"),
}

CONTROL = {
    "mass_input": F("str", "cell", choices=("cell", "one"), doc="double integrator mass input: cell mass or 1"),
    "integration": F("str", "exact", choices=("exact", "thesis-grid"), doc="cell integrals: exact or the "
                     "thesis' node grid"),
    "move": F("str", "dynamics", choices=("dynamics", "jump"), doc="agents follow their FMU dynamics or "
              "jump to the setpoint (discrete Lloyd)"),
    "grid_spacing": F("number", 0.1, positive=True, doc="thesis-grid node spacing"),
}

# ---- feature sections (semantics owned by their modules) ----------------------------------------
WEIGHTING = {
    "kind": F("str", "constant", choices=("constant", "exponential"), doc="data weighting w(t)"),
    "until": F("number", nullable=True, nonneg=True, doc="constant: w = 1 up to this time (null: always)"),
    "rate": F("number", 1.0, positive=True, doc="exponential: w = exp(-rate t)"),
}
NOISE = {
    "std": F("number", 0.0, nonneg=True, doc="standard deviation of the density sensor noise"),
    "seed": F("int", 0, doc="noise seed"),
}
ADAPTIVE = {
    "enabled": F("bool", True, doc="estimate the basis weights online (Chapter 4)"),
    "gamma_a": F("number", 20.0, positive=True, doc="adaptation gain"),
    "Gamma": F("number", 1e-2, positive=True, doc="adaptation gain matrix Gamma = this * I"),
    "a_min": F("number", 0.1, nonneg=True, doc="lower bound of every estimated weight"),
    "a_hat0": F("any", doc="initial estimate: a number or a list (default a_min)"),
    "weighting": F("dict", {}, table=WEIGHTING, doc="integrable data weighting"),
    "zeta": F("number", 0.0, nonneg=True, doc="consensus gain over Voronoi neighbours (0: off)"),
    "noise": F("dict", {}, table=NOISE, doc="sensor noise"),
}

HEURISTIC = {
    "d": F("number", 2.0, nonneg=True, doc="weight of the boundary-distance term (Table 5.1)"),
    "c": F("number", 0.5, nonneg=True, doc="its decay rate"),
    "clock": F("str", "seconds", choices=("seconds", "iterations"), doc="t in exp(-c t): seconds or "
               "outer iterations"),
}
NONCONVEX = {
    "heuristic": F("dict", nullable=True, table=HEURISTIC, union=("bool",),
                   doc="phi + d exp(-c t) D(q) for the centroids; true for Table 5.1"),
    "partition": F("str", "euclidean", choices=("euclidean", "geodesic"), doc="cell metric"),
    "resolution": F("number", 0.1, positive=True, doc="geodesic distance grid spacing"),
}

TRANSPORT = {
    "kind": F("str", "inprocess", choices=("inprocess", "zenoh"), doc="how setpoints and poses travel"),
    "connect": F("any", nullable=True, doc="zenoh endpoint(s) to connect to, e.g. tcp/10.0.0.1:7447"),
    "listen": F("any", nullable=True, doc="zenoh endpoint(s) to listen on"),
    "config": F("str", nullable=True, doc="zenoh JSON5 config file (user/password, TLS)"),
    "on_agent_loss": F("str", "continue", choices=("continue", "stop"), doc="what a lost agent does to the run"),
    "timeout": F("number", 0.8, positive=True, doc="seconds an agent may stay silent before it is lost"),
    "spawn": F("bool", True, doc="start one agent process per agent on this machine (false: wait for "
               "agents started with `hetcov agent`)"),
    "start_timeout": F("number", nullable=True, positive=True, doc="seconds to wait for every agent "
                       "to report at the start (default: generous when spawning, none otherwise)"),
    "key_prefix": F("str", "hetcov", doc="zenoh key prefix; the run's keys are <prefix>/<run id>/..."),
}

OUTPUT = {"dir": F("str", doc="run directory (default runs/<name>)")}

TOP = {
    "name": F("str", doc="run name (default: the file name without .yaml)"),
    "region": F("dict", {}, table=REGION, doc="the region Q"),
    "density": F("dict", {}, table=DENSITY, doc="the importance density phi"),
    "agents": F("list", REQUIRED, table=AGENT, doc="agent groups, in id order"),
    "timing": F("dict", {}, table=TIMING, doc="time steps and stopping"),
    "control": F("dict", {}, table=CONTROL, doc="outer-loop options"),
    "adaptive": F("dict", None, nullable=True, table=ADAPTIVE, doc="Chapter 4 adaptive coverage (null: off)"),
    "nonconvex": F("dict", None, nullable=True, table=NONCONVEX, doc="Chapter 5 options (null: off)"),
    "transport": F("dict", {}, table=TRANSPORT, doc="in-process or distributed over zenoh"),
    "output": F("dict", {}, table=OUTPUT, doc="where the run is written"),
}


def _show(value):
    if value is REQUIRED:
        return "required"
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value).lower()
    return "{}" if value == {} else "[]" if value == [] else str(value)


PAGE_HEAD = """# Scenario file reference

Every key of a scenario YAML file, its type, default and meaning. Generated from the field tables in
`orchestrator/scenario/schema.py` by `reference_page()`; `tests/test_scenario_load.py` checks that this
page is current. `N` is a list index; `--set` uses the same paths, e.g. `--set agents.0.count=3`.

Rules the table cannot show: `timing.outer_period` is a whole multiple of `timing.comm_step`;
`timing.solver_step` should divide `timing.comm_step` (a warning otherwise); a group gives `positions`
(count = their number) or `placement`, and every start lies inside the region (the boundary counts)
with no two starts equal; `gains` accepts only the gains of the group's kind unless `fmu` is given;
`adaptive` needs `density.kind: basis`; `nonconvex.heuristic: true` means `{d: 2, c: 0.5, clock:
seconds}`; an explicit `null` for an optional key means "not given". Numbers may be written `1e-3`.

"""


def reference_page():
    return PAGE_HEAD + "\n".join(reference()) + "\n"


def reference(table=None, path=""):
    """Markdown rows `| key | type | default | meaning |` for every field, nested tables included."""
    rows = [] if path else ["| key | type | default | allowed values: meaning |", "|---|---|---|---|"]
    for key, f in (table or TOP).items():
        where = join(path, key)
        allowed = " \\| ".join(map(str, f.choices))
        text = f"{allowed}: {f.doc}" if allowed else f.doc
        rows.append(f"| `{where}` | {' or '.join((f.type,) + f.union)} | {_show(f.default)} | {text} |")
        if f.table is not None:
            rows.extend(reference(f.table, f"{where}.N" if f.type == "list" else where))
    return rows


# ---- the checker ---------------------------------------------------------------------------------
_TYPE_NAMES = {"number": "a number", "int": "an integer", "bool": "true or false", "str": "a string",
               "list": "a list", "dict": "a mapping", "points": "a list of [x, y] points",
               "point": "a point [x, y]"}


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def is_point(v):
    return isinstance(v, (list, tuple)) and len(v) == 2 and all(is_number(c) for c in v)


def _is(type_, v):
    if type_ == "any":
        return True
    if type_ == "number":
        return is_number(v)
    if type_ == "int":
        return isinstance(v, int) and not isinstance(v, bool)
    if type_ == "bool":
        return isinstance(v, bool)
    if type_ == "str":
        return isinstance(v, str)
    if type_ == "list":
        return isinstance(v, list)
    if type_ == "dict":
        return isinstance(v, dict)
    if type_ == "point":
        return is_point(v)
    if type_ == "points":
        return isinstance(v, list) and all(is_point(p) for p in v)
    raise ValueError(type_)


def describe(v):
    text = repr(v)
    return (text if len(text) <= 40 else text[:37] + "...") + f" ({type(v).__name__})"


def join(path, key):
    return f"{path}.{key}" if path else str(key)


def suggest(key, known):
    close = difflib.get_close_matches(str(key), list(known), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def check_value(value, field, path, err):
    if value is None:
        if field.nullable or field.default is None:     # null = absent for optional keys
            return None
        err(path, f"expected {_TYPE_NAMES.get(field.type, field.type)}, got null")
    if not any(_is(t, value) for t in (field.type,) + field.union):
        if field.type == "points" and isinstance(value, list):
            bad = next(i for i, p in enumerate(value) if not is_point(p))
            err(join(path, bad), f"expected a point [x, y], got {describe(value[bad])}")
        wanted = " or ".join(_TYPE_NAMES.get(t, t) for t in (field.type,) + field.union)
        err(path, f"expected {wanted}, got {describe(value)}")
    if field.choices and value not in field.choices:
        err(path, f"expected one of {', '.join(map(str, field.choices))}, got {value!r}"
            + suggest(value, field.choices))
    if field.positive and value <= 0:
        err(path, f"must be positive, got {value}")
    if field.nonneg and value < 0:
        err(path, f"must be non-negative, got {value}")
    if field.table is not None:
        if isinstance(value, dict):
            return check(value, field.table, path, err)
        if field.type == "list":
            out = []
            for i, item in enumerate(value):
                if not isinstance(item, dict):
                    err(join(path, i), f"expected a mapping, got {describe(item)}")
                out.append(check(item, field.table, join(path, i), err))
            return out
    return value


def check(data, table, path, err):
    """Validate `data` against `table`; returns a new dict with defaults filled in."""
    if not isinstance(data, dict):
        err(path or "(top level)", f"expected a mapping, got {describe(data)}")
    for key in data:
        if key not in table:
            err(join(path, key), f"unknown key{suggest(key, table)}"
                + ("" if suggest(key, table) else f" (known: {', '.join(table)})"))
    out = {}
    for key, field in table.items():
        where = join(path, key)
        if key in data:
            out[key] = check_value(data[key], field, where, err)
        elif field.default is REQUIRED:
            err(where, "is required")
        elif isinstance(field.default, dict) and field.table is not None:
            out[key] = check(dict(field.default), field.table, where, err)
        elif isinstance(field.default, (dict, list)):
            out[key] = type(field.default)(field.default)
        else:
            out[key] = field.default
    return out

