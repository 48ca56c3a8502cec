"""scenario.yaml -> Scenario: parse, apply `--set` overrides, validate every field, place agents.

Every bad input raises ScenarioError(file, field, message) before anything runs; the CLI prints it
as one line and exits 2. Field paths use the `--set` syntax: `agents.0.count`, `timing.comm_step`.
The checks of single keys are the schema's (schema.py); the rules between keys are here.
"""

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
import yaml

from hetcov.contracts import CONTROLLERS, DEFAULT_CONTROLLER, DOUBLE_INTEGRATOR, KIND_GAINS, POSITIVE_GAINS
from hetcov.contracts import COUPLINGS, SIMULINK_UNICYCLE, UNICYCLE, AgentSpec, kind_gains
from hetcov.density import DensitySpecError, make_density
from hetcov.errors import ScenarioError
from hetcov.geometry.region import Region

from . import schema
from .placement import packing_bound, random_positions
from .schema import FieldError

MAX_AGENTS = 100_000
OVERRIDE_HELP = "expected KEY.PATH=VALUE, e.g. timing.stop_time=20 or agents.0.count=3"


@dataclass(frozen=True, eq=False)
class Scenario:
    """A loaded scenario: its typed sections (`spec`), the built region and density, one AgentSpec
    per agent and their initial poses (n, 5)."""
    name: str
    source: Path
    spec: schema.ScenarioFile
    region: Region
    density: object                # hetcov.density.Density
    agents: list                   # [AgentSpec]
    initial_poses: np.ndarray      # (n, 5) x, y, heading, vx, vy
    warnings: tuple = field(default=())

    @property
    def timing(self) -> schema.Timing:
        return self.spec.timing

    @property
    def control(self) -> schema.Control:
        return self.spec.control

    @property
    def adaptive(self) -> schema.Adaptive | None:
        adaptive = self.spec.adaptive
        return adaptive if adaptive is not None and adaptive.enabled else None

    @property
    def nonconvex(self) -> schema.Nonconvex | None:
        return self.spec.nonconvex

    @property
    def transport(self) -> schema.Transport:
        return self.spec.transport

    @property
    def network(self) -> schema.Network:
        return self.spec.network

    @property
    def output_dir(self) -> Path:
        return Path(self.spec.output.dir)

    @property
    def resolved(self) -> dict:
        """The fully defaulted scenario as YAML data (written to the run directory)."""
        return self.spec.to_dict()


