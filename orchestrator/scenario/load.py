"""scenario.yaml -> Scenario: parse, apply `--set` overrides, validate every field, place agents.

Every bad input raises ScenarioError(file, field, message) before anything runs; the CLI prints it
as one line and exits 2. Field paths use the `--set` syntax: `agents.0.count`, `timing.comm_step`.
"""

import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
import yaml

from hetcov.errors import ScenarioError
from hetcov.contracts import AgentSpec

from . import schema
from .placement import random_positions

OVERRIDE_HELP = "expected KEY.PATH=VALUE, e.g. timing.stop_time=20 or agents.0.count=3"


@dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    source: Path
    region: object                 # orchestrator.geometry.region.Region
    density: object                # orchestrator.density.Density
    agents: list                   # [AgentSpec]
    initial_poses: np.ndarray      # (n, 5) x, y, heading, vx, vy
    timing: dict
    control: dict
    adaptive: dict | None
    nonconvex: dict | None
    transport: dict
    output_dir: Path
    resolved: dict                 # the fully defaulted scenario, written to the run directory
    warnings: tuple = field(default=())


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


def parse_yaml(text):
    return yaml.load(text, Loader=_StrictLoader)


def _yaml_error(file, exc):
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
    return ScenarioError(file, where, f"YAML syntax error: {problem}")


def read_yaml(path):
    path = Path(path)
    if not path.exists():
        raise ScenarioError(path, None, "no such file")
    if path.is_dir():
        raise ScenarioError(path, None, "is a directory, expected a scenario YAML file")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(path, None, f"cannot read: {exc}") from None
    try:
        data = parse_yaml(text)
    except yaml.YAMLError as exc:
        raise _yaml_error(path, exc) from None
    if data is None:
        raise ScenarioError(path, None, "is empty; expected a mapping with at least 'agents'")
    if not isinstance(data, dict):
        raise ScenarioError(path, None, f"expected a mapping at the top level, got {schema.describe(data)}")
    return data


