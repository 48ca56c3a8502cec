"""STUDY.yaml -> Study: read, check against the schema, the rules between keys, the plan of runs,
and every run loaded as a scenario (so that a bad run stops the study before anything runs).

Every bad input raises ScenarioError(study file, field, message): one line, exit 2.
"""

from dataclasses import dataclass
from pathlib import Path

import yaml

from hetcov import contracts as C
from hetcov.errors import HetcovError, ScenarioError
from hetcov.scenario import load_scenario
from hetcov.scenario.load import YamlError, default_name, parse_yaml, read_yaml, user_path
from hetcov.scenario.schema import FieldError, check, describe, suggest

from . import schema
from .fields import KNOWN
from .generators import GENERATORS
from .plan import DUMPER, expand_axis, plan_runs, set_text

RESERVED = ("run", "point", "rep", "seed", "status", "reason") + KNOWN


@dataclass(frozen=True, eq=False)
class PlannedRun:
    """A run of the plan with its scenario resolved on this machine: `resolved` is the scenario as
    the run directory's scenario.yaml will hold it (every path absolute)."""
    run: object              # plan.Run
    dir: Path
    resolved: dict
    text: str                # `resolved` as YAML, what a worker loads
    warnings: tuple
    agents: tuple            # AgentSpec, for the pre-run FMU check


@dataclass(frozen=True, eq=False)
class Study:
    name: str
    file: Path
    spec: schema.StudyFile
    data: dict               # the checked study, every default filled, scenario absolute
    scenario: Path           # the base scenario, absolute
    axes: tuple              # plan.AxisValues
    runs: tuple              # PlannedRun
    out: Path                # the study directory, absolute

    @property
    def seeded(self):
        return any(p.run.seed is not None for p in self.runs)

    @property
    def point_columns(self):
        return [a.name for a in self.axes]

    def run_columns(self):
        return self.point_columns + ["rep"] + (["seed"] if self.seeded else [])


