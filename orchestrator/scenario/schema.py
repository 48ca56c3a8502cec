"""The scenario file's sections: every key, its type, default and allowed values, in one place.

Each section is a frozen dataclass whose fields carry their schema (`setting(...)`): the checker
(`check`) validates a YAML mapping against it and fills every default, `Section.build` turns the
checked mapping into the frozen, typed section, and `reference_page()` prints docs/scenario.md from
the same classes. Consumers take the built sections as they are: they neither re-default nor
re-check. Rules that involve several keys are in load.py.
"""

import dataclasses
import difflib
import math
import re
from dataclasses import dataclass

from hetcov.contracts import (AGENT_MODELS, CONTROLLERS, COUPLINGS, DEFAULT_AGENT_MODELS, KEY_PREFIX, KINDS,
                              MODELS)
from hetcov.geometry.region import PRESETS

REQUIRED = dataclasses.MISSING
DENSITY_KINDS = ("uniform", "gaussian_mixture", "basis")
DENSITY_KIND_KEYS = {     # the density keys each kind uses; the others must be absent
    "uniform": ("value",),
    "gaussian_mixture": ("components",),
    "basis": ("centers", "constant", "sigma", "weights"),
}
SPAWN_START_TIMEOUT = 60.0     # seconds to wait for spawned agents when start_timeout is not given
NAME_LENGTH = 100
ARCHITECTURES = ("centralised", "decentralised")
_NAME = re.compile(r"\w[\w.+-]*")


def name_problem(text):
    """Why `text` is not a file-name-safe run name, or None."""
    if len(text) > NAME_LENGTH:
        return f"a run name has at most {NAME_LENGTH} characters, got {len(text)}"
    if not _NAME.fullmatch(text):
        return (f"expected a file-name-safe run name (letters, digits, '_', '.', '+', '-'; starting with "
                f"a letter, digit or '_'), got {text!r}")
    return None


def key_prefix_problem(text):
    """Why `text` is not a zenoh key prefix of plain chunks, or None."""
    bad = sorted(set(text) & set("*$#?"))
    if bad:
        return (f"must not contain {' '.join(bad)} (zenoh wildcards and reserved characters); got "
                f"{text!r}")
    if not text or any(not chunk for chunk in text.split("/")):
        return f"expected chunks separated by single '/', none empty (no leading or trailing '/'); got {text!r}"
    if any(c.isspace() for c in text):
        return f"must not contain spaces; got {text!r}"
    return None


PROCESS_CHOICES = ("per-agent", "per-core")


def processes_problem(value):
    """Why `value` is not a `transport.processes` setting, or None."""
    if isinstance(value, str):
        if value not in PROCESS_CHOICES:
            return f"expected {' or '.join(PROCESS_CHOICES)} or a positive number of processes, got {value!r}"
        return None
    return None if value > 0 else f"expected a positive number of processes, got {value}"


FORMATS = {"name": name_problem, "key_prefix": key_prefix_problem, "processes": processes_problem}


class FieldError(ValueError):
    """A bad value at a field path (`agents.0.count`); the loader adds the file name."""

    def __init__(self, field, message):
        self.field, self.message = field, message
        super().__init__(f"{field}: {message}" if field else message)


@dataclass(frozen=True)
class Rule:
    """The schema of one key."""
    type: str                    # number | int | bool | str | list | dict | points | point | endpoints | any
    default: object = REQUIRED   # REQUIRED, a value, or None (absent stays None)
    choices: tuple = ()
    positive: bool = False       # > 0
    nonneg: bool = False         # >= 0
    nullable: bool = False       # null has a meaning of its own ("off", "always"); any optional key
                                 # takes null as "not given" (its default)
    section: type | None = None  # nested section class (a dict, or each item of a list)
    union: tuple = ()            # alternative types, e.g. ("bool",) for `heuristic: true`
    format: str = ""             # a key of FORMATS: a further rule for a string
    doc: str = ""


