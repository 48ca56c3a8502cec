"""A system of FMUs checked against its FMUs' model descriptions, and the order in which values flow
through its connections.

A system is components (one FMU each) and connections, each from one component's output to another
component's input (`input = scale * output + offset`). Checked here, each mistake one line naming
where the user wrote it: an FMU that cannot be read, a connection to a variable the component does
not have, an end of the wrong causality (a connection starts at an output and ends at an input), a
type mismatch (hetcov connects Real / Float64 scalars), an input driven twice, an input nothing
drives, and an algebraic loop.

Direct feedthrough comes from each output's declared dependencies (ModelStructure); an output
without declared dependencies depends on every input of its component (FMI's rule), unless the
component says `feedthrough: false`. An algebraic loop is a cycle of connections on which every
output depends directly on the input before it: the values at one instant would depend on
themselves, and hetcov refuses the system rather than guess. Without loops, `flow()` gives the
order in which to read outputs and set inputs so that every input gets the value its output has at
the same instant.
"""

import difflib
from dataclasses import dataclass, field
from pathlib import Path

from hetcov.agents.mapping import MappingError, read_description
from hetcov.errors import HetcovError

REAL_TYPES = ("Real", "Float64")


class CompositionError(HetcovError):
    """A system that does not fit its FMUs; `field` is where the user wrote it, relative to the agent
    group (components.1.fmu, connections.2.input, mapping.outputs.x, ssp)."""

    def __init__(self, field, message):
        self.field, self.message = field, message
        super().__init__(f"{field}: {message}" if field else message)


@dataclass(frozen=True)
class ComponentDef:
    name: str
    fmu: Path
    field: str                         # where it was given: components.N, or ssp
    starts: dict = field(default_factory=dict)    # variable name -> value (an SSP parameter binding)
    feedthrough: bool | None = None    # None: the model description's dependencies


@dataclass(frozen=True)
class ConnectionDef:
    output: tuple                      # (component, variable)
    input: tuple                       # (component, variable)
    field: str                         # connections.N, or ssp
    scale: float = 1.0
    offset: float = 0.0
    label: str = ""                    # how messages name it when `field` does not ("connection 3 ...")

    def where(self, end):
        """The field of one end ("output" or "input")."""
        return f"{self.field}.{end}" if self.field.startswith("connections.") else self.field

    def text(self):
        return f"{'.'.join(self.output)} -> {'.'.join(self.input)}"


@dataclass(frozen=True)
class OuterConnector:
    """A connector of the system itself (SSP): the contract may name it like a variable."""
    name: str
    kind: str                          # input | output | parameter
    targets: tuple                     # ((component, variable, factor, offset), ...)


@dataclass(frozen=True)
class SystemDef:
    """A system as written: components, connections, the system's own connectors (SSP), the files it is
    made of, and `field`, where the user gave it (components, or ssp)."""
    components: tuple
    connections: tuple
    field: str
    outer: dict = field(default_factory=dict)
    files: tuple = ()


def _prefix(c):
    return f"{c.label}: " if c.label else ""