# ---- YAML ----------------------------------------------------------------------------------------
class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys (PyYAML silently keeps the last one)."""


def _mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key '{key}'", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
# YAML 1.1 reads `1e-3` (no dot) as a string; researchers write it that way, so read it as a float.
_StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


YamlError = yaml.YAMLError
MAX_VALUES = 1_000_000     # values in a YAML document with its aliases expanded
MAX_DEPTH = 40             # nesting of lists and mappings


class YamlLimitError(yaml.YAMLError):
    """A document that is recursive, nested too deeply or far too large once its aliases are
    expanded (a few lines of anchors and aliases can stand for billions of values)."""


def _check_size(data):
    """Count the values of `data` with every alias expanded, each shared part counted once per
    use but walked only once; raises YamlLimitError past MAX_VALUES, MAX_DEPTH or on a cycle."""
    sizes, open_ = {}, set()

    def size(value, depth):
        if not isinstance(value, (list, dict)):
            return 1
        key = id(value)
        if key in sizes:
            return sizes[key]
        if key in open_:
            raise YamlLimitError("an alias refers to the list or mapping that contains it (a "
                                 "recursive structure)")
        if depth > MAX_DEPTH:
            raise YamlLimitError(f"lists and mappings are nested more than {MAX_DEPTH} levels deep")
        open_.add(key)
        total = 1
        for item in (value.values() if isinstance(value, dict) else value):
            total += size(item, depth + 1)
            if total > MAX_VALUES:
                raise YamlLimitError(f"more than {MAX_VALUES} values once its aliases are expanded "
                                     "(an alias bomb?); write the values out or use fewer aliases")
        open_.discard(key)
        sizes[key] = total
        return total

    size(data, 0)
    return data


def parse_yaml(text):
    """YAML text -> data, with duplicate keys refused and the size limits above."""
    try:
        return _check_size(yaml.load(text, Loader=_StrictLoader))
    except RecursionError:
        raise YamlLimitError(f"lists and mappings are nested more than {MAX_DEPTH} levels "
                             "deep") from None


def _yaml_error(file, exc):
    if isinstance(exc, YamlLimitError):
        return ScenarioError(file, None, str(exc))
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
    return ScenarioError(file, where, f"YAML syntax error: {problem}")


def read_yaml(path, text=None):
    """The scenario data of the file `path`, or of `text` (then `path` only names it in messages)."""
    path = Path(path)
    if text is None:
        text = _read_text(path)
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as exc:
        raise _yaml_error(path, exc) from None
    if data is None:
        raise ScenarioError(path, None, "is empty; expected a mapping with at least 'agents'")
    if not isinstance(data, dict):
        raise ScenarioError(path, None, f"expected a mapping at the top level, got {schema.describe(data)}")
    return data


def _read_text(path):
    if not path.exists():
        raise ScenarioError(path, None, "no such file")
    if path.is_dir():
        raise ScenarioError(path, None, "is a directory, expected a scenario YAML file")
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(path, None, f"cannot read: {exc}") from None


# ---- --set overrides -----------------------------------------------------------------------------
def apply_override(data, text):
    """Set one `KEY.PATH=VALUE` in the raw YAML data (value parsed as YAML). Raises FieldError."""
    if "=" not in text:
        raise FieldError(f"--set {text}", OVERRIDE_HELP)
    key, raw = text.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not key or any(not p for p in parts):
        raise FieldError(f"--set {text}", OVERRIDE_HELP)
    try:
        value = parse_yaml(raw) if raw.strip() else None
    except YamlLimitError as exc:
        raise FieldError(f"--set {key}", str(exc)) from None
    except yaml.YAMLError:
        raise FieldError(f"--set {key}", f"value is not valid YAML: {raw!r}") from None
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = ".".join(parts[:i + 1])
        if isinstance(node, list):
            if not part.isdigit():
                raise FieldError(f"--set {here}", f"'{'.'.join(parts[:i])}' is a list; expected an "
                                 f"index 0..{len(node) - 1}, got {part!r}")
            idx = int(part)
            if idx >= len(node):
                raise FieldError(f"--set {here}", f"index {idx} out of range (list has {len(node)} items)")
            if last:
                node[idx] = value
            else:
                if node[idx] is None:
                    node[idx] = {}
                node = node[idx]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                if node.get(part) is None:
                    node[part] = {}
                node = node[part]
        else:
            prev = ".".join(parts[:i])
            raise FieldError(f"--set {here}", f"'{prev}' is {schema.describe(node)}, not a mapping or list")
    return data


# ---- rules between keys --------------------------------------------------------------------------
def _check_timing(t):
    """Raises on a bad outer period; returns the warnings."""
    h = t["comm_step"]
    ratio = t["outer_period"] / h
    steps = round(ratio)
    if steps < 1 or abs(ratio - steps) > 1e-9 * max(1.0, ratio):
        raise FieldError("timing.outer_period", f"must be a whole multiple of timing.comm_step ({h:g}), "
                         f"got {t['outer_period']:g} ({ratio:.6g} steps)")
    s = t["solver_step"]
    sub = h / s
    if abs(sub - round(sub)) > 1e-9 * max(1.0, sub) or round(sub) < 1:
        return [f"timing.solver_step: {s:g} does not divide timing.comm_step ({h:g}); "
                f"the FMUs end each communication step with a shorter solver step"]
    return []


def _reason(geom):
    """shapely's 'Self-intersection[5 5]' -> 'self-intersection at (5, 5)'."""
    text = shapely.is_valid_reason(geom)
    text = re.sub(r"\[(\S+) (\S+)\]", r" at (\1, \2)", text)
    return text[:1].lower() + text[1:]


