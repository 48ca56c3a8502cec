"""Variable mapping of a user's FMU onto the agent contract (hetcov.contracts): parse a scenario's
`mapping:` block and check it against the FMU's model description, giving a `Binding` that FmuAgent
executes. The check of a whole agent before a run is hetcov.agents.check.

Mapping YAML (every section optional; a contract name not mentioned maps to the FMU variable of the
same name when there is one; `null` says "the FMU has none"):

    mapping:
      interface: co-simulation | model-exchange     # default: co-simulation when the FMU has it
      solver_step: 0.01                             # model exchange: RK4 step (default: solver_step
                                                    #   parameter of the group, else 0.01)
      inputs:     {x_ref: u_x, y_ref: u_y, mass: null}
      outputs:    {x: pos_x, y: pos_y, heading: {name: psi_deg, scale: deg}, vx: null, vy: null}
      parameters: {k: gain}                         # contract gains -> FMU parameters
      initial:    {x0: px0, y0: py0, heading0: {name: psi0_deg, scale: deg}}
      set:        {drag: 0.1, use_limits: true}     # FMU variables by their own names, fixed values

A variable entry is a name or {name, scale, offset}; for every variable, in every direction,
    contract value = scale * FMU value + offset
(scale `deg` = pi/180: an FMU heading in degrees; offset: the FMU's origin in world coordinates).
Inputs, parameters and initial values are converted the other way, (value - offset) / scale.

Required: x_ref, y_ref, x, y, and x0/y0 (unless mapped to null: then the FMU's own start position is
used). Missing heading is held at heading0 (0 by default); missing vx/vy are backward differences of
the positions over each communication step; both are listed in `Binding.derived`.
"""

import difflib
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
from fmpy import read_model_description

from hetcov.contracts import GAINS as STRICT_GAINS      # a gain the group sets must land
from hetcov.contracts import INITIAL, INPUTS, OUTPUTS, PARAMETERS as GAINS
from hetcov.errors import HetcovError

REQUIRED = ("x_ref", "y_ref", "x", "y")
SECTIONS = ("interface", "solver_step", "inputs", "outputs", "parameters", "initial", "set")
INTERFACES = {"co-simulation": "cs", "cosimulation": "cs", "cs": "cs",
              "model-exchange": "me", "modelexchange": "me", "me": "me"}
SCALE_NAMES = {"deg": math.pi / 180.0, "rad": 1.0}

REAL_TYPES = {"Real", "Float64"}
INT_TYPES = {"Integer", "Enumeration", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
             "Int64", "UInt64"}


class MappingError(HetcovError):
    """A mapping that does not fit its FMU; `field` is the mapping path (e.g. outputs.x)."""

    def __init__(self, field, message):
        self.field, self.message = field, message
        super().__init__(f"{field}: {message}" if field else message)


@dataclass(frozen=True)
class Link:
    """One contract quantity bound to one FMU variable: contract = scale * fmu + offset."""
    contract: str
    name: str
    scale: float = 1.0
    offset: float = 0.0

    def to_fmu(self, value):
        return (value - self.offset) / self.scale


@dataclass
class Mapping:
    """A parsed mapping block, not yet checked against an FMU. A contract name absent from a section
    means "same name if the FMU has it"; present with None means "the FMU has none"."""
    interface: str | None = None
    solver_step: float | None = None
    inputs: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    parameters: dict = field(default_factory=dict)
    initial: dict = field(default_factory=dict)
    set: dict = field(default_factory=dict)


@dataclass
class Binding:
    """A mapping resolved against a model description: what FmuAgent sets, gets and derives."""
    fmi_version: str                       # "2.0" | "3.0"
    interface: str                         # "cs" | "me"
    model_identifier: str
    inputs: list                           # [Link] for the contract inputs the FMU takes
    outputs: list                          # [(index in OUTPUTS, Link)]
    starts: list                           # [(variable, value in FMU units)] set before initialisation
    derived: list                          # contract outputs hetcov derives, e.g. ["vx", "vy"]
    ignored: list                          # contract parameters the FMU has no place for
    solver_step: float | None              # model exchange step
    only_once_per_process: bool = False