def read_study(path):
    path = Path(path)
    if not path.exists():
        raise ScenarioError(path, None, "no such file")
    if path.is_dir():
        raise ScenarioError(path, None, "is a directory, expected a study YAML file")
    try:
        data = parse_yaml(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(path, None, f"cannot read: {exc}") from None
    except YamlError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(path, where, f"YAML syntax error: {problem}") from None
    if data is None:
        raise ScenarioError(path, None, "is empty; expected a mapping with at least 'scenario' and 'axes'")
    if not isinstance(data, dict):
        raise ScenarioError(path, None, f"expected a mapping at the top level, got {describe(data)}")
    return data


def _check_names(axes, fields):
    seen = {}
    for i, axis in enumerate(axes):
        name = axis["name"] or axis["key"]
        if name is None:
            raise FieldError(f"axes.{i}.name", "is required when the axis has no key")
        if axis["name"] is None and not all(c.isalnum() or c in "_.+-" for c in name):
            raise FieldError(f"axes.{i}.name", f"the key {name!r} is not a column name; give a name")
        if name in RESERVED:
            raise FieldError(f"axes.{i}.name", f"{name!r} is a column hetcov writes itself; choose "
                             "another name")
        if name in seen:
            raise FieldError(f"axes.{i}.name", f"{name!r} is the name of axes.{seen[name]} too")
        seen[name] = i
        axis["name"] = name
    for i, field in enumerate(fields):
        if not isinstance(field, str) or field not in KNOWN or field in ("status", "reason"):
            raise FieldError(f"fields.{i}", f"not a summary field: {field!r}{suggest(field, KNOWN)} "
                             "(docs/studies.md, Fields)")
    return seen


def _check_generate(generate, axes):
    out, used = [], set()
    for j, g in enumerate(generate):
        gen = GENERATORS[g["generator"]]
        args = dict(g["args"])
        for name, value in args.items():
            where = f"generate.{j}.args.{name}"
            if name not in gen.required + gen.optional:
                raise FieldError(where, f"{g['generator']} has no parameter {name!r}; its parameters: "
                                 f"{', '.join(gen.required + gen.optional)}")
            if isinstance(value, str):
                if value not in axes and value not in ("seed", "rep"):
                    raise FieldError(where, f"no axis named {value!r}{suggest(value, list(axes) + ['seed'])}"
                                     " (or `seed`, `rep`: the repetition's)")
                used.add(value)
            elif not (isinstance(value, (int, float)) and not isinstance(value, bool)):
                raise FieldError(where, f"expected an axis name or a number, got {describe(value)}")
        missing = [p for p in gen.required if p not in args]
        if missing:
            raise FieldError(f"generate.{j}.args", f"{g['generator']} needs {', '.join(missing)}")
        out.append((g["generator"], args))
    return out, used


def _check_figures(figures, axes, fields):
    for i, f in enumerate(figures):
        if f["field"] not in fields:
            raise FieldError(f"figures.{i}.field", f"{f['field']!r} is not one of fields "
                             f"({', '.join(fields)})")
        for key in ("x", "y", "color", "panels"):
            if f[key] is not None and f[key] not in axes:
                raise FieldError(f"figures.{i}.{key}", f"no axis named {f[key]!r}"
                                 f"{suggest(f[key], axes)} (axes: {', '.join(axes)})")
        if (f["kind"] == "heatmap") != (f["y"] is not None):
            raise FieldError(f"figures.{i}.y", "a heatmap needs y (and only a heatmap has one)")
        named = [f[k] for k in ("x", "y", "color", "panels") if f[k] is not None]
        if len(set(named)) < len(named):
            raise FieldError(f"figures.{i}", "x, y, color and panels are different axes")


def _fixed(data, extra):
    """The fixed overrides: the study's `set`, then the command line's `--set`."""
    texts = []
    for key, value in data["set"].items():
        try:
            texts.append(set_text(str(key), value))
        except FieldError as exc:
            raise FieldError(f"set.{key}", exc.message) from None
    for text in extra:
        if "=" not in text:
            raise HetcovError(f"--set {text}: expected KEY.PATH=VALUE, e.g. timing.stop_time=20")
    return texts + list(extra)


def resolve_plan(data):
    """The checked study data -> (axes, generate, runs of the plan). Raises FieldError."""
    axes = [expand_axis(a, f"axes.{i}") for i, a in enumerate(data["axes"])]
    names = {a.name: i for i, a in enumerate(axes)}
    generate, used = _check_generate(data["generate"], names)
    for i, a in enumerate(axes):
        if a.key is None and a.name not in used:
            raise FieldError(f"axes.{i}", f"axis {a.name!r} has no key and no generator uses it")
    for j, key in enumerate(data["repetitions"]["seed_keys"]):
        if not isinstance(key, str) or not key:
            raise FieldError(f"repetitions.seed_keys.{j}", f"expected a --set path, got {describe(key)}")
    _check_figures(data["figures"], names, data["fields"])
    return axes, generate


def load_study(path, out=None, overrides=()):
    """Read and check a study file, plan its runs and load every run as a scenario. `out`: the study
    directory (default studies/<name>); `overrides`: further fixed `--set` overrides. Raises
    ScenarioError (one line) on any bad input."""
    path = Path(path)
    raw = read_study(path)
    try:
        data = check(raw, schema.StudyFile)
        data["name"] = data["name"] or default_name(path)
        _check_names(data["axes"], data["fields"])
        axes, generate = resolve_plan(data)
        scenario = user_path(data["scenario"])
        data["scenario"] = str(scenario)
        fixed = _fixed(data, overrides)
    except FieldError as exc:
        raise ScenarioError(path, exc.field, exc.message) from None
    if not scenario.is_file():
        raise ScenarioError(path, "scenario", f"no such file: {scenario}"
                            + ("" if Path(raw["scenario"]).expanduser().is_absolute()
                               else " (paths are relative to the current directory)"))
    try:
        text = scenario.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(path, "scenario", f"cannot read {scenario}: {exc}") from None
    shown = Path(raw["scenario"])           # messages name the file as the user wrote it
    base = read_yaml(shown, text)
    try:
        runs = plan_runs(base, fixed, axes, generate, data["repetitions"])
    except FieldError as exc:
        raise ScenarioError(path, exc.field, exc.message) from None
    out = user_path(out if out is not None else f"studies/{data['name']}")
    planned = []
    for run in runs:
        run_dir = out / C.STUDY_RUNS_DIR / run.id
        try:
            sc = load_scenario(shown, run.overrides, output_dir=run_dir, text=text)
        except ScenarioError as exc:
            raise ScenarioError(path, f"run {run.id}", str(exc)) from None
        resolved = sc.resolved
        planned.append(PlannedRun(run, run_dir, resolved, yaml.dump(resolved, Dumper=DUMPER, sort_keys=False),
                                  tuple(sc.warnings), tuple(sc.agents)))
    spec = schema.StudyFile.build(data)
    return Study(data["name"], path, spec, data, scenario, tuple(axes), tuple(planned), out)


def study_yaml(study):
    """The study as its study directory's study.yaml holds it (it loads again as a study)."""
    return yaml.safe_dump(study.data, sort_keys=False)
