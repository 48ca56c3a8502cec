"""Choose the transport a scenario asks for."""

from hetcov.errors import HetcovError


def make_transport(scenario, run_dir=None):
    if scenario.control.get("move") == "jump":
        from .jump import JumpTransport
        return JumpTransport(scenario.initial_poses)
    kind = (scenario.transport or {}).get("kind", "inprocess")
    if kind == "inprocess":
        from .inprocess import InProcessTransport
        return InProcessTransport()
    if kind == "zenoh":
        from .zenoh import ZenohTransport
        return ZenohTransport(run_dir=run_dir, config=scenario.transport)
    raise HetcovError(f"{scenario.source}: transport.kind: unknown transport '{kind}'")