def _number(value, field):
    if isinstance(value, str) and value in SCALE_NAMES:
        return SCALE_NAMES[value]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MappingError(field, f"expected a finite number, got {value!r}")
    return float(value)


def _link(contract, entry, field):
    if entry is None:
        return None
    if isinstance(entry, str):
        return Link(contract, entry)
    if isinstance(entry, dict):
        unknown = set(entry) - {"name", "scale", "offset"}
        if unknown:
            raise MappingError(field, f"unknown key '{sorted(unknown)[0]}' (expected name, scale, offset)")
        if not isinstance(entry.get("name"), str):
            raise MappingError(field, "needs 'name: <FMU variable>'")
        scale = _number(entry.get("scale", 1.0), f"{field}.scale")
        if scale == 0.0:
            raise MappingError(f"{field}.scale", "must not be 0")
        return Link(contract, entry["name"], scale, _number(entry.get("offset", 0.0), f"{field}.offset"))
    raise MappingError(field, f"expected an FMU variable name or {{name, scale, offset}}, got {entry!r}")


def _section(raw, key, allowed):
    block = raw.get(key) or {}
    if not isinstance(block, dict):
        raise MappingError(key, f"expected a mapping of {', '.join(allowed)} to FMU variables")
    links = {}
    for contract, entry in block.items():
        if contract not in allowed:
            raise MappingError(f"{key}.{contract}", f"not a contract name (expected one of {', '.join(allowed)})")
        links[contract] = _link(contract, entry, f"{key}.{contract}")
    return links


def parse_mapping(raw):
    """Structural check of a `mapping:` block (None or {} = contract names throughout)."""
    if raw is None:
        return Mapping()
    if not isinstance(raw, dict):
        raise MappingError("", f"expected a mapping block (sections {', '.join(SECTIONS)}), got {raw!r}")
    unknown = [k for k in raw if k not in SECTIONS]
    if unknown:
        raise MappingError(unknown[0], f"unknown section (expected {', '.join(SECTIONS)})")
    interface = raw.get("interface")
    if interface is not None:
        if str(interface).lower() not in INTERFACES:
            raise MappingError("interface", f"expected co-simulation or model-exchange, got {interface!r}")
        interface = INTERFACES[str(interface).lower()]
    step = raw.get("solver_step")
    if step is not None:
        step = _number(step, "solver_step")
        if step <= 0:
            raise MappingError("solver_step", "must be positive")
    values = raw.get("set") or {}
    if not isinstance(values, dict) or not all(isinstance(k, str) for k in values):
        raise MappingError("set", "expected {FMU variable: value}")
    for name, value in values.items():
        if not isinstance(value, (bool, int, float, str)):
            raise MappingError(f"set.{name}", f"expected a number, boolean or string, got {value!r}")
    return Mapping(interface=interface, solver_step=step,
                   inputs=_section(raw, "inputs", INPUTS),
                   outputs=_section(raw, "outputs", OUTPUTS),
                   parameters=_section(raw, "parameters", GAINS),
                   initial=_section(raw, "initial", INITIAL),
                   set=dict(values))


# --- checking against the model description -------------------------------------------------------

def _names(variables, pred):
    return [v.name for v in variables.values() if pred(v)]


def _offer(names, wanted=None, limit=12):
    if not names:
        return "none"
    close = difflib.get_close_matches(wanted, names, n=1, cutoff=0.6) if wanted else []
    shown = ", ".join(names[:limit]) + (f", ... ({len(names)} in all)" if len(names) > limit else "")
    return (f"did you mean '{close[0]}'? it offers " if close else "it offers ") + shown


def _is_real(var):
    return var.type in REAL_TYPES and not var.dimensions


def _settable_start(var):
    """A variable whose start value may be set before initialisation (FMI 2.0/3.0: initial exact or
    approx, not constant): parameters, inputs, and states with an exact/approx start."""
    return var.variability != "constant" and (
        var.causality in ("parameter", "input") or var.initial in ("exact", "approx"))