def _suggest(name, names):
    close = difflib.get_close_matches(name, list(names), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'? " if close else ""


def _list(names, limit=12):
    names = list(names)
    if not names:
        return "none"
    return ", ".join(names[:limit]) + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def _scalar_real(var):
    return var.type in REAL_TYPES and not var.dimensions


class Wiring:
    """The checked structure of a SystemDef: every component's model description and variables, the
    connections resolved to variables, which inputs they drive, and the direct dependencies."""

    def __init__(self, system):
        self.system = system
        self.components = {c.name: c for c in system.components}
        self.md, self.variables = {}, {}
        for c in system.components:
            where = f"{c.field}.fmu" if c.field.startswith("components.") else c.field
            try:
                md = read_description(c.fmu, field=where)
            except MappingError as exc:
                raise CompositionError(exc.field, (f"component '{c.name}': " if where == c.field else "")
                                       + exc.message) from None
            self.md[c.name] = md
            self.variables[c.name] = {v.name: v for v in md.modelVariables}
        self.drivers = {}                                  # (component, input) -> ConnectionDef
        for con in system.connections:
            self._check_connection(con)
        self.depends = {name: self._dependencies(name) for name in self.components}

    # --- connections ---------------------------------------------------------------------------------

    def _end(self, con, end):
        comp, name = getattr(con, end)
        where = con.where(end)
        if comp not in self.variables:
            raise CompositionError(where, f"{_prefix(con)}no component '{comp}'; {_suggest(comp, self.variables)}"
                                   f"the components: {_list(self.variables)}")
        variables = self.variables[comp]
        var = variables.get(name)
        wanted = end
        if var is None:
            fitting = [v.name for v in variables.values() if v.causality == wanted]
            raise CompositionError(where, f"{_prefix(con)}component '{comp}' has no variable '{name}'; "
                                   f"{_suggest(name, variables)}its {wanted}s: {_list(fitting)}")
        if var.causality != wanted:
            fitting = [v.name for v in variables.values() if v.causality == wanted]
            raise CompositionError(where, f"{_prefix(con)}'{comp}.{name}' is {_article(var.causality)} "
                                   f"{var.causality}; a connection goes from an output to an input "
                                   f"({comp}'s {wanted}s: {_list(fitting)})")
        return var

    def _check_connection(self, con):
        out = self._end(con, "output")
        inp = self._end(con, "input")
        a, b = ".".join(con.output), ".".join(con.input)
        if out.type != inp.type and not (out.type in REAL_TYPES and inp.type in REAL_TYPES):
            raise CompositionError(con.where("input"), f"{_prefix(con)}type mismatch: '{a}' is {out.type}, "
                                   f"'{b}' is {inp.type}")
        for name, var in ((a, out), (b, inp)):
            if not _scalar_real(var):
                what = "an array" if var.dimensions else var.type
                raise CompositionError(con.where("input" if var is inp else "output"),
                                       f"{_prefix(con)}'{name}' is {what}; hetcov connects scalar Real "
                                       "(Float64) variables")
        if con.input in self.drivers:
            first = self.drivers[con.input]
            raise CompositionError(con.where("input"), f"{_prefix(con)}'{b}' is driven already, by "
                                   f"{first.text()}; an input takes one connection")
        self.drivers[con.input] = con

    # --- dependencies ------------------------------------------------------------------------------

    def _dependencies(self, comp):
        """{output or local name: (names of the inputs it depends on directly, declared?)}."""
        variables = self.variables[comp]
        inputs = {v.name for v in variables.values() if v.causality == "input"}
        feedthrough = self.components[comp].feedthrough
        declared = {}
        for unknown in self.md[comp].outputs:
            if unknown.dependencies is not None:
                declared[unknown.variable.name] = {v.name for v in unknown.dependencies} & inputs
        out = {}
        for v in variables.values():
            if v.causality not in ("output", "local"):
                continue
            if feedthrough is False:
                out[v.name] = (frozenset(), True)
            elif feedthrough is True or v.name not in declared:
                out[v.name] = (frozenset(inputs), feedthrough is True)
            else:
                out[v.name] = (frozenset(declared[v.name]), True)
        return out

    def inputs(self, comp):
        return [v.name for v in self.variables[comp].values() if v.causality == "input"]

    def check_driven(self, given):
        """Every input is connected or in `given` (the inputs the contract drives or that have a fixed
        value); raises for the first one left unconnected."""
        for comp in self.components:
            for name in self.inputs(comp):
                key = (comp, name)
                if key not in self.drivers and key not in given:
                    raise CompositionError(
                        self._base(), f"input '{comp}.{name}' is not connected: connect it, drive it from "
                        f"the contract (mapping.inputs) or give it a fixed value (mapping.set: "
                        f"{{{comp}.{name}: VALUE}})")

    def _base(self):
        return "connections" if self.system.field == "components" else self.system.field

    # --- the flow of values --------------------------------------------------------------------------

    def flow(self, sinks=()):
        """The order of one exchange of values: [("get", component, [outputs]) | ("set", component,
        [ConnectionDef])], reading every connected output and every output in `sinks` ((component,
        name) pairs) after the inputs it depends on are set. Raises on an algebraic loop."""
        sources = {con.output for con in self.drivers.values()}
        reads = sources | set(sinks)
        level = {}

        def level_of(node, path):
            if node in level:
                return level[node]
            if node in path:
                self._loop(path[path.index(node):] + [node])
            path.append(node)
            kind, comp, name = node
            if kind == "in":
                result = level_of(("out",) + self.drivers[(comp, name)].output, path) + 1
            else:
                deps = [d for d in self.depends[comp].get(name, (frozenset(), True))[0]
                        if (comp, d) in self.drivers]
                result = 1 + max((level_of(("in", comp, d), path) for d in sorted(deps)), default=-1)
            path.pop()
            level[node] = result
            return result

        for comp, name in sorted(reads):
            level_of(("out", comp, name), [])
        for comp, name in sorted(self.drivers):
            level_of(("in", comp, name), [])
        steps = {}
        for (kind, comp, name), lv in level.items():
            if kind == "out" and (comp, name) not in reads:
                continue
            steps.setdefault((lv, kind != "in", comp), []).append(name)
        plan = []
        for (lv, is_get, comp), names in sorted(steps.items(), key=lambda item: (item[0][0], not item[0][1],
                                                                                  list(self.components).index(item[0][2]))):
            names = sorted(names, key=list(self.variables[comp]).index)
            if is_get:
                plan.append(("get", comp, names))
            else:
                plan.append(("set", comp, [self.drivers[(comp, n)] for n in names]))
        return plan

    def _loop(self, cycle):
        shown = [f"{comp}.{name}" for _, comp, name in reversed(cycle)]      # in the direction values flow
        undeclared = sorted({comp for kind, comp, name in cycle if kind == "out"
                             and not self.depends[comp].get(name, (None, True))[1]})
        hint = ""
        if undeclared:
            hint = (f"; {', '.join(undeclared)} declares no output dependencies, so by FMI's rule each of "
                    "its outputs depends on every input: if its outputs do not depend directly on its "
                    "inputs, say so with `feedthrough: false` on the component")
        raise CompositionError(self._base(), "algebraic loop: " + " -> ".join(shown) + " (every output on "
                               "it depends directly on the input before it, so its values at one instant "
                               f"would depend on themselves){hint}")


def _article(word):
    return "an" if word[:1] in "aeiou" else "a"
