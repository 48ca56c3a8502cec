"""Choose the transport a scenario asks for."""

from .inprocess import InProcessTransport
from .jump import JumpTransport


def make_transport(scenario, run_dir=None):
    if scenario.control.move == "jump":
        return JumpTransport(scenario.initial_poses)
    if scenario.transport.kind == "zenoh":
        from .zenoh import ZenohTransport      # loads the zenoh library only for distributed runs
        plan = None
        if scenario.control.architecture == "decentralised":
            from hetcov.agents.outer import Plan   # (its module loads zenoh too)
            plan = Plan.from_scenario(scenario, wait=0.5 * float(scenario.transport.timeout))
        return ZenohTransport(scenario.transport, run_dir=run_dir, plan=plan)
    return InProcessTransport()
