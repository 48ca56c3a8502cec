"""The scenario field tables: every key, its type, default and allowed values, one table per section.

A table maps key -> Field. `check(data, table, path, err)` validates one mapping against its table and
returns it with every default filled in. Sections owned by other features (adaptive, nonconvex,
transport) are plain tables here too: add a key by adding a row.
"""

import difflib
import math
from dataclasses import dataclass

REQUIRED = object()

# Thesis Table 3.1 and the FMU contract (SPEC section 3).
GAIN_DEFAULTS = {"k": 6.0, "k1": 3.0, "k2": 2.0, "k3": 1.0, "gamma": 3.0, "h": 1.0,
                 "omega_max": math.pi, "v_max": 0.0}
KIND_GAINS = {
    "single_integrator": ("k",),
    "double_integrator": ("k1", "k2"),
    "unicycle": ("k3", "gamma", "h", "omega_max", "v_max"),
}
KINDS = tuple(KIND_GAINS)
CONTROLLERS = {"polar": 0, "projection": 1}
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


def F(type_, default=None, **kw):
    return Field(type_, default, **kw)


# ---- top level -----------------------------------------------------------------------------------
REGION = {
    "preset": F("str", choices=PRESETS),
    "exterior": F("points"),
    "holes": F("list", default=[]),
}

COMPONENT = {
    "weight": F("number", 1.0, nonneg=True),
    "mean": F("point", REQUIRED),
    "sigma": F("number", positive=True),
    "cov": F("list"),
}

DENSITY = {
    "kind": F("str", "uniform", choices=("uniform", "gaussian_mixture", "basis")),
    "normalise": F("bool", True),
    "components": F("list", table=COMPONENT),        # gaussian_mixture
    "centers": F("points"),                          # basis
    "sigma": F("number", positive=True),             # basis
    "weights": F("list"),                            # basis: the true a
    "constant": F("number", 0.0, nonneg=True),       # basis
}

RANDOM_PLACEMENT = {
    "seed": F("int", 0),
    "min_spacing": F("number", 0.3, nonneg=True),    # between any two agents
    "margin": F("number", 0.0, nonneg=True),         # from the region boundary
}
PLACEMENT = {"random": F("dict", {}, table=RANDOM_PLACEMENT)}

AGENT = {
    "kind": F("str", REQUIRED, choices=KINDS),
    "count": F("int", positive=True),
    "positions": F("points"),
    "placement": F("dict", table=PLACEMENT),
    "headings": F("list"),
    "velocities": F("points"),
    "gains": F("dict", {}),
    "controller": F("str", choices=tuple(CONTROLLERS)),
    "fmu": F("str"),
    "mapping": F("dict"),
}

TIMING = {
    "comm_step": F("number", 0.05, positive=True),
    "outer_period": F("number", 0.05, positive=True),
    "stop_time": F("number", 60.0, positive=True),
    "solver_step": F("number", 0.01, positive=True),
    "tolerance": F("number", 1e-3, positive=True),
    "rest_tolerance": F("number", 1e-3, positive=True),
}

CONTROL = {
    "mass_input": F("str", "cell", choices=("cell", "one")),
    "integration": F("str", "exact", choices=("exact", "thesis-grid")),
    "move": F("str", "dynamics", choices=("dynamics", "jump")),
    "grid_spacing": F("number", 0.1, positive=True),   # thesis-grid node spacing
}

# ---- feature sections (semantics owned by their modules) ----------------------------------------
WEIGHTING = {
    "kind": F("str", "constant", choices=("constant", "exponential")),
    "until": F("number", nullable=True, nonneg=True),   # constant: w = 1 up to this time (null: always)
    "rate": F("number", 1.0, positive=True),            # exponential: w = exp(-rate t)
}
NOISE = {
    "std": F("number", 0.0, nonneg=True),
    "seed": F("int", 0),
}
ADAPTIVE = {
    "enabled": F("bool", True),
    "gamma_a": F("number", 20.0, positive=True),
    "Gamma": F("number", 1e-2, positive=True),
    "a_min": F("number", 0.1, nonneg=True),
    "a_hat0": F("any"),                                 # initial estimate: a number or a list (default a_min)
    "weighting": F("dict", {}, table=WEIGHTING),
    "zeta": F("number", 0.0, nonneg=True),              # consensus gain over Voronoi neighbours
    "noise": F("dict", {}, table=NOISE),
}

HEURISTIC = {
    "d": F("number", 2.0, nonneg=True),
    "c": F("number", 0.5, nonneg=True),
    "clock": F("str", "seconds", choices=("seconds", "iterations")),
}
NONCONVEX = {
    "heuristic": F("dict", nullable=True, table=HEURISTIC, union=("bool",)),
    "partition": F("str", "euclidean", choices=("euclidean", "geodesic")),
    "resolution": F("number", 0.1, positive=True),
}

TRANSPORT = {
    "kind": F("str", "inprocess", choices=("inprocess", "zenoh")),
    "connect": F("any", nullable=True),                 # endpoint string or list of them
    "listen": F("any", nullable=True),
    "config": F("str", nullable=True),                  # zenoh JSON5 config file (auth, TLS)
    "on_agent_loss": F("str", "continue", choices=("continue", "stop")),
    "timeout": F("number", 10.0, positive=True),        # seconds to wait for an agent's reply
}

OUTPUT = {"dir": F("str")}

TOP = {
    "name": F("str"),
    "region": F("dict", {}, table=REGION),
    "density": F("dict", {}, table=DENSITY),
    "agents": F("list", REQUIRED, table=AGENT),
    "timing": F("dict", {}, table=TIMING),
    "control": F("dict", {}, table=CONTROL),
    "adaptive": F("dict", None, nullable=True, table=ADAPTIVE),
    "nonconvex": F("dict", None, nullable=True, table=NONCONVEX),
    "transport": F("dict", {}, table=TRANSPORT),
    "output": F("dict", {}, table=OUTPUT),
}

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