def build_region(spec):
    """The Region of a checked region section (defaults the preset to square)."""
    preset, exterior, holes = spec["preset"], spec["exterior"], spec["holes"]
    if preset is not None and exterior is not None:
        raise FieldError("region", "give either 'preset' or 'exterior' (with optional 'holes'), not both")
    if exterior is None:
        if holes:
            raise FieldError("region.holes", "holes need an 'exterior'" + (", not a preset" if preset else ""))
        spec["preset"] = preset or "square"
        return Region.from_preset(spec["preset"])
    if len(exterior) < 3:
        raise FieldError("region.exterior", f"a polygon needs at least 3 vertices, got {len(exterior)}")
    for i, hole in enumerate(holes):
        where = f"region.holes.{i}"
        if not schema.is_type("points", hole):
            raise FieldError(where, f"expected a list of [x, y] points, got {schema.describe(hole)}")
        if len(hole) < 3:
            raise FieldError(where, f"a hole needs at least 3 vertices, got {len(hole)}")
    shell = shapely.Polygon(exterior)
    if not shell.is_valid:
        raise FieldError("region.exterior", f"polygon is not simple: {_reason(shell)}")
    if shell.area <= 0:
        raise FieldError("region.exterior", "polygon has zero area")
    for i, hole in enumerate(holes):
        ring = shapely.Polygon(hole)
        if not ring.is_valid or ring.area <= 0:
            raise FieldError(f"region.holes.{i}", f"hole is not a simple polygon: {_reason(ring)}")
    poly = shapely.Polygon(exterior, holes)
    if not poly.is_valid:
        raise FieldError("region.holes", f"holes do not fit inside the exterior: {_reason(poly)}")
    return Region(poly)


def _check_density(d):
    """The keys of the density's kind, complete and consistent; the other kinds' keys absent."""
    kind = d["kind"]
    used = schema.DENSITY_KIND_KEYS[kind]
    for key, rule in schema.Density.rules().items():
        if key not in ("kind", "normalise") + used and d[key] != rule.default:
            raise FieldError(f"density.{key}", f"not used by density kind '{kind}'")
    if kind == "gaussian_mixture":
        if not d["components"]:
            raise FieldError("density.components", "a gaussian_mixture needs at least one component")
        for i, c in enumerate(d["components"]):
            where = f"density.components.{i}"
            if (c["sigma"] is None) == (c["cov"] is None):
                raise FieldError(where, "give exactly one of 'sigma' or 'cov'")
            if c["cov"] is not None:
                cov = np.asarray(c["cov"], dtype=object)
                if not (cov.shape == (2, 2) and all(schema.is_number(v) for v in cov.ravel())):
                    raise FieldError(f"{where}.cov", f"expected a 2x2 matrix [[a, b], [b, c]], got "
                                     f"{schema.describe(c['cov'])}")
                cov = cov.astype(float)
                if abs(cov[0, 1] - cov[1, 0]) > 1e-12 * max(1.0, abs(cov).max()):
                    raise FieldError(f"{where}.cov", "must be symmetric")
                if np.linalg.eigvalsh(cov).min() <= 0:
                    raise FieldError(f"{where}.cov", "must be positive definite")
        if sum(c["weight"] for c in d["components"]) <= 0:
            raise FieldError("density.components", "the weights sum to zero")
    elif kind == "basis":
        for key in ("centers", "sigma", "weights"):
            if d[key] is None:
                raise FieldError(f"density.{key}", "is required for density kind 'basis'")
        if not d["centers"]:
            raise FieldError("density.centers", "needs at least one center")
        for i, w in enumerate(d["weights"]):
            if not schema.is_number(w) or w < 0:
                raise FieldError(f"density.weights.{i}", f"expected a non-negative number, got {schema.describe(w)}")
        if len(d["weights"]) != len(d["centers"]):
            raise FieldError("density.weights", f"has {len(d['weights'])} entries for {len(d['centers'])} centers")
        if sum(d["weights"]) + d["constant"] <= 0:
            raise FieldError("density.weights", "the density is zero everywhere")


