"""`hetcov fmus inspect FILE.fmu`: what an FMU offers, and a proposed mapping skeleton for a scenario.

The skeleton is a guess from variable names, units and causalities; every line needs a human look.
"""

import re
import zipfile
from pathlib import Path

from hetcov.agents.mapping import (INPUTS, MappingError, _is_real, _settable_start, binary_name,
                                   read_description)
from hetcov.errors import HetcovError

_NULL = {"mass": "null: not sent", "heading": "null: held at heading0",
         "vx": "null: backward difference of x", "vy": "null: backward difference of y",
         "k": "null: the FMU's own gain", "heading0": "null: the FMU's own start heading"}
_LABEL = {"cs": "Co-Simulation", "me": "Model Exchange"}

# contract name -> (token sets that must all appear, one set per alternative), best first
_PATTERNS = {
    "x_ref": [{"x", "ref"}, {"x", "target"}, {"x", "goal"}, {"x", "sp"}, {"x", "set"}, {"x", "cmd"},
              {"x", "des"}, {"e", "target"}, {"east", "target"}, {"x"}, {"e"}, {"east"}],
    "y_ref": [{"y", "ref"}, {"y", "target"}, {"y", "goal"}, {"y", "sp"}, {"y", "set"}, {"y", "cmd"},
              {"y", "des"}, {"n", "target"}, {"north", "target"}, {"y"}, {"n"}, {"north"}],
    "mass": [{"mass"}, {"m"}, {"weight"}],
    "x": [{"x"}, {"pos", "x"}, {"east"}, {"e"}, {"px"}],
    "y": [{"y"}, {"pos", "y"}, {"north"}, {"n"}, {"py"}],
    "heading": [{"heading"}, {"yaw"}, {"psi"}, {"theta"}, {"phi"}, {"course"}],
    "vx": [{"vx"}, {"v", "x"}, {"vel", "x"}, {"vel", "e"}, {"der", "x"}, {"dx"}],
    "vy": [{"vy"}, {"v", "y"}, {"vel", "y"}, {"vel", "n"}, {"der", "y"}, {"dy"}],
    "k": [{"k"}, {"gain"}, {"kp"}, {"k", "p"}],
    "x0": [{"x0"}, {"x", "0"}, {"px0"}, {"x", "start"}, {"x", "init"}, {"e0"}, {"east", "0"}],
    "y0": [{"y0"}, {"y", "0"}, {"py0"}, {"y", "start"}, {"y", "init"}, {"n0"}, {"north", "0"}],
    "heading0": [{"heading0"}, {"heading", "0"}, {"psi0"}, {"yaw0"}, {"theta0"}, {"phi0"}],
}


def _tokens(name):
    parts = re.sub(r"([a-z])([A-Z])", r"\1_\2", name)
    tokens = {t for t in re.split(r"[^A-Za-z0-9]+", parts.lower()) if t}
    for t in list(tokens):
        m = re.fullmatch(r"([a-z]+)(\d+)", t)
        if m:
            tokens |= {m.group(1), m.group(2)}
        if len(t) == 2 and t[1] in "xyen":             # px, tx, vx, dy, ...
            tokens |= {t[0], t[1]}
    return tokens


def _guess(contract, candidates, taken):
    for alternative in _PATTERNS.get(contract, [{contract}]):
        for var in candidates:
            if var.name not in taken and alternative <= _tokens(var.name):
                return var
    return None


def _is_degrees(var):
    unit = (getattr(var, "unit", None) or getattr(var, "displayUnit", None)
            or getattr(getattr(var, "declaredType", None), "unit", None) or "")
    return unit.lower() in ("deg", "degree", "degrees") or "deg" in _tokens(var.name)


