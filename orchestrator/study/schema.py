"""The study file's sections: every key, its type, default and allowed values, in one place.

Written with the scenario schema's machinery (hetcov.scenario.schema: `setting`, `Section`,
`check`), so a study file is checked the same way as a scenario file and docs/studies.md is printed
from these classes by `reference_page()`. Rules between keys are in study/load.py.
"""

from hetcov.scenario.schema import REQUIRED, Section, reference, section, setting

from .fields import DERIVED, SUMMARY_FIELDS
from .generators import GENERATORS

PLOT_KINDS = ("box", "violin")
FIGURE_KINDS = ("box", "violin", "lines", "heatmap")
DEFAULT_FIELDS = ["cost_centroid_final", "time_to_converge"]


@section
class Range(Section):
    start: float = setting("number", REQUIRED, doc="first value")
    stop: float = setting("number", REQUIRED, doc="last value (included when the steps reach it)")
    step: float | None = setting("number", positive=True, doc="spacing (or give num)")
    num: int | None = setting("int", positive=True, doc="number of values from start to stop, both "
                              "included (instead of step)")


@section
class Random(Section):
    count: int = setting("int", REQUIRED, positive=True, doc="number of values drawn")
    seed: int = setting("int", 0, doc="random seed (same seed, same values)")
    low: float = setting("number", REQUIRED, doc="lowest value")
    high: float = setting("number", REQUIRED, doc="highest value")
    integer: bool = setting("bool", False, doc="draw integers from low to high (both included) "
                            "instead of uniform numbers")


@section
class Axis(Section):
    name: str | None = setting("str", format="name", doc="the column in results.csv (default: the key)")
    key: str | None = setting("str", doc="the scenario field the values go to, a `--set` path (e.g. "
                              "agents.2.controller, nonconvex); without it the values only feed "
                              "`generate`")
    values: object = setting("list", union=("dict",), doc="the values: a list, or a mapping label: "
                             "value (labels name the values in results and run directories)")
    range: Range | None = setting("dict", section=Range, doc="evenly spaced numbers (instead of values)")
    random: Random | None = setting("dict", section=Random, doc="a seeded random sample (instead of "
                                    "values)")


@section
class Generate(Section):
    generator: str = setting("str", REQUIRED, choices=tuple(GENERATORS), doc="a named generator of "
                             "scenario fields (docs/studies.md, Generators)")
    args: dict = setting("dict", {}, doc="its parameters: an axis name (the point's value), `seed` or "
                         "`rep` (the repetition's), or a number")


@section
class Repetitions(Section):
    count: int = setting("int", 1, positive=True, doc="runs per point")
    seed: int = setting("int", 0, doc="repetition r has the seed `seed + r` (column `seed`)")
    random_starts: bool = setting("bool", False, doc="each repetition places every agent group at "
                                  "random with its seed (the `random_starts` generator)")
    seed_keys: tuple = setting("list", [], doc="further scenario fields (`--set` paths) that take the "
                               "repetition's seed, e.g. adaptive.noise.seed")


@section
class Figure(Section):
    kind: str = setting("str", REQUIRED, choices=FIGURE_KINDS, doc="box / violin: the field's runs "
                        "grouped by x; lines: median and quartiles against x; heatmap: the median "
                        "over x and y")
    field: str = setting("str", REQUIRED, doc="a field of `fields`")
    x: str = setting("str", REQUIRED, doc="an axis name")
    y: str | None = setting("str", doc="heatmap: the second axis")
    color: str | None = setting("str", doc="box, violin, lines: an axis drawn in colours")
    panels: str | None = setting("str", doc="an axis drawn as one panel per value")
    title: str | None = setting("str", doc="the figure's title (default: the field against the axes)")


@section
class StudyFile(Section):
    name: str | None = setting("str", format="name", doc="study name, file-name safe (default: the "
                               "file name without .yaml)")
    scenario: str = setting("str", REQUIRED, doc="the base scenario file (a path: see Paths above)")
    set: dict = setting("dict", {}, doc="fixed overrides for every run: a mapping of `--set` paths to "
                        "values")
    axes: tuple = setting("list", [], section=Axis, doc="the axes; the points are every combination "
                          "of their values (a grid); none: one point, its repetitions")
    generate: tuple = setting("list", [], section=Generate, doc="scenario fields computed from the "
                              "axes' values by named generators")
    repetitions: Repetitions = setting("dict", {}, section=Repetitions, doc="runs per point and "
                                       "their seeds")
    fields: tuple = setting("list", DEFAULT_FIELDS, doc="the summary fields with statistics and "
                            "figures (docs/studies.md, Fields)")
    plot: str = setting("str", "box", choices=PLOT_KINDS, doc="the figure per axis: box or violin plots")
    bands: str = setting("str", "H_centroid", doc="the outer.csv column of the cost-against-time "
                         "bands (median and quartiles per point)")
    figures: tuple = setting("list", [], section=Figure, doc="further figures")