def _check_gains(g, kind, own_fmu, path):
    allowed = KIND_GAINS[kind]
    out = {}
    for key, value in g.items():
        where = f"{path}.{key}"
        if own_fmu and key not in allowed:
            others = [k for k, v in KIND_GAINS.items() if key in v]
            hint = f" (it is a {others[0]} gain)" if others else schema.suggest(key, allowed)
            raise FieldError(where, f"not a gain of {kind}; expected one of {', '.join(allowed)}{hint}")
        if not schema.is_number(value):
            raise FieldError(where, f"expected a number, got {schema.describe(value)}")
        positive = key in POSITIVE_GAINS
        if value < 0 or (value == 0 and positive):
            raise FieldError(where, f"must be {'positive' if positive else 'non-negative'}, got {value}")
        out[key] = float(value)
    return out


def user_path(text):
    """A path the user gave (in a scenario file or on the command line): `~` expanded, relative
    to the current directory, made absolute (not resolved: symbolic links stay as given)."""
    return Path(os.path.abspath(Path(text).expanduser()))


def _check_agent_group(g, i, agent_models):
    path = f"agents.{i}"
    kind = g["kind"]
    if g["positions"] is not None:
        if g["count"] is None:
            g["count"] = len(g["positions"])
        elif g["count"] != len(g["positions"]):
            raise FieldError(f"{path}.positions", f"has {len(g['positions'])} positions for count {g['count']}")
        if g["placement"] is not None:
            raise FieldError(f"{path}.placement", "give either 'positions' or 'placement', not both")
        if not g["positions"]:
            raise FieldError(f"{path}.positions", "is empty")
    else:
        if g["count"] is None:
            raise FieldError(f"{path}.count", "is required when no 'positions' are given")
        if g["placement"] is None:
            g["placement"] = schema.check({}, schema.Placement, f"{path}.placement")
    n = g["count"]
    if g["headings"] is not None:
        if len(g["headings"]) != n:
            raise FieldError(f"{path}.headings", f"has {len(g['headings'])} entries for count {n}")
        for j, h in enumerate(g["headings"]):
            if not schema.is_number(h):
                raise FieldError(f"{path}.headings.{j}", f"expected a number (rad), got {schema.describe(h)}")
    if g["velocities"] is not None:
        if kind != DOUBLE_INTEGRATOR:
            raise FieldError(f"{path}.velocities", f"initial velocities are for {DOUBLE_INTEGRATOR} agents, not {kind}")
        if len(g["velocities"]) != n:
            raise FieldError(f"{path}.velocities", f"has {len(g['velocities'])} entries for count {n}")
    if g["controller"] is not None and kind != UNICYCLE:
        raise FieldError(f"{path}.controller", f"only {UNICYCLE} agents have an inner-controller choice, not {kind}")
    if kind == UNICYCLE and g["controller"] is None:
        g["controller"] = SIMULINK_UNICYCLE["controller"] if agent_models == "simulink" else DEFAULT_CONTROLLER
    _check_system(g, path)
    if g["mapping"] is not None and g["fmu"] is None and g["ssp"] is None and g["components"] is None:
        raise FieldError(f"{path}.mapping", "a variable mapping needs 'fmu' (the external FMU it maps), "
                         "'ssp' or 'components' (the system it maps)")
    if g["fmu"] is not None:
        g["fmu"] = _existing(g["fmu"], f"{path}.fmu")
    g["gains"] = _check_gains(g["gains"], kind, g["fmu"] is None and g["ssp"] is None
                              and g["components"] is None, f"{path}.gains")
    cap = g["capability"]
    if cap["speed"] is None:
        model = kind_gains(kind) if g["fmu"] is None else {}
        if kind == UNICYCLE and g["fmu"] is None and agent_models == "simulink":
            model.update({k: v for k, v in SIMULINK_UNICYCLE.items() if k in model})
        v_max = {**model, **g["gains"]}.get("v_max", 0.0)
        cap["speed"] = float(v_max) if v_max > 0 else schema.NOMINAL_SPEED


def _existing(text, where):
    path = user_path(text)
    if not path.is_file():
        raise FieldError(where, f"no such file: {path}" + _relative_hint(text))
    return str(path)


