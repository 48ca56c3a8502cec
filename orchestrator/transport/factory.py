"""Choose the transport a scenario asks for."""

from .inprocess import InProcessTransport
from .jump import JumpTransport


def make_transport(scenario, run_dir=None):
    if scenario.control.move == "jump":
        return JumpTransport(scenario.initial_poses)
    if scenario.transport.kind == "zenoh":
        from .zenoh import ZenohTransport      # loads the zenoh library only for distributed runs
        return ZenohTransport(scenario.transport, run_dir=run_dir)
    return InProcessTransport()