# ---- --set overrides -----------------------------------------------------------------------------
def apply_override(data, text, file):
    if "=" not in text:
        raise ScenarioError(file, f"--set {text}", OVERRIDE_HELP)
    key, raw = text.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not key or any(not p for p in parts):
        raise ScenarioError(file, f"--set {text}", OVERRIDE_HELP)
    try:
        value = parse_yaml(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ScenarioError(file, f"--set {key}", f"value is not valid YAML: {raw!r}") from None
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = ".".join(parts[:i + 1])
        if isinstance(node, list):
            if not part.lstrip("-").isdigit():
                raise ScenarioError(file, f"--set {here}", f"'{'.'.join(parts[:i]) }' is a list; expected an index")
            idx = int(part)
            if not -len(node) <= idx < len(node):
                raise ScenarioError(file, f"--set {here}", f"index {idx} out of range (list has {len(node)} items)")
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
            raise ScenarioError(file, f"--set {here}", f"'{prev}' is {schema.describe(node)}, not a mapping or list")
    return data


# ---- validation of values the tables cannot express --------------------------------------------
class _Err:
    def __init__(self, file):
        self.file = file

    def __call__(self, path, message):
        raise ScenarioError(self.file, path, message)


def _check_timing(t, err, warnings):
    h = t["comm_step"]
    ratio = t["outer_period"] / h
    steps = round(ratio)
    if steps < 1 or abs(ratio - steps) > 1e-9 * max(1.0, ratio):
        err("timing.outer_period", f"must be a whole multiple of timing.comm_step ({h:g}), "
            f"got {t['outer_period']:g} ({ratio:.6g} steps)")
    s = t["solver_step"]
    sub = h / s
    if abs(sub - round(sub)) > 1e-9 * max(1.0, sub) or round(sub) < 1:
        warnings.append(f"timing.solver_step: {s:g} does not divide timing.comm_step ({h:g}); "
                        f"the FMUs end each communication step with a shorter solver step")


def _reason(geom):
    """shapely's 'Self-intersection[5 5]' -> 'self-intersection at (5, 5)'."""
    text = shapely.is_valid_reason(geom)
    text = re.sub(r"\[(\S+) (\S+)\]", r" at (\1, \2)", text)
    return text[:1].lower() + text[1:]


def region_polygon(spec, err):
    """The shapely polygon of the region section (validated), and the arguments for Region."""
    preset, exterior = spec["preset"], spec["exterior"]
    if preset is not None and exterior is not None:
        err("region", "give either 'preset' or 'exterior' (with optional 'holes'), not both")
    if preset is None and exterior is None:
        if spec["holes"]:
            err("region.holes", "holes need an 'exterior'")
        spec["preset"] = "square"
        return None
    if preset is not None:
        if spec["holes"]:
            err("region.holes", "holes need an 'exterior', not a preset")
        return None
    if len(exterior) < 3:
        err("region.exterior", f"a polygon needs at least 3 vertices, got {len(exterior)}")
    holes = []
    for i, hole in enumerate(spec["holes"]):
        where = f"region.holes.{i}"
        if not schema._is("points", hole):
            err(where, f"expected a list of [x, y] points, got {schema.describe(hole)}")
        if len(hole) < 3:
            err(where, f"a hole needs at least 3 vertices, got {len(hole)}")
        holes.append(hole)
    shell = shapely.Polygon(exterior)
    if not shell.is_valid:
        err("region.exterior", f"polygon is not simple: {_reason(shell)}")
    if shell.area <= 0:
        err("region.exterior", "polygon has zero area")
    for i, hole in enumerate(holes):
        ring = shapely.Polygon(hole)
        if not ring.is_valid or ring.area <= 0:
            err(f"region.holes.{i}", f"hole is not a simple polygon: {_reason(ring)}")
    poly = shapely.Polygon(exterior, holes)
    if not poly.is_valid:
        err("region.holes", f"holes do not fit inside the exterior: {_reason(poly)}")
    return poly


def _check_density(d, err):
    """Validate the density section and drop the keys its kind does not use."""
    kind = d["kind"]
    used = schema.DENSITY_KIND_KEYS[kind]
    for key in set(schema.DENSITY) - {"kind", "normalise"}:
        if key not in used:
            if d[key] is not None and not (key == "constant" and d[key] == 0.0):
                err(f"density.{key}", f"not used by density kind '{kind}'")
            del d[key]
    if kind == "uniform" and d["value"] is None:
        d["value"] = 1.0
    if kind == "gaussian_mixture":
        if not d["components"]:
            err("density.components", "a gaussian_mixture needs at least one component")
        for i, c in enumerate(d["components"]):
            where = f"density.components.{i}"
            if (c["sigma"] is None) == (c["cov"] is None):
                err(where, "give exactly one of 'sigma' or 'cov'")
            if c["cov"] is not None:
                cov = np.asarray(c["cov"], dtype=object)
                ok = cov.shape == (2, 2) and all(schema.is_number(v) for v in cov.ravel())
                if not ok:
                    err(f"{where}.cov", f"expected a 2x2 matrix [[a, b], [b, c]], got {schema.describe(c['cov'])}")
                cov = cov.astype(float)
                if abs(cov[0, 1] - cov[1, 0]) > 1e-12 * max(1.0, abs(cov).max()):
                    err(f"{where}.cov", "must be symmetric")
                if np.linalg.eigvalsh(cov).min() <= 0:
                    err(f"{where}.cov", "must be positive definite")
        if sum(c["weight"] for c in d["components"]) <= 0:
            err("density.components", "the weights sum to zero")
        d["components"] = [{k: v for k, v in c.items() if v is not None} for c in d["components"]]
    elif kind == "basis":
        for key in ("centers", "sigma", "weights"):
            if d[key] is None:
                err(f"density.{key}", "is required for density kind 'basis'")
        if not d["centers"]:
            err("density.centers", "needs at least one center")
        for i, w in enumerate(d["weights"]):
            if not schema.is_number(w) or w < 0:
                err(f"density.weights.{i}", f"expected a non-negative number, got {schema.describe(w)}")
        if len(d["weights"]) != len(d["centers"]):
            err("density.weights", f"has {len(d['weights'])} entries for {len(d['centers'])} centers")
        if sum(d["weights"]) + d["constant"] <= 0:
            err("density.weights", "the density is zero everywhere")


def _check_gains(g, spec_kind, own_fmu, path, err):
    allowed = schema.KIND_GAINS[spec_kind]
    out = {}
    for key, value in g.items():
        where = f"{path}.{key}"
        if own_fmu and key not in allowed:
            others = [k for k, v in schema.KIND_GAINS.items() if key in v]
            hint = f" (it is a {others[0]} gain)" if others else schema.suggest(key, allowed)
            err(where, f"not a gain of {spec_kind}; expected one of {', '.join(allowed)}{hint}")
        if not schema.is_number(value):
            err(where, f"expected a number, got {schema.describe(value)}")
        if value < 0 or (value == 0 and key in ("k", "k1", "gamma", "omega_max")):
            err(where, f"must be {'positive' if key in ('k', 'k1', 'gamma', 'omega_max') else 'non-negative'}, got {value}")
        out[key] = float(value)
    return out


def _check_agent_group(g, i, err, base_dir):
    path = f"agents.{i}"
    kind = g["kind"]
    if g["positions"] is not None:
        if g["count"] is None:
            g["count"] = len(g["positions"])
        elif g["count"] != len(g["positions"]):
            err(f"{path}.positions", f"has {len(g['positions'])} positions for count {g['count']}")
        if g["placement"] is not None:
            err(f"{path}.placement", "give either 'positions' or 'placement', not both")
        if not g["positions"]:
            err(f"{path}.positions", "is empty")
    else:
        if g["count"] is None:
            err(f"{path}.count", "is required when no 'positions' are given")
        if g["placement"] is None:
            g["placement"] = schema.check({"random": {}}, schema.PLACEMENT, f"{path}.placement", err)
    n = g["count"]
    if g["headings"] is not None:
        if len(g["headings"]) != n:
            err(f"{path}.headings", f"has {len(g['headings'])} entries for count {n}")
        for j, h in enumerate(g["headings"]):
            if not schema.is_number(h):
                err(f"{path}.headings.{j}", f"expected a number (rad), got {schema.describe(h)}")
    if g["velocities"] is not None:
        if kind != "double_integrator":
            err(f"{path}.velocities", f"initial velocities are for double_integrator agents, not {kind}")
        if len(g["velocities"]) != n:
            err(f"{path}.velocities", f"has {len(g['velocities'])} entries for count {n}")
    if g["controller"] is not None and kind != "unicycle":
        err(f"{path}.controller", f"only unicycle agents have an inner-controller choice, not {kind}")
    if kind == "unicycle" and g["controller"] is None:
        g["controller"] = "polar"
    if g["mapping"] is not None and g["fmu"] is None:
        err(f"{path}.mapping", "a variable mapping needs 'fmu' (the external FMU it maps)")
    if g["fmu"] is not None:
        fmu = Path(g["fmu"]).expanduser()
        fmu = fmu if fmu.is_absolute() else (base_dir / fmu)
        if not fmu.is_file():
            err(f"{path}.fmu", f"no such file: {fmu}")
        g["fmu"] = str(fmu.resolve())
    g["gains"] = _check_gains(g["gains"], kind, g["fmu"] is None, f"{path}.gains", err)


def _place(groups, polygon, err):
    """Positions of every group: explicit ones, then seeded random placement for the others."""
    explicit = [np.asarray(g["positions"], float) for g in groups if g["positions"] is not None]
    taken = np.concatenate(explicit) if explicit else np.empty((0, 2))
    for i, g in enumerate(groups):
        if g["positions"] is not None:
            continue
        r = g["placement"]["random"]
        pts = random_positions(polygon, g["count"], r["seed"], r["min_spacing"], r["margin"], taken)
        if pts is None:
            err(f"agents.{i}.placement.random", f"cannot place {g['count']} agents {r['min_spacing']:g} apart "
                f"and {r['margin']:g} from the boundary; lower min_spacing or margin")
        g["positions"] = pts.round(12).tolist()
        taken = np.concatenate([taken, pts])


def _check_inside(groups, polygon, err):
    seen = {}
    for i, g in enumerate(groups):
        for j, p in enumerate(g["positions"]):
            key = (float(p[0]), float(p[1]))
            if key in seen:
                err(f"agents.{i}.positions.{j}", f"{list(key)} coincides with {seen[key]}; agents need distinct starts")
            seen[key] = f"agents.{i}.positions.{j}"
    for i, g in enumerate(groups):
        pts = np.asarray(g["positions"], float)
        dist = shapely.distance(polygon, shapely.points(pts))
        outside = np.flatnonzero(dist > 1e-9)
        if outside.size:
            j = int(outside[0])
            err(f"agents.{i}.positions.{j}", f"{pts[j].tolist()} is outside the region "
                f"(distance {dist[j]:.3g})")


# ---- build ---------------------------------------------------------------------------------------
def build_region(spec, err):
    from hetcov.geometry.region import Region
    try:
        if spec.get("preset") is not None or spec.get("exterior") is None:
            return Region.from_preset(spec.get("preset") or "square")
        return Region.from_vertices(spec["exterior"], spec.get("holes") or ())
    except ScenarioError:
        raise
    except Exception as exc:
        err("region", str(exc))


def build_density(spec, region, err):
    from hetcov.density import make_density
    from hetcov.density.factory import DensitySpecError
    spec = {k: v for k, v in spec.items() if v is not None}        # null = not given
    if isinstance(spec.get("components"), list):
        spec["components"] = [{k: v for k, v in c.items() if v is not None} if isinstance(c, dict) else c
                              for c in spec["components"]]
    try:
        return make_density(spec, region)
    except ScenarioError:
        raise
    except DensitySpecError as exc:
        err(exc.field, exc.message)
    except Exception as exc:
        err(getattr(exc, "field", "density"), getattr(exc, "message", str(exc)))


def _agent_specs(groups, timing):
    specs, poses = [], []
    for gi, g in enumerate(groups):
        kind = g["kind"]
        gains = {k: schema.GAIN_DEFAULTS[k] for k in schema.KIND_GAINS[kind]} if g["fmu"] is None else {}
        gains.update(g["gains"])
        for j in range(g["count"]):
            x, y = map(float, g["positions"][j])
            heading = float(g["headings"][j]) if g["headings"] is not None else 0.0
            vx, vy = map(float, g["velocities"][j]) if g["velocities"] is not None else (0.0, 0.0)
            params = dict(gains)
            if kind == "unicycle":
                params["controller"] = schema.CONTROLLERS[g["controller"]]
            params.update(x0=x, y0=y, heading0=heading)
            if kind == "double_integrator":
                params.update(vx0=vx, vy0=vy)
            params["solver_step"] = float(timing["solver_step"])
            fmu = Path(g["fmu"]) if g["fmu"] is not None else None
            specs.append(AgentSpec(id=len(specs), kind=kind, group=gi, fmu=fmu, parameters=params,
                                   mapping=g["mapping"]))
            poses.append([x, y, heading, vx, vy])
    return specs, np.array(poses, dtype=float).reshape(-1, 5)


def validate(data, file):
    """The raw YAML mapping -> (resolved dict, shapely polygon or None, warnings). Raises ScenarioError."""
    file = Path(file)
    err = _Err(file)
    warnings = []
    r = schema.check(data, schema.TOP, "", err)
    if not r["agents"]:
        err("agents", "needs at least one agent group")
    r["name"] = r["name"] or file.stem
    _check_timing(r["timing"], err, warnings)
    polygon = region_polygon(r["region"], err)
    _check_density(r["density"], err)
    for i, g in enumerate(r["agents"]):
        _check_agent_group(g, i, err, file.parent)
    if r["adaptive"] is not None and r["adaptive"]["enabled"] and r["density"]["kind"] != "basis":
        err("adaptive", "needs density.kind: basis (the estimated parameters are the basis weights)")
    if r["nonconvex"] is not None:
        heur = r["nonconvex"]["heuristic"]
        if heur is True:
            r["nonconvex"]["heuristic"] = schema.check({}, schema.HEURISTIC, "nonconvex.heuristic", err)
        elif heur is False:
            r["nonconvex"]["heuristic"] = None
    if r["transport"]["config"] is not None:
        cfg = Path(r["transport"]["config"]).expanduser()
        cfg = cfg if cfg.is_absolute() else file.parent / cfg
        if not cfg.is_file():
            err("transport.config", f"no such file: {cfg}")
        r["transport"]["config"] = str(cfg.resolve())
    r["output"]["dir"] = r["output"]["dir"] or f"runs/{r['name']}"
    return r, polygon, warnings


def region_and_density(resolved, file):
    """Region and density of an already resolved scenario (a run directory's scenario.yaml), without
    the agent checks: enough to draw a run whose FMUs are not on this machine."""
    err = _Err(file)
    region = build_region(resolved["region"], err)
    return region, build_density(resolved["density"], region, err)


def load_scenario(path, overrides=()):
    """Read, override, validate and build a scenario. Raises ScenarioError on any bad input."""
    path = Path(path)
    data = read_yaml(path)
    for text in overrides:
        apply_override(data, text, path)
    resolved, polygon, warnings = validate(data, path)
    err = _Err(path)
    region = build_region(resolved["region"], err)
    polygon = region.polygon if polygon is None else polygon
    _place(resolved["agents"], polygon, err)
    _check_inside(resolved["agents"], polygon, err)
    for g in resolved["agents"]:
        g["placement"] = None
    density = build_density(resolved["density"], region, err)
    agents, poses = _agent_specs(resolved["agents"], resolved["timing"])
    for w in warnings:
        print(f"hetcov: warning: {path}: {w}", file=sys.stderr)
    return Scenario(name=resolved["name"], source=path, region=region, density=density, agents=agents,
                    initial_poses=poses, timing=resolved["timing"], control=resolved["control"],
                    adaptive=resolved["adaptive"], nonconvex=resolved["nonconvex"],
                    transport=resolved["transport"], output_dir=Path(resolved["output"]["dir"]),
                    resolved=resolved, warnings=tuple(warnings))