def _check_system(g, path):
    """An agent group that is a system of FMUs: an SSP package, or components and connections (their
    fit to the FMUs is checked before the run, hetcov.agents.check)."""
    given = [key for key in ("fmu", "ssp", "components") if g[key] is not None]
    if len(given) > 1:
        raise FieldError(f"{path}.{given[1]}", f"give one of fmu, ssp and components, not both {given[0]} "
                         f"and {given[1]}")
    if g["connections"] and g["components"] is None:
        raise FieldError(f"{path}.connections", "connections need 'components' (an SSP package has its own)")
    if g["coupling"] is not None and not (g["ssp"] or g["components"] is not None):
        raise FieldError(f"{path}.coupling", "is for a system of FMUs (ssp or components)")
    if g["ssp"] is not None:
        g["ssp"] = _existing(g["ssp"], f"{path}.ssp")
    if g["components"] is not None:
        if not g["components"]:
            raise FieldError(f"{path}.components", "needs at least one component")
        for i, c in enumerate(g["components"]):
            if (c["fmu"] is None) == (c["model"] is None):
                raise FieldError(f"{path}.components.{i}", "give its FMU: 'fmu' (a file) or 'model' (one of "
                                 "hetcov's), one of the two")
            if c["fmu"] is not None:
                c["fmu"] = _existing(c["fmu"], f"{path}.components.{i}.fmu")
    if g["coupling"] is None and (g["ssp"] or g["components"] is not None):
        g["coupling"] = COUPLINGS[0]


def _check_partition(r):
    """Capability-aware partitions are exact Euclidean cells: not with the thesis grid, the Chapter 4
    estimator or the Chapter 5 options (which work on Voronoi cells)."""
    kind = r["control"]["partition"]
    if kind == "voronoi":
        return
    if r["control"]["integration"] != "exact":
        raise FieldError("control.partition", f"partition {kind} needs control.integration: exact "
                         f"(the thesis grid uses Voronoi cells)")
    if r["adaptive"] is not None and r["adaptive"]["enabled"]:
        raise FieldError("control.partition", f"partition {kind} cannot be combined with adaptive "
                         "(the Chapter 4 estimator works on Voronoi cells)")
    if r["nonconvex"] is not None:
        raise FieldError("control.partition", f"partition {kind} cannot be combined with nonconvex "
                         "(the heuristic and geodesic cells are Voronoi cells); holed and non-convex "
                         "regions work without it")
    if kind == "power" and not any(g["capability"]["sensing_radius"] > 0 for g in r["agents"]):
        raise FieldError("control.partition", "partition power needs agents.N.capability.sensing_radius "
                         "(> 0) in at least one group")


def _check_network(r, region):
    """The network model is what the agents hear of each other (decentralised) or what the master and
    the agents hear of each other (centralised); it applies to the outer laws an agent can run from
    its own cell."""
    n, c = r["network"], r["control"]
    if n["loss"] >= 1:
        raise FieldError("network.loss", f"is a probability per message below 1, got {n['loss']}")
    if n["delay"] + n["jitter"] >= n["max_age"]:
        raise FieldError("network.max_age", f"{n['max_age']:g} s is not above delay + jitter "
                         f"({n['delay'] + n['jitter']:g} s): every pose would be forgotten before it arrives")
    central = c["architecture"] == "centralised"
    if central and schema.Network(**n).perfect:
        return
    why = None
    if c["integration"] != "exact":
        why = "control.integration: thesis-grid"
    elif c["partition"] != "voronoi":
        why = f"control.partition: {c['partition']}"
    elif r["nonconvex"] is not None:
        why = "nonconvex"
    elif not region.is_convex:
        why = "a non-convex region (the heuristic's clipping)"
    elif central and r["adaptive"] is not None and r["adaptive"]["enabled"]:
        why = "adaptive"
    if why is not None:
        if central:
            raise FieldError("network", f"on a centralised run applies to exact Voronoi coverage in a "
                             f"convex region, not {why}")
        raise FieldError("control.architecture", f"decentralised runs exact Voronoi coverage and its "
                         f"adaptive form in a convex region, not {why}")
    if central:
        if n["range"] is not None:
            raise FieldError("network.range", "is how far agents hear each other; a centralised master "
                             "has no position (use control.architecture: decentralised for limited-range "
                             "cells)")
        return
    if r["transport"]["kind"] == "zenoh" and not r["transport"]["spawn"] and r["timing"]["pace"] is None:
        raise FieldError("transport.spawn", "decentralised zenoh runs spawn their agents (each gets the "
                         "team's plan from the master): transport.spawn: true (or a paced team, "
                         "timing.pace, whose agents `hetcov agent` starts from the scenario)")
    if r["transport"]["kind"] == "zenoh" and r["transport"]["processes"] != "per-agent":
        raise FieldError("transport.processes", "decentralised zenoh runs take one agent per process "
                         "(each answers with its own report of its step): transport.processes: per-agent")


