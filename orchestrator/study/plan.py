"""A study's plan: its axes' values expanded, the grid of points, and every run with its overrides.

Pure: no files. `expand_axis` turns an axis section into its values and labels; `plan_runs`
builds the runs of the grid (every combination of the axes' values, then the repetitions) with
the `--set` overrides of each, in the order they are applied: the study's fixed ones, the axes',
the generators', the repetition's.
"""

import copy
import itertools
import json
import math
import re
from dataclasses import dataclass

import numpy as np
import yaml

from hetcov.scenario.load import apply_override, parse_yaml
from hetcov.scenario.schema import FieldError

from .generators import GENERATORS

LABEL = re.compile(r"[\w+-][\w.+-]*")
MAX_RUNS = 100_000
RANGE_EPS = 1e-9


@dataclass(frozen=True)
class AxisValues:
    """One axis: its values (YAML data), their labels (file-name safe, distinct) and what results.csv
    shows for each (the value when it is a number, string or boolean, else its label)."""
    name: str
    key: str | None
    values: tuple
    labels: tuple
    columns: tuple


@dataclass(frozen=True)
class Run:
    """One run of the study: its directory name, its point (axis name -> column value, and axis
    name -> label), the point's id (labels joined), repetition, seed and overrides (`KEY=VALUE`
    strings, in the order they are applied)."""
    id: str
    point_id: str
    point: tuple            # ((axis name, column value), ...)
    labels: tuple           # ((axis name, label), ...)
    rep: int
    seed: int | None
    overrides: tuple


def _scalar(value):
    return isinstance(value, (bool, int, float, str))


def _number_label(value, short):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return f"{value:.6g}" if short else repr(value)


def _labels(values, where, repeats=False):
    """Labels of listed values: numbers and plain strings stand for themselves, other values are
    numbered (v0, v1, ...). With `repeats` (a random sample) equal values are told apart by their
    index (3_0, 3_4)."""
    def label(i, v, short):
        if isinstance(v, str):
            return v if LABEL.fullmatch(v) else f"v{i}"
        if isinstance(v, (bool, int, float)):
            return _number_label(v, short)
        return f"v{i}"

    labels = [label(i, v, True) for i, v in enumerate(values)]
    if len(set(labels)) < len(labels):
        labels = [label(i, v, False) for i, v in enumerate(values)]
    if repeats and len(set(labels)) < len(labels):
        labels = [f"{x}_{i}" if labels.count(x) > 1 else x for i, x in enumerate(labels)]
    if len(set(labels)) < len(labels):
        twice = next(x for x in labels if labels.count(x) > 1)
        raise FieldError(where, f"two values have the same label {twice!r}; give each value once "
                         "(or use a mapping label: value)")
    return labels


def _range(r, where):
    start, stop = float(r["start"]), float(r["stop"])
    if (r["step"] is None) == (r["num"] is None):
        raise FieldError(where, "give either step or num")
    if stop < start:
        raise FieldError(f"{where}.stop", f"must not be below start ({start:g}), got {stop:g}")
    if r["num"] is not None:
        values = np.linspace(start, stop, r["num"]).tolist()
    else:
        count = math.floor((stop - start) / r["step"] + RANGE_EPS) + 1
        if count > MAX_RUNS:
            raise FieldError(f"{where}.step", f"gives {count} values; a study runs at most {MAX_RUNS}")
        values = [round(start + i * r["step"], 12) for i in range(count)]
    integral = all(isinstance(r[k], int) for k in ("start", "stop") if r[k] is not None) and \
        (r["step"] is None or isinstance(r["step"], int)) and all(float(v).is_integer() for v in values)
    return [int(v) for v in values] if integral else [float(v) for v in values]


def _random(r, where):
    if r["high"] < r["low"]:
        raise FieldError(f"{where}.high", f"must not be below low ({r['low']:g}), got {r['high']:g}")
    rng = np.random.default_rng(r["seed"])
    if r["integer"]:
        lo, hi = math.ceil(r["low"]), math.floor(r["high"])
        if hi < lo:
            raise FieldError(where, f"no integer lies between {r['low']:g} and {r['high']:g}")
        return [int(v) for v in rng.integers(lo, hi, size=r["count"], endpoint=True)]
    return [float(v) for v in rng.uniform(r["low"], r["high"], size=r["count"])]


