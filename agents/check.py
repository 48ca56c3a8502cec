"""The pre-run check of agents with a user's FMU or a system of FMUs: model descriptions, mapping,
connections, platform binaries and a real instantiate + initialise + free, each mistake reported in
one line naming the agent group."""

from pathlib import Path

from hetcov.agents.fmu_agent import FmuAgent
from hetcov.agents.mapping import MappingError, check_binary, read_description, resolve
from hetcov.agents.system import SystemAgent
from hetcov.agents.wiring import CompositionError
from hetcov.errors import HetcovError, ScenarioError


def _where(spec, field):
    return f"agents.{spec.group}" + (f".mapping.{field}" if field and field != "fmu" else ".fmu")


def check_agent(spec, source=None, instantiate=True):
    """Check one AgentSpec with an external FMU before the run: model description, mapping, platform
    binary and (with `instantiate`) a real instantiate + initialise + free. Raises one line naming the
    agent group (ScenarioError when `source`, the scenario file, is given, else HetcovError)."""
    if spec.system is not None:
        return _check_system(spec, source, instantiate)
    if spec.fmu is None:
        return
    path = Path(spec.fmu)
    try:
        md = read_description(path)
        binding = resolve(spec.mapping, md, spec.parameters)
        check_binary(path, binding)
        if instantiate:
            agent = FmuAgent(path, f"check{spec.id}", spec.parameters, mapping=spec.mapping)
            try:
                agent.initialize()
            except MappingError:
                raise
            except Exception as exc:
                raise MappingError("fmu", f"{path.name} failed to instantiate or initialise: "
                                   f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
            finally:
                agent.close()
    except MappingError as exc:
        where = _where(spec, exc.field)
        message = f"{exc.message} ({path.name})" if exc.field != "fmu" else exc.message
        if source is not None:
            raise ScenarioError(source, where, message) from None
        raise HetcovError(f"agent group {spec.group}: {where}: {message}") from None


def _check_system(spec, source, instantiate):
    system = dict(spec.system)
    try:
        agent = SystemAgent(system, f"check{spec.id}", spec.parameters, mapping=spec.mapping,
                            coupling=system["coupling"], load=instantiate)
        if instantiate:
            try:
                agent.initialize()
            except (MappingError, CompositionError):
                raise
            except Exception as exc:
                raise CompositionError("", "the system failed to instantiate or initialise: "
                                       f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
            finally:
                agent.close()
    except (MappingError, CompositionError) as exc:
        where = f"agents.{spec.group}" + (f".{exc.field}" if exc.field else "")
        if source is not None:
            raise ScenarioError(source, where, exc.message) from None
        raise HetcovError(f"agent group {spec.group}: {where}: {exc.message}") from None


def check_agents(specs, source=None, instantiate=True):
    """check_agent once per agent group (the first agent of each group stands for it). With
    instantiate=False only files are read (model description, mapping, binary present)."""
    seen = set()
    for spec in specs:
        if (spec.fmu is None and spec.system is None) or spec.group in seen:
            continue
        seen.add(spec.group)
        check_agent(spec, source, instantiate=instantiate)