def _check_pace(r):
    """Paced in-process runs keep the lock-step (the master sleeps); over zenoh only a decentralised
    team runs without a barrier, through a router that outlives the master."""
    t, tr, c = r["timing"], r["transport"], r["control"]
    if t["pace"] is None or tr["kind"] != "zenoh":
        return
    if c["architecture"] != "decentralised":
        raise FieldError("timing.pace", "a paced zenoh run is decentralised (control.architecture: "
                         "decentralised); a centralised master over zenoh runs in lock-step")
    if r["adaptive"] is not None and r["adaptive"]["enabled"]:
        raise FieldError("timing.pace", "a paced zenoh team runs exact Voronoi coverage, not adaptive "
                         "(run it unpaced, or in-process)")
    if not tr["connect"]:
        raise FieldError("transport.connect", "a paced decentralised zenoh team talks through a router "
                         "that outlives its master: give the endpoint of `hetcov router`")


def _check_adaptive(a, density, area):
    """Returns the warnings."""
    if density["kind"] != "basis":
        raise FieldError("adaptive", "needs density.kind: basis (the estimated parameters are the basis weights)")
    truth = list(density["weights"]) + ([density["constant"] * area] if a["estimate_constant"] else [])
    m = len(truth)
    for key, positive in (("Gamma", True), ("a_min", False)):
        value = a[key]
        values = value if isinstance(value, list) else [value]
        if isinstance(value, list) and len(value) != m:
            raise FieldError(f"adaptive.{key}", f"has {len(value)} entries for {m} estimated parameters"
                             + (" (the weights and the constant)" if a["estimate_constant"] else ""))
        for j, v in enumerate(values):
            where = f"adaptive.{key}" + (f".{j}" if isinstance(value, list) else "")
            if not schema.is_number(v) or v < 0 or (positive and v == 0):
                raise FieldError(where, f"expected a {'positive' if positive else 'non-negative'} number, "
                                 f"got {schema.describe(v)}")
    a_min = a["a_min"] if isinstance(a["a_min"], list) else [a["a_min"]] * m
    for j, (lo, true) in enumerate(zip(a_min, truth)):
        if lo > true * (1 + 1e-12):
            what = "the constant's weight (density.constant x area)" if j == len(density["weights"]) else \
                f"density.weights.{j}"
            raise FieldError("adaptive.a_min" + (f".{j}" if isinstance(a["a_min"], list) else ""),
                             f"{lo:g} is above {what} = {true:g} (the estimate is kept >= a_min, so every "
                             "true weight must be >= a_min)")
    a0 = a["a_hat0"]
    if a0 is not None:
        values = a0 if isinstance(a0, list) else [a0]
        if not all(schema.is_number(v) and v >= 0 for v in values) or \
                (isinstance(a0, list) and len(a0) != m):
            raise FieldError("adaptive.a_hat0", f"expected a number or a list of {m} "
                             f"non-negative numbers, got {schema.describe(a0)}")
    if a["memory"] == "forgetting" and not a["forgetting"] > 0:
        raise FieldError("adaptive.forgetting", "memory: forgetting needs a positive forgetting rate")
    w = a["weighting"]
    if a["memory"] == "integral" and w["kind"] == "constant" and w["until"] is None:
        return ["adaptive.weighting: w(t) = 1 for the whole run is not integrable, so Lambda grows "
                "without bound and the convergence proof does not apply; set weighting.until, "
                "weighting.kind: exponential, or adaptive.memory: forgetting"]
    return []


def _relative_hint(text):
    return "" if Path(text).expanduser().is_absolute() else " (paths are relative to the current directory)"