def expand_axis(axis, where):
    """AxisValues of a checked axis mapping (`where`: its field path, for messages)."""
    given = [k for k in ("values", "range", "random") if axis[k] is not None]
    if len(given) != 1:
        raise FieldError(where, "give exactly one of values, range or random"
                         + (f" (got {', '.join(given)})" if given else ""))
    if axis["values"] is not None and isinstance(axis["values"], dict):
        labels = [str(k) for k in axis["values"]]
        bad = next((x for x in labels if not LABEL.fullmatch(x)), None)
        if bad is not None:
            raise FieldError(f"{where}.values.{bad}", "a label is file-name safe: letters, digits, "
                             "'_', '.', '+', '-'")
        values, columns = list(axis["values"].values()), labels
    else:
        if axis["values"] is not None:
            values = list(axis["values"])
        elif axis["range"] is not None:
            values = _range(axis["range"], f"{where}.range")
        else:
            values = _random(axis["random"], f"{where}.random")
        labels = _labels(values, f"{where}.values", repeats=axis["random"] is not None)
        columns = [v if _scalar(v) else lab for v, lab in zip(values, labels)]
    if not values:
        raise FieldError(f"{where}.values", "is empty; an axis needs at least one value")
    return AxisValues(axis["name"], axis["key"], tuple(values), tuple(labels), tuple(columns))


DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)      # libyaml's when there: 10x faster


def set_text(key, value):
    """The `--set` text of one override: `KEY=VALUE` with the value in YAML flow style."""
    if value is None:
        return f"{key}=null"
    if isinstance(value, (bool, int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            raise FieldError(key, f"the value {value!r} cannot be written as a --set value")
        return f"{key}={json.dumps(value)}"
    text = yaml.dump(value, Dumper=DUMPER, default_flow_style=True, width=1 << 30, sort_keys=False).strip()
    if text.endswith("\n..."):
        text = text[:-4].strip()
    if parse_yaml(text) != value:
        text = json.dumps(value)            # JSON is YAML: e.g. the string "1e3", a number to hetcov's YAML
        if parse_yaml(text) != value:
            raise FieldError(key, f"the value {value!r} cannot be written as a --set value")
    return f"{key}={text}"


def _generated(generator, args, where, data):
    fn = GENERATORS[generator]
    try:
        out = fn.fn(data, **args)
    except ValueError as exc:
        raise FieldError(where, f"{generator}: {exc}") from None
    return [set_text(k, v) for k, v in out.items()]


def _apply(data, texts):
    for text in texts:
        apply_override(data, text)


def uses_seed(generate, repetitions):
    """Whether the runs have a seed: random starts, seed keys, or a generator taking `seed`."""
    return repetitions["random_starts"] or bool(repetitions["seed_keys"]) or \
        any(v == "seed" for _, args in generate for v in args.values())


def plan_runs(base, fixed, axes, generate, repetitions):
    """Every run of the study. `base`: the base scenario's raw data; `fixed`: the fixed overrides
    (`KEY=VALUE`); `axes`: AxisValues; `generate`: [(generator, {arg: axis name, `seed`, `rep` or a
    number})]; `repetitions`: the checked repetitions mapping. Raises FieldError."""
    count = math.prod(len(a.values) for a in axes) * repetitions["count"]
    if count > MAX_RUNS:
        raise FieldError("axes", f"the study has {count} runs; hetcov runs at most {MAX_RUNS} in one "
                         "study")
    seeded = uses_seed(generate, repetitions)
    width = len(str(repetitions["count"] - 1))
    data0 = copy.deepcopy(base)
    _apply(data0, fixed)
    runs = []
    for combo in itertools.product(*(range(len(a.values)) for a in axes)):
        own = [set_text(a.key, a.values[i]) for a, i in zip(axes, combo) if a.key is not None]
        point_data = copy.deepcopy(data0)
        _apply(point_data, own)
        picked = {a.name: a.values[i] for a, i in zip(axes, combo)}
        point_id = ",".join(f"{a.name}={a.labels[i]}" for a, i in zip(axes, combo))
        point = tuple((a.name, a.columns[i]) for a, i in zip(axes, combo))
        labels = tuple((a.name, a.labels[i]) for a, i in zip(axes, combo))
        for rep in range(repetitions["count"]):
            seed = repetitions["seed"] + rep if seeded else None
            named = {**picked, "seed": repetitions["seed"] + rep, "rep": rep}
            data = copy.deepcopy(point_data) if generate or repetitions["random_starts"] else point_data
            extra = []
            for j, (generator, args) in enumerate(generate):
                values = {k: named[v] if isinstance(v, str) else v for k, v in args.items()}
                texts = _generated(generator, values, f"generate.{j}", data)
                _apply(data, texts)
                extra += texts
            if repetitions["random_starts"]:
                extra += _generated("random_starts", {"seed": seed}, "repetitions.random_starts", data)
            extra += [set_text(key, seed) for key in repetitions["seed_keys"]]
            parts = [point_id] if point_id else []
            if repetitions["count"] > 1:
                parts.append(f"rep={rep:0{width}d}")
            run_id = ",".join(parts) or "run"
            runs.append(Run(run_id, point_id or "all", point, labels, rep, seed,
                            tuple(fixed) + tuple(own) + tuple(extra)))
    return runs