# ---- the reference page ----------------------------------------------------------------------
PAGE_HEAD = """# Study file reference

`hetcov study STUDY.yaml` runs a base scenario many times: over the values of one or more axes
(every combination: a grid) and over repetitions (e.g. random starts), each run an ordinary run
directory, then writes a table of every run, statistics per point, figures and an HTML report.
This page lists every key of a study file; it is generated from the section classes in
`orchestrator/study/schema.py` (the package `hetcov.study.schema`) by `reference_page()`, and
`tests/test_study_load.py` checks that it is current. README.md, section "Studies", shows the
command, the output and running on a Dask cluster.

Rules the table cannot show: an axis gives exactly one of `values`, `range` or `random`, and a
`key` or is used by `generate` (or both); axis names are distinct and not one of the columns
hetcov writes (`run`, `rep`, `seed`, `status`, `reason` and the summary fields); the labels of an
axis' values are distinct; `figures.N.field` is one of `fields`, and its `x`, `y`, `color` and
`panels` are axis names. Every run must be a valid scenario: the study is checked completely
before anything runs, and a bad run stops it with one line naming the study file, the run and the
scenario field.

Paths: `scenario` is relative to the current directory where you start hetcov, like every path
(docs/scenario.md, Paths); it is recorded absolute in the study directory's `study.yaml`.

"""

GENERATORS_HEAD = """
## Generators

A generator computes scenario fields from the values of the axes it names in `args` (`seed` and
`rep` are the repetition's seed and index; numbers are passed as they are), e.g. a family of
regions from two axes `depth` and `width`, and clustered random starts that change with every
repetition:

```yaml
axes:
  - {name: depth, values: [2.5, 5, 7.5]}
  - {name: width, values: [2, 3.33, 5]}
repetitions: {count: 10, seed: 1}
generate:
  - {generator: notch, args: {depth: depth, width: width}}
  - {generator: cluster_starts, args: {seed: seed, x: 0, y: 0, size: 1.5}}
```

The overrides of a run are applied in this order: the study's `set` (and `--set`), the axes' own
keys, the generators (in order, each seeing the scenario as the ones before left it), then
`repetitions.random_starts` and `repetitions.seed_keys`. `plan.csv` in the study directory lists
every run's overrides and the `hetcov run` command that makes the same run directory by hand.

| generator | parameters | sets |
|---|---|---|
"""

FIELDS_HEAD = """
## Fields

`fields` names what is summarised in `stats.csv`, the figures and the report (results.csv holds
every scalar field of every run's summary.json anyway). The fields of summary.json (README.md,
"The run directory"), and derived ones:

"""


DIRECTORY = """
## The study directory

`hetcov study STUDY.yaml --out DIR` (default `studies/<name>`) writes:

| file | content |
|---|---|
| `study.yaml` | the study, every default filled in, `scenario` absolute (it loads again as a study) |
| `plan.csv` | one row per run: `run`, the axes' values, `rep` (and `seed`), its `--set` overrides and the `hetcov run` command that makes the same run directory |
| `runs/<run>/` | every run, an ordinary run directory (README.md, "The run directory"): `hetcov plot`, `report`, `compare`, ... work on it; `<run>` is `axis=label,...,rep=NN` |
| `results.csv` | one row per run: `run`, the axes, `rep`, `seed`, `status`, `reason`, then the `fields`, then every other scalar summary field and the derived ones; floats written exactly, no wall-clock figures, so the same study gives the same file on any executor (same software) |
| `results.parquet` | the same table, when pyarrow is installed (`pip install 'hetcov[parquet]'`) |
| `stats.csv` | one row per point and field: the axes, `field`, `runs` (finished runs), `failed`, `count` (runs with a value), `mean`, `std`, `ci95_low`, `ci95_high` (Student's t), `min`, `q1`, `median`, `q3`, `max` |
| `figures/` | `by_<axis>.png` (box or violin plots of every field per value of the axis), `bands_<column>.png` (median and quartiles of the outer.csv column `bands`, default H_centroid, against time per point), `figure<N>_<kind>_<field>.png` (the study's `figures`) |
| `report.html` | one self-contained page: axes, statistics, figures, failed runs with their reasons, every run linked |
| `runs.jsonl`, `sessions.jsonl` | one line per finished run (status, reason, wall time, worker) and per session (executor, runs run, wall time) |
| `hetcov-files.txt` | the study's own files (above, but runs/): what hetcov may replace in a later session |

A run is done when its run directory has a final status (completed, converged, fault) and the
scenario the study would run now: a later session skips it. A run that was interrupted or killed
is run again (its run directory replaced); one made from another scenario (the study file or its
base scenario changed) stops the study unless `--force`; one ended by a fault runs again only with
`--retry`. Statistics and figures use the finished runs (completed, converged) only.
"""


def reference_page():
    rows = [f"| `{name}` | {g.params} | {g.doc} |" for name, g in GENERATORS.items()]
    fields = [f"- `{name}`: {doc}" for name, doc in DERIVED.items()]
    known = ", ".join(f"`{f}`" for f in SUMMARY_FIELDS)
    return (PAGE_HEAD + "\n".join(reference(StudyFile)) + "\n" + GENERATORS_HEAD + "\n".join(rows)
            + "\n" + FIELDS_HEAD + "\n".join(fields) + f"\n\nSummary fields: {known}.\n" + DIRECTORY)
