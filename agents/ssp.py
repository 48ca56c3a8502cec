"""SSP packages (the Modelica Association's System Structure and Parameterization 1.0): reading one
into a SystemDef (hetcov.agents.wiring) and writing our controller and plant of a kind as one.

An `.ssp` is a zip holding `SystemStructure.ssd` (the system: components, their connectors,
connections, parameter bindings) and the FMUs it names (`resources/*.fmu` by convention). fmpy reads
and validates the SSD (`fmpy.ssp.ssd.read_ssd`, against the SSP 1.0 schema); the connections' linear
transformations (`ssc:LinearTransformation`, which fmpy does not read) are read here. Supported: one
system of FMU components, connections between them with optional linear transformations, the
system's own connectors (the contract may name them like variables), parameter bindings with inline
or packaged parameter values. Refused with one line: nested systems, signal dictionaries, parameter
mappings, components that are not FMUs, a component whose FMU is not in the package, a connection
to a connector its component does not declare.

The packages `write_ssp` makes carry the OSP annotation that libcosim needs
(`osp:FixedStepAlgorithm` in `ssd:DefaultExperiment`) and no connections to the system's own
connectors (libcosim reads only connections between components); hetcov finds the contract's
variables in it by name.
"""

import os
import posixpath
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.ssp.ssd import Component, System, read_ssd
from lxml import etree

from hetcov.agents.wiring import ComponentDef, CompositionError, ConnectionDef, OuterConnector, SystemDef
from hetcov.contracts import CONTROLLER_MODELS, PLANT_MODELS, SPLIT_CONNECTIONS
from hetcov.errors import HetcovError
from hetcov.fmus.build import fmu_path
from hetcov.fmus.cache import unzipped

SSD = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}
FIELD = "ssp"


def _fail(path, message):
    raise CompositionError(FIELD, f"{Path(path).name}: {message}")


def _value(parameter, path):
    text = parameter.value
    try:
        if parameter.type == "Real":
            return float(text)
        if parameter.type in ("Integer", "Enumeration"):
            return int(text)
        if parameter.type == "Boolean":
            return str(text).strip().lower() in ("true", "1")
        if parameter.type == "String":
            return str(text)
    except (TypeError, ValueError):
        _fail(path, f"parameter '{parameter.name}': {text!r} is not a {parameter.type}")
    _fail(path, f"parameter '{parameter.name}' has type {parameter.type}, which hetcov cannot set")


def _bindings(element, path):
    """{parameter name: value} of an element's parameter bindings (prefixes removed)."""
    values = {}
    for binding in element.parameterBindings:
        if binding.parameterMapping:
            _fail(path, f"'{element.name}': parameter mappings (ssm) are not supported; give the values "
                  "under their variables' names")
        prefix = binding.prefix or ""
        for parameter_set in binding.parameterValues:
            for parameter in parameter_set.parameters:
                name = parameter.name[len(prefix):] if prefix and parameter.name.startswith(prefix) else parameter.name
                values[name] = _value(parameter, path)
    return values


def _transformations(path):
    """[(factor, offset)] of every ssd:Connection in document order (ssc:LinearTransformation)."""
    with zipfile.ZipFile(path) as z:
        root = etree.fromstring(z.read(SSD))
    out = []
    for con in root.findall("ssd:System/ssd:Connections/ssd:Connection", NS):
        t = con.find("ssc:LinearTransformation", NS)
        if t is None:
            t = con.find("ssd:LinearTransformation", NS)
        out.append((1.0, 0.0) if t is None else (float(t.get("factor", 1.0)), float(t.get("offset", 0.0))))
    return out