def _check_transport(t):
    if t["config"] is not None:
        cfg = user_path(t["config"])
        if not cfg.is_file():
            raise FieldError("transport.config", f"no such file: {cfg}" + _relative_hint(t["config"]))
        t["config"] = str(cfg)
    if t["key_file"] is not None:
        if not t["auth"]:
            raise FieldError("transport.key_file", "is set, and transport.auth is false (nothing is signed)")
        key = user_path(t["key_file"])
        if not key.is_file():
            raise FieldError("transport.key_file", f"no such file: {key} (make one with `hetcov key FILE`)"
                             + _relative_hint(t["key_file"]))
        t["key_file"] = str(key)


def _place(groups, polygon):
    """Positions of every group: explicit ones, then seeded random placement for the others."""
    explicit = [np.asarray(g["positions"], float) for g in groups if g["positions"] is not None]
    taken = np.concatenate(explicit) if explicit else np.empty((0, 2))
    for i, g in enumerate(groups):
        if g["positions"] is not None:
            continue
        r = g["placement"]["random"]
        where = f"agents.{i}.placement.random"
        what = (f"cannot place {g['count']} agents {r['min_spacing']:g} apart"
                + (f" and {r['margin']:g} from the boundary" if r["margin"] else ""))
        bound = packing_bound(polygon, r["min_spacing"], r["margin"])
        if bound == 0:
            raise FieldError(where, f"{what}: no room is left {r['margin']:g} from the boundary; lower margin")
        if g["count"] + len(taken) > bound:
            raise FieldError(where, f"{what}: at most {bound} fit in the region at that spacing"
                             + (f", {len(taken)} places taken already" if len(taken) else "")
                             + "; lower count or min_spacing")
        result = random_positions(polygon, g["count"], r["seed"], r["min_spacing"], r["margin"], taken)
        if not result.complete:
            raise FieldError(where, f"{what}: random placement fits {len(result.points)}; lower count or "
                             "min_spacing (or give positions)")
        pts = result.points
        g["positions"] = pts.round(12).tolist()
        g["placement"] = None
        taken = np.concatenate([taken, pts])


def _check_inside(groups, polygon):
    seen = {}
    for i, g in enumerate(groups):
        for j, p in enumerate(g["positions"]):
            key = (float(p[0]), float(p[1]))
            if key in seen:
                raise FieldError(f"agents.{i}.positions.{j}", f"{list(key)} coincides with {seen[key]}; "
                                 "agents need distinct starts")
            seen[key] = f"agents.{i}.positions.{j}"
    for i, g in enumerate(groups):
        pts = np.asarray(g["positions"], float)
        dist = shapely.distance(polygon, shapely.points(pts))
        outside = np.flatnonzero(dist > 1e-9)
        if outside.size:
            j = int(outside[0])
            raise FieldError(f"agents.{i}.positions.{j}", f"{pts[j].tolist()} is outside the region "
                             f"(distance {dist[j]:.3g})")


def _build_density(section, region):
    try:
        return make_density(section, region)
    except DensitySpecError as exc:
        raise FieldError(exc.field, exc.message) from None


def _agent_specs(spec):
    specs, poses = [], []
    for gi, g in enumerate(spec.agents):
        gains = kind_gains(g.kind) if g.fmu is None else {}
        system = _system(g)
        if g.kind == UNICYCLE and g.fmu is None and spec.control.agent_models == "simulink":
            gains.update({k: v for k, v in SIMULINK_UNICYCLE.items() if k in gains})
        gains.update(g.gains)
        for j in range(g.count):
            x, y = map(float, g.positions[j])
            heading = float(g.headings[j]) if g.headings is not None else 0.0
            vx, vy = map(float, g.velocities[j]) if g.velocities is not None else (0.0, 0.0)
            params = dict(gains)
            if g.kind == UNICYCLE:
                params["controller"] = CONTROLLERS[g.controller]
            params.update(x0=x, y0=y, heading0=heading)
            if g.kind == DOUBLE_INTEGRATOR:
                params.update(vx0=vx, vy0=vy)
            params["solver_step"] = float(spec.timing.solver_step)
            fmu = Path(g.fmu) if g.fmu is not None else None
            specs.append(AgentSpec(id=len(specs), kind=g.kind, group=gi, fmu=fmu, parameters=params,
                                   mapping=g.mapping, system=system))
            poses.append([x, y, heading, vx, vy])
    return specs, np.array(poses, dtype=float).reshape(-1, 5)