def setting(type_, default=None, **kw):
    """A dataclass field with its schema rule. A nested section's default `{}` is the section with
    its own defaults; a list default is an empty tuple."""
    rule = Rule(type_, default, **kw)
    meta = {"rule": rule}
    if default is REQUIRED:
        return dataclasses.field(metadata=meta)
    if isinstance(default, dict) and rule.section is not None:
        return dataclasses.field(default_factory=rule.section, metadata=meta)
    if isinstance(default, dict):
        return dataclasses.field(default_factory=dict, metadata=meta)
    if isinstance(default, list):
        return dataclasses.field(default_factory=tuple, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


class Section:
    """Base of every section: a frozen dataclass built from a checked mapping."""

    @classmethod
    def rules(cls):
        return {f.name: f.metadata["rule"] for f in dataclasses.fields(cls)}

    @classmethod
    def build(cls, checked):
        """The section from a mapping that `check` produced (and the loader completed)."""
        values = {}
        for name, rule in cls.rules().items():
            value = checked.get(name, rule.default)
            if rule.section is not None and isinstance(value, dict):
                value = rule.section.build(value)
            elif rule.section is not None and isinstance(value, (list, tuple)):
                value = tuple(rule.section.build(v) if isinstance(v, dict) else v for v in value)
            else:
                value = _frozen(value)
            values[name] = value
        return cls(**values)

    @classmethod
    def parse(cls, data, path=""):
        """check + build: a section straight from user data (raises FieldError)."""
        return cls.build(check(data, cls, path))

    def to_dict(self):
        """The section as plain YAML data, every default filled in."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)


def _frozen(value):
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


def _plain(value):
    if isinstance(value, Section):
        return value.to_dict()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def section(cls):
    """Make a Section subclass a frozen, keyword-only dataclass."""
    return dataclass(frozen=True, kw_only=True, eq=True)(cls)


# ---- the sections ------------------------------------------------------------------------------
@section
class Region(Section):
    preset: str | None = setting("str", choices=PRESETS, doc="a named region, see docs/regions.md; "
                                 "default square [0,10]^2")
    exterior: tuple | None = setting("points", doc="polygon vertices [[x, y], ...] (instead of preset)")
    holes: tuple = setting("list", default=[], doc="obstacles: a list of vertex lists inside the exterior")


@section
class Component(Section):
    weight: float = setting("number", 1.0, positive=True, doc="mixture weight")
    mean: tuple = setting("point", REQUIRED, doc="[x, y]")
    sigma: float | None = setting("number", positive=True, doc="isotropic standard deviation (or give cov)")
    cov: tuple | None = setting("list", doc="full covariance [[a, b], [b, c]], symmetric positive definite")


@section
class Density(Section):
    kind: str = setting("str", "uniform", choices=DENSITY_KINDS, doc="importance density")
    normalise: bool = setting("bool", True, doc="scale so that the integral over the region is 1")
    value: float = setting("number", 1.0, positive=True, doc="uniform: the constant value (matters only "
                           "without normalise)")
    components: tuple | None = setting("list", section=Component, doc="gaussian_mixture: the components")
    centers: tuple | None = setting("points", doc="basis: Gaussian basis centres [[x, y], ...]")
    sigma: float | None = setting("number", positive=True, doc="basis: common standard deviation")
    weights: tuple | None = setting("list", doc="basis: the weights a (one per centre, >= 0)")
    constant: float = setting("number", 0.0, nonneg=True, doc="basis: constant added to K(q)^T a")

    def to_dict(self):
        """Only the keys the kind uses."""
        keep = ("kind", "normalise") + DENSITY_KIND_KEYS[self.kind]
        return {k: v for k, v in super().to_dict().items() if k in keep}


@section
class RandomPlacement(Section):
    seed: int = setting("int", 0, doc="random seed (same seed, same starts)")
    min_spacing: float = setting("number", 0.3, nonneg=True, doc="minimum distance between any two agents")
    margin: float = setting("number", 0.0, nonneg=True, doc="minimum distance from the region boundary")


@section
class Placement(Section):
    random: RandomPlacement = setting("dict", {}, section=RandomPlacement,
                                      doc="uniform rejection sampling in the region")


NOMINAL_SPEED = 1.0        # capability.speed of a group whose FMU declares no speed limit
PARTITIONS = ("voronoi", "power", "speed", "adaptive-weights")


@section
class Capability(Section):
    sensing_radius: float = setting("number", 0.0, nonneg=True, doc="sensing radius r: power weight "
                                    "r^2 (partition power)")
    speed: float | None = setting("number", positive=True, doc="speed for the speed partition (default: "
                                  f"the unicycle's v_max when > 0, else {NOMINAL_SPEED:g})")
    share: float = setting("number", 1.0, positive=True, doc="relative share of the density's mass "
                           "(partition adaptive-weights; normalised over the team)")


@section
class SystemComponent(Section):
    name: str = setting("str", REQUIRED, doc="the component's name (connections say component.variable)")
    fmu: str | None = setting("str", doc="its FMU (a path: see Paths above)")
    model: str | None = setting("str", choices=MODELS, doc="instead of fmu, one of hetcov's own FMUs, e.g. "
                                "unicycle_controller")
    set: dict = setting("dict", {}, doc="start values of its variables, by their own names")
    feedthrough: bool | None = setting("bool", doc="false: no output depends directly on an input (for an "
                                       "FMU that declares no output dependencies)")


@section
class Connection(Section):
    output: str = setting("str", REQUIRED, doc="component.variable, an output")
    input: str = setting("str", REQUIRED, doc="component.variable, an input: input = scale * output + offset")
    scale: float = setting("number", 1.0, doc="factor")
    offset: float = setting("number", 0.0, doc="offset")


@section
class AgentGroup(Section):
    kind: str = setting("str", REQUIRED, choices=KINDS, doc="agent kinematics")
    count: int | None = setting("int", positive=True, doc="number of agents (default: number of positions)")
    positions: tuple | None = setting("points", doc="initial positions [[x, y], ...] inside the region")
    placement: Placement | None = setting("dict", section=Placement,
                                          doc="instead of positions, e.g. {random: {seed: 1}}; default {random: {}}")
    headings: tuple | None = setting("list", doc="initial headings in rad, one per agent (default 0)")
    velocities: tuple | None = setting("points", doc="double_integrator: initial velocities [[vx, vy], ...]")
    gains: dict = setting("dict", {}, doc="FMU gains of the kind (k; k1, k2; k3, gamma, h, omega_max, "
                          "v_max), default thesis Table 3.1")
    controller: str | None = setting("str", choices=tuple(CONTROLLERS), doc="unicycle inner controller "
                                     "(default: polar, or simulink under control.agent_models: simulink)")
    fmu: str | None = setting("str", doc="your own FMU (a path: see Paths above)")
    mapping: dict | None = setting("dict", doc="with fmu, ssp or components: its variable names for the "
                                   "contract variables (a system's: component.variable)")
    ssp: str | None = setting("str", doc="instead of one FMU, a system of FMUs as an SSP package (.ssp, a "
                              "path; docs/systems.md)")
    components: tuple | None = setting("list", section=SystemComponent, doc="instead of one FMU, a system "
                                       "of FMUs: its components (docs/systems.md)")
    connections: tuple = setting("list", default=[], section=Connection, doc="with components: output -> "
                                 "input connections")
    coupling: str | None = setting("str", choices=COUPLINGS, doc="with ssp or components: how the "
                                   "components are stepped together (default gauss-seidel; "
                                   "docs/systems.md)")
    capability: Capability = setting("dict", {}, section=Capability, doc="what the agents can do, for "
                                     "capability-aware partitions (docs/partitions.md)")


@section
class Timing(Section):
    comm_step: float = setting("number", 0.05, positive=True, doc="communication step of the master (s)")
    outer_period: float = setting("number", 0.05, positive=True, doc="outer-controller period, a multiple "
                                  "of comm_step")
    stop_time: float = setting("number", 60.0, positive=True, doc="end of the run (s)")
    solver_step: float = setting("number", 0.01, positive=True, doc="FMU internal fixed step; should "
                                 "divide comm_step")
    tolerance: float = setting("number", 1e-3, nonneg=True, doc="converged: every agent this close to its "
                               "centroid (0: run to stop_time)")
    rest_tolerance: float = setting("number", 1e-3, positive=True, doc="... and slower than this")
    pace: float | None = setting("number", nullable=True, positive=True, doc="real time: simulated seconds "
                                 "per wall-clock second (1 = wall clock, 2 = twice as fast; null: as fast "
                                 "as possible). A paced decentralised zenoh team has no global barrier: "
                                 "every agent steps on its own clock (docs/decentralised.md)")


@section
class Control(Section):
    mass_input: str = setting("str", "cell", choices=("cell", "one"), doc="double integrator mass input: "
                              "cell mass or 1")
    integration: str = setting("str", "exact", choices=("exact", "thesis-grid"), doc="cell integrals: "
                               "exact or the thesis' node grid")
    move: str = setting("str", "dynamics", choices=("dynamics", "jump"), doc="agents follow their FMU "
                        "dynamics or jump to the setpoint (discrete Lloyd)")
    grid_spacing: float = setting("number", 0.1, positive=True, doc="thesis-grid node spacing")
    agent_models: str = setting("str", DEFAULT_AGENT_MODELS, choices=AGENT_MODELS, doc="unicycles as the "
                                "thesis' equations state them (eq. 3.7, |omega| <= pi) or as its Simulink "
                                "model ran them (chart law, |v| <= 0.1 pi, omega unlimited); see docs/thesis.md")
    partition: str = setting("str", "voronoi", choices=PARTITIONS, doc="the agents' cells: Voronoi, power "
                             "(sensing radii), speed-weighted, or power cells adapted to each agent's "
                             "share (docs/partitions.md)")
    share_tolerance: float = setting("number", 1e-9, positive=True, doc="adaptive-weights: largest "
                                     "relative error of a cell's mass against its share")
    architecture: str = setting("str", "centralised", choices=ARCHITECTURES, doc="who computes the "
                                "cells: the master for every agent (centralised), or every agent its own "
                                "from the poses it hears (decentralised; docs/decentralised.md)")


@section
class Network(Section):
    delay: float = setting("number", 0.0, nonneg=True, doc="delay of every message between two agents, "
                           "or an agent and the master (s)")
    jitter: float = setting("number", 0.0, nonneg=True, doc="plus a uniform random delay in [0, jitter) "
                            "per message (s)")
    loss: float = setting("number", 0.0, nonneg=True, doc="probability that a message is lost, per "
                          "message (below 1)")
    range: float | None = setting("number", nullable=True, positive=True, doc="communication range (m): "
                                  "an agent hears only agents this close and covers the limited-range "
                                  "cell of radius range/2 (null: unlimited)")
    max_age: float = setting("number", 1.0, positive=True, doc="a pose heard longer ago than this is "
                             "forgotten (s)")
    seed: int = setting("int", 0, doc="seed of the delays and losses (the same draws in-process and "
                        "over zenoh)")

    @property
    def perfect(self):
        """No delay, jitter or loss and unlimited range: everyone hears everyone at once."""
        return self.delay == 0 and self.jitter == 0 and self.loss == 0 and self.range is None


@section
class Weighting(Section):
    kind: str = setting("str", "constant", choices=("constant", "exponential"), doc="data weighting w(t); "
                        "with memory: integral the convergence proof needs it integrable")
    until: float | None = setting("number", nullable=True, nonneg=True, doc="constant: w = 1 up to this "
                                  "time (null: always)")
    rate: float = setting("number", 1.0, positive=True, doc="exponential: w = exp(-rate t)")


@section
class Noise(Section):
    std: float = setting("number", 0.0, nonneg=True, doc="standard deviation of the density sensor noise")
    seed: int = setting("int", 0, doc="noise seed")


@section
class Adaptive(Section):
    enabled: bool = setting("bool", True, doc="estimate the basis weights online (Chapter 4)")
    gamma_a: float = setting("number", 20.0, positive=True, doc="adaptation gain of the sensor term")
    Gamma: object = setting("number", 1e-2, union=("list",), doc="adaptation gain matrix: Gamma = this * I, "
                            "or its diagonal (one positive number per estimated parameter)")
    a_min: object = setting("number", 0.1, union=("list",), doc="lower bound of the estimated weights: "
                            "one for all, or one per parameter (in the units of density.weights)")
    a_hat0: object = setting("any", doc="initial estimate: a number or a list (default a_min)")
    estimate_constant: bool = setting("bool", False, doc="estimate density.constant too, as the weight of "
                                      "the basis function 1/area (weight = constant x area; the thesis "
                                      "code's m + 1 parameters)")
    memory: str = setting("str", "integral", choices=("integral", "forgetting", "instantaneous"),
                          doc="the data term: integral of w K K^T (the thesis' eqs. 4.9-4.10), with "
                          "forgetting rate `forgetting`, or the latest sample only (the thesis code's "
                          "forgetting factor alpha = 1)")
    forgetting: float = setting("number", 0.0, nonneg=True, doc="memory forgetting: rate beta (1/s) in "
                                "Lambda' = -beta Lambda + w K K^T")
    weighting: Weighting = setting("dict", {}, section=Weighting, doc="data weighting w(t)")
    zeta: float = setting("number", 0.0, nonneg=True, doc="consensus gain over Voronoi neighbours (0: off)")
    noise: Noise = setting("dict", {}, section=Noise, doc="sensor noise")


@section
class Heuristic(Section):
    d: float = setting("number", 2.0, nonneg=True, doc="weight of the boundary-distance term, for a density "
                       "of integral 1 and D in metres (Table 5.1's d = 2 is its code's: about 2050 here, "
                       "docs/thesis.md)")
    c: float = setting("number", 0.5, nonneg=True, doc="its decay rate")
    clock: str = setting("str", "seconds", choices=("seconds", "iterations"), doc="t in exp(-c t): "
                         "seconds, or the outer step's number 1, 2, ... (the thesis code's iterations)")


@section
class Nonconvex(Section):
    heuristic: Heuristic | None = setting("dict", nullable=True, section=Heuristic, union=("bool",),
                                          doc="phi + d exp(-c t) D(q) for the centroids; true for Table 5.1")
    partition: str = setting("str", "euclidean", choices=("euclidean", "geodesic"), doc="cell metric")
    cells: str = setting("str", "exact", choices=("exact", "grid"),
                         doc="geodesic cells: exact (segments and hyperbola arcs) or the grid of `resolution`")
    resolution: float = setting("number", 0.1, positive=True,
                                doc="spacing of the geodesic grid (cells: grid, and agents outside Q)")


@section
class Transport(Section):
    kind: str = setting("str", "inprocess", choices=("inprocess", "zenoh"), doc="how setpoints and poses travel")
    connect: tuple = setting("endpoints", [], doc="zenoh endpoint(s) to connect to (a router), "
                             "e.g. tcp/10.0.0.1:7447")
    listen: tuple = setting("endpoints", [], doc="zenoh endpoint(s) the master listens on "
                            "(default: a free loopback port)")
    config: str | None = setting("str", nullable=True, doc="zenoh JSON5 config file (user/password, TLS; "
                                 "a path: see Paths above)")
    on_agent_loss: str = setting("str", "continue", choices=("continue", "stop"), doc="what a lost agent "
                                 "does to the run")
    timeout: float = setting("number", 0.8, positive=True, doc="seconds an agent may stay silent before it "
                             "is lost")
    spawn: bool = setting("bool", True, doc="start one agent process per agent on this machine (false: "
                          "wait for agents started with `hetcov agent`)")
    processes: object = setting("str", "per-agent", union=("int",), format="processes", doc="spawned "
                                "agents: per-agent (a process each), per-core (as many processes as "
                                "cores, the agents shared out in id order) or a number of processes; a "
                                "process of several agents answers each step with one message")
    spawn_method: str = setting("str", "fork", choices=("fork", "exec"), doc="spawned agent processes: "
                                "fork (forked from one launcher that imported the agent's modules once; "
                                "exec where the platform cannot fork with pidfds, Linux 5.3+) or exec (a "
                                "new interpreter each)")
    start_timeout: float | None = setting("number", nullable=True, positive=True, doc="seconds to wait for "
                                          f"every agent at the start (default {SPAWN_START_TIMEOUT:g} "
                                          "when spawning, no limit otherwise)")
    key_prefix: str = setting("str", KEY_PREFIX, format="key_prefix", doc="zenoh key prefix, chunks "
                              "separated by '/', no wildcards; the run's keys are <prefix>/<run id>/...")
    auth: bool = setting("bool", True, doc="sign every message with the run key and drop unsigned, "
                         "forged and replayed ones")
    key_file: str | None = setting("str", nullable=True, doc="the run key (`hetcov key FILE`, mode 0600) "
                                   "for agents on other machines; default: a new key for every run")

    @property
    def start_wait(self):
        """Seconds to wait for the agents at the start (inf: until they come or Ctrl-C)."""
        if self.start_timeout is not None:
            return float(self.start_timeout)
        return SPAWN_START_TIMEOUT if self.spawn else math.inf

    def process_count(self, n, cores):
        """How many processes host `n` spawned agents on a machine of `cores` cores (None: one each,
        the single-agent process)."""
        if self.processes == "per-agent":
            return None
        return max(1, min(n, cores if self.processes == "per-core" else self.processes))


@section
class Output(Section):
    dir: str | None = setting("str", doc="run directory (default runs/<name>; a path: see Paths above); "
                              "`hetcov run --out DIR` replaces it")


@section
class ScenarioFile(Section):
    name: str | None = setting("str", format="name", doc="run name, file-name safe: letters, digits, "
                               "_ . + - (default: the file name without .yaml)")
    region: Region = setting("dict", {}, section=Region, doc="the region Q")
    density: Density = setting("dict", {}, section=Density, doc="the importance density phi")
    agents: tuple = setting("list", REQUIRED, section=AgentGroup, doc="agent groups, in id order")
    timing: Timing = setting("dict", {}, section=Timing, doc="time steps and stopping")
    control: Control = setting("dict", {}, section=Control, doc="outer-loop options")
    adaptive: Adaptive | None = setting("dict", None, nullable=True, section=Adaptive,
                                        doc="Chapter 4 adaptive coverage (null: off)")
    nonconvex: Nonconvex | None = setting("dict", None, nullable=True, section=Nonconvex,
                                          doc="Chapter 5 options (null: off)")
    network: Network = setting("dict", {}, section=Network, doc="what the agents hear of each other "
                               "(decentralised) or what the master and the agents hear (centralised): "
                               "delay, jitter, loss, range")
    transport: Transport = setting("dict", {}, section=Transport, doc="in-process or distributed over zenoh")
    output: Output = setting("dict", {}, section=Output, doc="where the run is written")


# ---- the reference page ----------------------------------------------------------------------
def _show(value):
    if value is REQUIRED:
        return "required"
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value).lower()
    return "{}" if value == {} else "[]" if value == [] else str(value)


PAGE_HEAD = """# Scenario file reference

Every key of a scenario YAML file, its type, default and meaning. Generated from the section classes
in `orchestrator/scenario/schema.py` (the package `hetcov.scenario.schema`) by `reference_page()`;
`tests/test_scenario_load.py` checks that this page is current. `N` is a list index; `--set` uses the
same paths, e.g. `--set agents.0.count=3`.

Rules the table cannot show: `timing.outer_period` is a whole multiple of `timing.comm_step`;
`timing.solver_step` should divide `timing.comm_step` (a warning otherwise); a group gives `positions`
(count = their number) or `placement`, and every start lies inside the region (the boundary counts)
with no two starts equal; `gains` accepts only the gains of the group's kind unless `fmu` is given;
`adaptive` needs `density.kind: basis`; `nonconvex.heuristic: true` means `{d: 2, c: 0.5, clock:
seconds}`; an explicit `null` for an optional key means "not given" (`timing: null` is the default
timing, `adaptive: null` is off), for a required key it is an error. Numbers may be written `1e-3`.

Paths: every path, in a scenario file (`agents.N.fmu`, `agents.N.ssp`, `agents.N.components.N.fmu`,
`transport.config`, `output.dir`) and on the command line (`hetcov run --out`, `--set`, `hetcov agent
--zenoh-config`, `hetcov router --auth`), is relative to the current directory where you start hetcov, not to the scenario file; `~` is expanded.
The run directory's `scenario.yaml` records them absolute, so it runs again from anywhere.

"""


def reference_page():
    return PAGE_HEAD + "\n".join(reference()) + "\n"


def reference(cls=None, path=""):
    """Markdown rows `| key | type | default | meaning |` for every field, nested sections included."""
    rows = [] if path else ["| key | type | default | allowed values: meaning |", "|---|---|---|---|"]
    for key, rule in (cls or ScenarioFile).rules().items():
        where = join(path, key)
        allowed = " \\| ".join(map(str, rule.choices))
        text = f"{allowed}: {rule.doc}" if allowed else rule.doc
        rows.append(f"| `{where}` | {' or '.join((rule.type,) + rule.union)} | {_show(rule.default)} | {text} |")
        if rule.section is not None:
            rows.extend(reference(rule.section, f"{where}.N" if rule.type == "list" else where))
    return rows


# ---- the checker ---------------------------------------------------------------------------------
_TYPE_NAMES = {"number": "a number", "int": "an integer", "bool": "true or false", "str": "a string",
               "list": "a list", "dict": "a mapping", "points": "a list of [x, y] points",
               "point": "a point [x, y]",
               "endpoints": "a zenoh endpoint like tcp/10.0.0.5:7447 or a list of them"}


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def is_point(v):
    return isinstance(v, (list, tuple)) and len(v) == 2 and all(is_number(c) for c in v)


def is_type(type_, v):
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
    if type_ == "endpoints":
        values = [v] if isinstance(v, str) else v
        return isinstance(values, list) and all(isinstance(e, str) and "/" in e for e in values)
    raise ValueError(type_)


def describe(v, limit=40):
    """A short description of a value for messages; never builds more than `limit` characters of a
    large or deeply nested value."""
    if isinstance(v, (dict, list, tuple)):
        text = _short_repr(v, limit + 1)
    else:
        text = repr(v)
    return (text if len(text) <= limit else text[:limit - 3] + "...") + f" ({type(v).__name__})"


def _short_repr(v, budget):
    """repr of nested containers, stopping once `budget` characters are produced."""
    if isinstance(v, dict):
        out, items = "{", list(v.items())
        for i, (k, x) in enumerate(items):
            if len(out) >= budget:
                break
            out += ("" if i == 0 else ", ") + repr(k) + ": " + _short_repr(x, budget - len(out))
        return out + "}"
    if isinstance(v, (list, tuple)):
        out = "["
        for i, x in enumerate(v):
            if len(out) >= budget:
                break
            out += ("" if i == 0 else ", ") + _short_repr(x, budget - len(out))
        return out + "]"
    return repr(v)[:budget]


def join(path, key):
    return f"{path}.{key}" if path else str(key)


def suggest(key, known):
    close = difflib.get_close_matches(str(key), list(known), n=1, cutoff=0.6)
    return f"; did you mean '{close[0]}'?" if close else ""


def _absent(rule, path):
    """The value of a key that is not given (or given as null): its default."""
    if rule.default is REQUIRED:
        raise FieldError(path, "is required")
    if isinstance(rule.default, dict) and rule.section is not None:
        return check({}, rule.section, path)
    if isinstance(rule.default, (dict, list)):
        return type(rule.default)(rule.default)
    return rule.default


def check_value(value, rule, path):
    if value is None:                                  # null = not given
        if rule.default is REQUIRED:
            raise FieldError(path, "is required, got null")
        return _absent(rule, path)
    if not any(is_type(t, value) for t in (rule.type,) + rule.union):
        if rule.type == "points" and isinstance(value, list):
            bad = next(i for i, p in enumerate(value) if not is_point(p))
            raise FieldError(join(path, bad), f"expected a point [x, y], got {describe(value[bad])}")
        wanted = " or ".join(_TYPE_NAMES.get(t, t) for t in (rule.type,) + rule.union)
        raise FieldError(path, f"expected {wanted}, got {describe(value)}")
    if rule.choices and value not in rule.choices:
        raise FieldError(path, f"expected one of {', '.join(map(str, rule.choices))}, got {value!r}"
                         + suggest(value, rule.choices))
    if rule.format:
        problem = FORMATS[rule.format](value)
        if problem:
            raise FieldError(path, problem)
    if rule.positive and value <= 0:
        raise FieldError(path, f"must be positive, got {value}")
    if rule.nonneg and value < 0:
        raise FieldError(path, f"must be non-negative, got {value}")
    if rule.type == "endpoints" and isinstance(value, str):
        return [value]
    if rule.section is not None:
        if isinstance(value, dict):
            return check(value, rule.section, path)
        if rule.type == "list":
            out = []
            for i, item in enumerate(value):
                if not isinstance(item, dict):
                    raise FieldError(join(path, i), f"expected a mapping, got {describe(item)}")
                out.append(check(item, rule.section, join(path, i)))
            return out
    return value


def check(data, cls, path=""):
    """Validate the mapping `data` against a section class; returns a new mapping with every default
    filled in (nested sections as mappings). Raises FieldError."""
    rules = cls.rules()
    if not isinstance(data, dict):
        raise FieldError(path or "(top level)", f"expected a mapping, got {describe(data)}")
    for key in data:
        if key not in rules:
            hint = suggest(key, rules)
            raise FieldError(join(path, key), f"unknown key{hint}" + ("" if hint else f" (known: {', '.join(rules)})"))
    out = {}
    for key, rule in rules.items():
        where = join(path, key)
        out[key] = check_value(data[key], rule, where) if key in data else _absent(rule, where)
    return out