def read_ssp(path):
    """The SystemDef of an SSP package; its FMUs are unzipped into hetcov's cache."""
    path = Path(path)
    if not path.is_file():
        raise CompositionError(FIELD, f"no such SSP package {path}")
    if not zipfile.is_zipfile(path):
        _fail(path, f"is not an SSP package (a zip holding {SSD} and its FMUs)")
    with zipfile.ZipFile(path) as z:
        members = set(z.namelist())
    if SSD not in members:
        _fail(path, f"holds no {SSD}; it holds {', '.join(sorted(members)[:8]) or 'nothing'}")
    try:
        ssd = read_ssd(str(path), validate=True)
        factors = _transformations(path)
    except Exception as exc:               # lxml syntax errors, schema violations, missing .ssv files
        lines = [line for line in str(exc).splitlines() if line.strip()]
        detail = lines[1] if len(lines) > 1 and lines[0].startswith("Failed to validate") else \
            (lines[0] if lines else type(exc).__name__)
        _fail(path, f"{SSD} is not a valid SSP 1.0 system structure: {detail}")
    system = ssd.system
    for element in system.elements:
        if isinstance(element, System):
            _fail(path, f"nested system '{element.name}': hetcov runs one system of FMU components")
        if not isinstance(element, Component):
            _fail(path, f"element '{getattr(element, 'name', '?')}' ({type(element).__name__}): hetcov runs "
                  "FMU components only (no signal dictionaries)")
    if system.signalDictionaries:
        _fail(path, "signal dictionaries are not supported")
    folder = unzipped(path)
    system_values = _bindings(system, path)
    components, declared = [], {}
    for c in system.elements:
        if c.type not in (None, FMU_TYPE):
            _fail(path, f"component '{c.name}' is a {c.type}; hetcov runs FMUs ({FMU_TYPE})")
        source = posixpath.normpath((c.source or "").removeprefix("./"))
        if source not in members:
            fmus = sorted(m for m in members if m.endswith(".fmu"))
            _fail(path, f"component '{c.name}': its FMU {c.source} is not in the package; it holds "
                  f"{', '.join(fmus) or 'no FMU'}")
        starts = {name.split(".", 1)[1]: v for name, v in system_values.items()
                  if name.startswith(f"{c.name}.")}
        starts.update(_bindings(c, path))
        components.append(ComponentDef(c.name, folder / source, FIELD, starts))
        declared[c.name] = {k.name: k.kind for k in c.connectors}
    names = [c.name for c in components]
    if len(set(names)) != len(names):
        _fail(path, f"two components are named '{next(n for n in names if names.count(n) > 1)}'")
    unknown = set(system_values) - {n for n in system_values if n.split(".", 1)[0] in declared}
    if unknown:
        _fail(path, f"system parameter binding '{sorted(unknown)[0]}' names no component "
              "(expected component.variable)")
    connectors = {k.name: k.kind for k in system.connectors}
    connections, outer = [], {name: [] for name in connectors}
    for j, (con, (factor, offset)) in enumerate(zip(system.connections, factors)):
        a = (con.startElement, con.startConnector)
        b = (con.endElement, con.endConnector)
        label = f"connection {j + 1} ({'.'.join(x for x in a if x)} -> {'.'.join(x for x in b if x)})"
        for element, connector in (a, b):
            if element is None:
                if connector not in connectors:
                    _fail(path, f"{label}: the system declares no connector '{connector}'")
            elif element in declared and declared[element] and connector not in declared[element]:
                _fail(path, f"{label}: component '{element}' declares no connector '{connector}' in "
                      f"{SSD}; its connectors: {', '.join(declared[element]) or 'none'}")
        if a[0] is None and b[0] is None:
            _fail(path, f"{label}: joins two connectors of the system itself")
        if a[0] is None or b[0] is None:
            name, target = (a[1], b) if a[0] is None else (b[1], a)
            outer[name].append((*target, factor, offset))
            continue
        connections.append(ConnectionDef(a, b, FIELD, factor, offset, label=label))
    outer_connectors = {name: OuterConnector(name, connectors[name], tuple(targets))
                        for name, targets in outer.items() if targets}
    return SystemDef(tuple(components), tuple(connections), FIELD, outer_connectors, files=(path,))


# --- writing -----------------------------------------------------------------------------------------