def _lookup(variables, link, field, causality):
    var = variables.get(link.name)
    if var is None:
        names = _names(variables, lambda v: v.causality == causality)
        close = difflib.get_close_matches(link.name, list(variables), n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise MappingError(field, f"no variable '{link.name}' in the FMU; {hint}its {causality}s: "
                           + (", ".join(names) or "none"))
    return var


def _check_input(variables, link, field):
    var = _lookup(variables, link, field, "input")
    if var.causality != "input":
        raise MappingError(field, f"'{var.name}' has causality {var.causality}, needs input; "
                           + _offer(_names(variables, lambda v: v.causality == "input")))
    if not _is_real(var):
        raise MappingError(field, f"'{var.name}' is {var.type}, needs a scalar Real/Float64; "
                           + _offer(_names(variables, lambda v: v.causality == "input" and _is_real(v))))
    return var


def _check_output(variables, link, field):
    var = _lookup(variables, link, field, "output")
    if var.causality not in ("output", "local"):
        raise MappingError(field, f"'{var.name}' has causality {var.causality}, needs output; "
                           + _offer(_names(variables, lambda v: v.causality == "output")))
    if not _is_real(var):
        raise MappingError(field, f"'{var.name}' is {var.type}, needs a scalar Real/Float64; "
                           + _offer(_names(variables, lambda v: v.causality == "output" and _is_real(v))))
    return var


def check_start(variables, link_or_name, value, field):
    """(variable, value in its type) of a start value to set before initialisation; raises MappingError."""
    name = link_or_name.name if isinstance(link_or_name, Link) else link_or_name
    var = variables.get(name)
    if var is None:
        raise MappingError(field, f"no variable '{name}' in the FMU; "
                           + _offer(_names(variables, _settable_start), name))
    if not _settable_start(var):
        raise MappingError(field, f"'{name}' (causality {var.causality}, variability {var.variability}, "
                           f"initial {var.initial}) cannot be set before the run; "
                           + _offer(_names(variables, _settable_start)))
    if var.dimensions:
        raise MappingError(field, f"'{name}' is an array; hetcov sets scalars only")
    if isinstance(link_or_name, Link):
        if var.type not in REAL_TYPES | INT_TYPES:
            raise MappingError(field, f"'{name}' is {var.type}, needs a number")
        value = link_or_name.to_fmu(float(value))
    if var.type in REAL_TYPES:
        if isinstance(value, (bool, str)):
            raise MappingError(field, f"'{name}' is {var.type}; {value!r} is not a number")
        return var, float(value)
    if var.type in INT_TYPES:
        if isinstance(value, (bool, str)) or float(value) != int(value):
            raise MappingError(field, f"'{name}' is {var.type}; {value!r} is not an integer")
        return var, int(value)
    if var.type == "Boolean":
        if not isinstance(value, (bool, int)) or isinstance(value, int) and value not in (0, 1):
            raise MappingError(field, f"'{name}' is Boolean; {value!r} is not true/false")
        return var, bool(value)
    if var.type == "String":
        return var, str(value)
    raise MappingError(field, f"'{name}' has type {var.type}, which hetcov cannot set")


def _resolve_section(section, contract_names, variables):
    """Explicit links plus same-name defaults; None where the FMU has none."""
    out = {}
    for name in contract_names:
        if name in section:
            out[name] = section[name]
        elif name in variables:
            out[name] = Link(name, name)
        else:
            out[name] = None
    return out


def resolve(mapping, md, parameters, interface_hint=None):
    """Check a parsed Mapping against a model description and the group's contract parameters."""
    if not isinstance(mapping, Mapping):
        mapping = parse_mapping(mapping)
    version = str(md.fmiVersion)
    if version.split(".")[0] not in ("2", "3"):
        raise MappingError("fmu", f"FMI {version} is not supported (FMI 2.0 and 3.0 are)")
    version = "3.0" if version.startswith("3") else "2.0"
    offered = [i for i, part in (("cs", md.coSimulation), ("me", md.modelExchange)) if part is not None]
    label = {"cs": "Co-Simulation", "me": "Model Exchange"}
    if not offered:
        raise MappingError("fmu", "the FMU has neither a Co-Simulation nor a Model Exchange interface")
    interface = mapping.interface or interface_hint or offered[0]
    if interface not in offered:
        raise MappingError("interface", f"the FMU has no {label[interface]} interface; it offers "
                           + " and ".join(label[i] for i in offered))
    part = md.coSimulation if interface == "cs" else md.modelExchange
    variables = {v.name: v for v in md.modelVariables}

    inputs = []
    for name, link in _resolve_section(mapping.inputs, INPUTS, variables).items():
        if link is None:
            if name in REQUIRED:
                raise MappingError(f"inputs.{name}", "required; " + _offer(
                    _names(variables, lambda v: v.causality == "input")))
            continue
        _check_input(variables, link, f"inputs.{name}")
        inputs.append(link)

    outputs, derived = [], []
    for index, (name, link) in enumerate(_resolve_section(mapping.outputs, OUTPUTS, variables).items()):
        if link is None:
            if name in REQUIRED:
                raise MappingError(f"outputs.{name}", "required (hetcov cannot derive a position); "
                                   + _offer(_names(variables, lambda v: v.causality == "output")))
            derived.append(name)
            continue
        _check_output(variables, link, f"outputs.{name}")
        outputs.append((index, link))

    starts, ignored = [], []
    gains = _resolve_section(mapping.parameters, GAINS, variables)
    initial = _resolve_section(mapping.initial, INITIAL, variables)
    for name, value in (parameters or {}).items():
        if name in mapping.initial or name in INITIAL:
            link, field = initial.get(name), f"initial.{name}"
        elif name in GAINS:
            link, field = gains.get(name), f"parameters.{name}"
        else:
            link, field = Link(name, name), f"parameters.{name}"
        if link is None:
            if name in ("x0", "y0") and name not in mapping.initial:
                raise MappingError(field, "needs a variable that sets the start position (or null to "
                                   "keep the FMU's own); " + _offer(_names(variables, _settable_start)))
            if name in STRICT_GAINS and name not in mapping.parameters:
                raise MappingError(field, f"the group sets gain '{name}' but the FMU has no such "
                                   "parameter; map it or drop it; " + _offer(
                                       _names(variables, lambda v: v.causality == "parameter")))
            ignored.append(name)
            continue
        starts.append(check_start(variables, link, value, field))
    for name, value in mapping.set.items():
        starts.append(check_start(variables, name, value, f"set.{name}"))

    solver_step = mapping.solver_step
    if interface == "me" and solver_step is None:
        solver_step = float((parameters or {}).get("solver_step", 0.01))
    if interface == "me" and "solver_step" in ignored:
        ignored.remove("solver_step")
    return Binding(fmi_version=version, interface=interface, model_identifier=part.modelIdentifier,
                   inputs=inputs, outputs=outputs, starts=starts, derived=derived, ignored=ignored,
                   solver_step=solver_step,
                   only_once_per_process=bool(getattr(part, "canBeInstantiatedOnlyOncePerProcess", False)))


# --- platform binary ------------------------------------------------------------------------------

def binary_name(fmi_version, model_identifier):
    folder = fmpy.platform_tuple if fmi_version == "3.0" else fmpy.platform
    return f"binaries/{folder}/{model_identifier}{fmpy.sharedLibraryExtension}"


def check_binary(fmu_path, binding):
    """One line when the FMU carries no binary for this machine."""
    wanted = binary_name(binding.fmi_version, binding.model_identifier)
    with zipfile.ZipFile(fmu_path) as zf:
        names = set(zf.namelist())
    if wanted in names:
        return
    others = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
    hint = ("; it has C sources: build a binary with `python -m fmpy compile FILE.fmu`"
            if any(n.startswith("sources/") and n.endswith(".c") for n in names) else "")
    raise MappingError("fmu", f"no binary for this machine ({wanted} is missing); it has binaries for "
                       f"{', '.join(others) or 'no platform'}{hint}")


# --- reading an FMU -------------------------------------------------------------------------------

def read_description(fmu_path, field="fmu"):
    path = Path(fmu_path)
    if not path.is_file():
        raise MappingError(field, f"no such FMU file {path}")
    try:
        return read_model_description(str(path), validate=False)
    except Exception as exc:
        raise MappingError(field, f"{path.name} is not a readable FMU ({str(exc).splitlines()[0]})") from None