def _system(g):
    """An AgentSpec's `system` of a group, or None."""
    if g.ssp is not None:
        return {"ssp": g.ssp, "coupling": g.coupling}
    if g.components is None:
        return None
    return {"components": [c.to_dict() for c in g.components],
            "connections": [c.to_dict() for c in g.connections], "coupling": g.coupling}


def default_name(file):
    """The run name of a scenario file without `name`: its file name without .yaml, with every
    character that is not file-name safe replaced by '_'."""
    name = re.sub(r"[^\w.+-]", "_", Path(file).stem).lstrip(".+-") or "scenario"
    return name[:schema.NAME_LENGTH]


def _resolve(data, file):
    """Raw YAML data -> (ScenarioFile, Region, warnings). Raises FieldError."""
    r = schema.check(data, schema.ScenarioFile)
    if not r["agents"]:
        raise FieldError("agents", "needs at least one agent group")
    r["name"] = r["name"] or default_name(file)
    warnings = _check_timing(r["timing"])
    region = build_region(r["region"])
    _check_density(r["density"])
    for i, g in enumerate(r["agents"]):
        _check_agent_group(g, i, r["control"]["agent_models"])
    _check_partition(r)
    total = sum(g["count"] for g in r["agents"])
    if total > MAX_AGENTS:
        raise FieldError("agents", f"{total} agents in all; hetcov runs at most {MAX_AGENTS}")
    if r["adaptive"] is not None and r["adaptive"]["enabled"]:
        warnings += _check_adaptive(r["adaptive"], r["density"], region.area)
    if r["nonconvex"] is not None:
        heur = r["nonconvex"]["heuristic"]
        if heur is True:
            r["nonconvex"]["heuristic"] = schema.check({}, schema.Heuristic, "nonconvex.heuristic")
        elif heur is False:
            r["nonconvex"]["heuristic"] = None
    _check_transport(r["transport"])
    _check_network(r, region)
    _check_pace(r)
    r["output"]["dir"] = str(user_path(r["output"]["dir"] or f"runs/{r['name']}"))
    _place(r["agents"], region.polygon)
    _check_inside(r["agents"], region.polygon)
    return schema.ScenarioFile.build(r), region, tuple(warnings)


def region_and_density(resolved, file):
    """Region and density of an already resolved scenario (a run directory's scenario.yaml), without
    the agent checks: enough to draw a run whose FMUs are not on this machine."""
    try:
        region_data = schema.check(resolved.get("region") or {}, schema.Region, "region")
        region = build_region(region_data)
        density_data = schema.check(resolved.get("density") or {}, schema.Density, "density")
        _check_density(density_data)
        return region, _build_density(schema.Density.build(density_data), region)
    except FieldError as exc:
        raise ScenarioError(file, exc.field, exc.message) from None


def load_scenario(path, overrides=(), output_dir=None, text=None):
    """Read, override, validate and build a scenario. Raises ScenarioError on any bad input; the
    warnings (non-fatal) are in `Scenario.warnings` for the caller to show. `output_dir` (the
    command line's --out) replaces output.dir. Every path is relative to the current directory
    and recorded absolute. `text`, when given, is the file's content (read elsewhere, e.g. on
    another machine); `path` then only names it."""
    path = Path(path)
    data = read_yaml(path, text)
    try:
        for text in overrides:
            apply_override(data, text)
        if output_dir is not None:
            output = data.get("output")
            if output is None or isinstance(output, dict):
                data["output"] = dict(output or {}, dir=str(output_dir))
        spec, region, warnings = _resolve(data, path)
        density = _build_density(spec.density, region)
    except FieldError as exc:
        raise ScenarioError(path, exc.field, exc.message) from None
    agents, poses = _agent_specs(spec)
    return Scenario(name=spec.name, source=path, spec=spec, region=region, density=density,
                    agents=agents, initial_poses=poses, warnings=warnings)