def propose_mapping(md, fmu_name="FILE.fmu"):
    """A YAML agent-group skeleton (text with comments) for this model description."""
    variables = list(md.modelVariables)
    reals = [v for v in variables if _is_real(v)]
    inputs = [v for v in reals if v.causality == "input"]
    outputs = ([v for v in reals if v.causality == "output"]
               + [v for v in reals if v.causality == "local"])
    params = [v for v in variables if v.causality == "parameter"]
    startable = [v for v in reals if _settable_start(v) and v.causality != "input"]
    interface = "co-simulation" if md.coSimulation is not None else "model-exchange"
    lines = ["agents:", "  - kind: single_integrator        # the kind whose outer law this agent follows",
             "    count: 1", f"    fmu: {fmu_name}", "    mapping:", f"      interface: {interface}"]

    taken, chosen = set(), {}

    def section(title, names, pool, required=(), with_scale=False, fallback=None):
        lines.append(f"      {title}:")
        for name in names:
            var = _guess(name, pool, taken)
            if var is None and fallback and fallback.get(name) in pool:
                var = fallback[name]             # a state output whose start value is settable
            if var is None:
                offer = ", ".join(v.name for v in pool if v.name not in taken) or "none"
                why = "required; pick one of" if name in required else f"{_NULL[name]}; candidates:"
                lines.append(f"        {name}: null" + " " * max(1, 14 - len(name)) + f"# {why} {offer}")
                continue
            taken.add(var.name)
            chosen[name] = var
            if with_scale and name in ("heading", "heading0") and _is_degrees(var):
                lines.append(f"        {name}: {{name: {var.name}, scale: deg}}")
            else:
                lines.append(f"        {name}: {var.name}")

    section("inputs", INPUTS, inputs, required=("x_ref", "y_ref"))
    section("outputs", ("x", "y", "heading", "vx", "vy"), outputs, required=("x", "y"), with_scale=True)
    gains = [v for v in params if v.type in ("Real", "Float64")]
    section("parameters", ("k",), gains)
    section("initial", ("x0", "y0", "heading0"), startable, required=("x0", "y0"), with_scale=True,
            fallback={"x0": chosen.get("x"), "y0": chosen.get("y"), "heading0": chosen.get("heading")})
    others = [v for v in params if v.name not in " ".join(lines).split()]
    if others:
        lines.append("      # set: {NAME: VALUE}   FMU parameters by their own names, e.g. "
                     + ", ".join(v.name for v in others[:6]))
    return "\n".join(line.rstrip() for line in lines) + "\n"


def _platforms(path):
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    return names, sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})


def describe(path):
    """The human-readable report: header, variable table, proposed mapping."""
    path = Path(path)
    md = read_description(path, field=str(path))
    names, platforms = _platforms(path)
    parts = [(i, p) for i, p in (("cs", md.coSimulation), ("me", md.modelExchange)) if p is not None]
    out = [f"{path.name}: FMI {md.fmiVersion}, model '{md.modelName}'"
           + (f", generated by {md.generationTool}" if md.generationTool else "")]
    for key, part in parts:
        binary = binary_name("3.0" if str(md.fmiVersion).startswith("3") else "2.0", part.modelIdentifier)
        ok = "binary for this machine: yes" if binary in names else f"binary for this machine: NO ({binary})"
        once = ", one instance per process" if getattr(part, "canBeInstantiatedOnlyOncePerProcess", False) else ""
        out.append(f"  interface {_LABEL[key]} (model identifier {part.modelIdentifier}); {ok}{once}")
    out.append(f"  platforms: {', '.join(platforms) or 'none'}"
               + ("; C sources included" if any(n.startswith("sources/") for n in names) else ""))
    if md.modelExchange is not None:
        out.append(f"  continuous states: {md.numberOfContinuousStates}, "
                   f"event indicators: {md.numberOfEventIndicators}")
    rows = [("name", "causality", "variability", "initial", "type", "start", "unit", "description")]
    for v in md.modelVariables:
        unit = getattr(v, "unit", None) or getattr(getattr(v, "declaredType", None), "unit", None) or ""
        rows.append((v.name, v.causality or "", v.variability or "", v.initial or "", v.type,
                     "" if v.start is None else str(v.start), unit, v.description or ""))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    out.append(f"  variables ({len(rows) - 1}):")
    for r in rows:
        out.append("    " + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
    out.append("")
    out.append("proposed scenario agent group (a guess from names and units: check every line):")
    out.append(propose_mapping(md, path.as_posix()).rstrip())     # paths are relative to the current directory
    return "\n".join(out) + "\n"


def add_inspect_parser(fmus_subparsers):
    """Register `inspect` under `hetcov fmus`."""
    p = fmus_subparsers.add_parser("inspect", help="list an FMU's variables and propose a mapping")
    p.add_argument("fmu", type=Path, metavar="FILE.fmu")
    p.add_argument("--mapping-only", action="store_true",
                   help="print only the proposed agent group (YAML)")
    p.set_defaults(func=main)
    return p


def main(args):
    path = Path(args.fmu)
    try:
        if args.mapping_only:
            print(propose_mapping(read_description(path, field=str(path)), path.as_posix()), end="")
        else:
            print(describe(path), end="")
    except MappingError as exc:
        raise HetcovError(exc.message if exc.field == str(path) else str(exc)) from None
    except zipfile.BadZipFile:
        raise HetcovError(f"{path}: not an FMU (not a zip file)") from None
    return 0