def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def system_structure(name, components, connections, step, description=""):
    """SystemStructure.ssd text: `components` [(name, source in the package, [(connector, kind, type)])],
    `connections` [("a.x", "b.u")], the OSP fixed-step annotation with baseStepSize `step`."""
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap={k: NS[k] for k in ("ssd", "ssc", "osp")},
                         version="1.0", name=name, generationTool="hetcov")
    system = etree.SubElement(root, _q("ssd", "System"), name=name)
    if description:
        system.set("description", description)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    for comp, source, connectors in components:
        element = etree.SubElement(elements, _q("ssd", "Component"), name=comp, source=source, type=FMU_TYPE)
        box = etree.SubElement(element, _q("ssd", "Connectors"))
        for connector, kind, type_ in connectors:
            item = etree.SubElement(box, _q("ssd", "Connector"), name=connector, kind=kind)
            etree.SubElement(item, _q("ssc", type_))
    wires = etree.SubElement(system, _q("ssd", "Connections"))
    for start, end in connections:
        (a, x), (b, u) = start.split(".", 1), end.split(".", 1)
        etree.SubElement(wires, _q("ssd", "Connection"), startElement=a, startConnector=x, endElement=b,
                         endConnector=u)
    experiment = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime="0")
    notes = etree.SubElement(experiment, _q("ssd", "Annotations"))
    note = etree.SubElement(notes, _q("ssc", "Annotation"), type="com.opensimulationplatform")
    algorithm = etree.SubElement(note, _q("osp", "Algorithm"))
    etree.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(float(step)))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _connectors(fmu):
    md = read_model_description(str(fmu))
    types = {"Real": "Real", "Float64": "Real", "Integer": "Integer", "Boolean": "Boolean"}
    return [(v.name, v.causality, types[v.type]) for v in md.modelVariables
            if v.causality in ("input", "output") and v.type in types]


def write_ssp(out, name, fmus, connections, step, description="", force=False):
    """Write an SSP package: `fmus` {component name: FMU file} (packed as resources/<file name>),
    `connections` [("a.x", "b.u")]. Refuses to replace an existing file unless `force`."""
    out = Path(out)
    if out.exists() and not force:
        raise HetcovError(f"{out} exists; choose another --out or pass --force to replace it")
    if out.is_dir():
        raise HetcovError(f"{out} is a directory; --out takes the .ssp file to write")
    components = [(comp, f"resources/{Path(fmu).name}", _connectors(fmu)) for comp, fmu in fmus.items()]
    xml = system_structure(name, components, connections, step, description)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, partial = tempfile.mkstemp(prefix=f".{out.name}-", suffix=".part", dir=out.parent)
    except OSError as exc:
        raise HetcovError(f"cannot write {out}: {exc.strerror}") from None
    os.close(fd)
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr(SSD, xml)
            for _, fmu in fmus.items():
                z.write(fmu, f"resources/{Path(fmu).name}")
        os.replace(partial, out)
    except OSError as exc:
        Path(partial).unlink(missing_ok=True)
        raise HetcovError(f"cannot write {out}: {exc.strerror}") from None
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise
    return out


def export_kind(kind, out, step=0.01, force=False):
    """Our controller and plant of `kind` as an SSP package (`hetcov fmus export-ssp`)."""
    if not step > 0:
        raise HetcovError(f"--step: expected a positive step in seconds, got {step:g}")
    built = {"controller": fmu_path(CONTROLLER_MODELS[kind]), "plant": fmu_path(PLANT_MODELS[kind])}
    with tempfile.TemporaryDirectory(prefix="hetcov-ssp-") as tmp:
        named = {}
        for comp, model in (("controller", CONTROLLER_MODELS[kind]), ("plant", PLANT_MODELS[kind])):
            named[comp] = Path(tmp) / f"{model}.fmu"
            named[comp].write_bytes(built[comp].read_bytes())
        return write_ssp(out, kind, named, SPLIT_CONNECTIONS[kind], step,
                         description=f"hetcov {kind} agent: {CONTROLLER_MODELS[kind]} driving "
                                     f"{PLANT_MODELS[kind]}", force=force)
