"""Build the outer controller a scenario asks for."""

from .adaptive import AdaptiveController
from .euclidean import EuclideanController
from .geodesic import GeodesicController
from .grid import GridController
from .hearing import Network
from .heuristic import HeuristicController
from .over_network import CentralOverNetwork
from .partition import PartitionController
from .reported import ReportedController


def make_controller(scenario):
    nonconvex = scenario.nonconvex
    if scenario.control.integration == "thesis-grid":
        return GridController.from_scenario(scenario)
    if scenario.control.partition != "voronoi":
        return PartitionController.from_scenario(scenario)
    if scenario.control.architecture == "decentralised" and scenario.transport.kind == "zenoh" \
            and scenario.control.move != "jump":            # the agent processes take their own steps
        adaptive = None if scenario.adaptive is None else AdaptiveController.from_scenario(scenario)
        return ReportedController(scenario.region, scenario.density, scenario.timing.comm_step, adaptive)
    if scenario.adaptive is not None:
        return AdaptiveController.from_scenario(scenario, **hearing(scenario))
    if nonconvex is not None and nonconvex.partition == "geodesic":
        return GeodesicController.from_scenario(scenario)
    if nonconvex is not None or not scenario.region.is_convex:
        # plain clipping when no heuristic is asked for (d = 0), always with the excursion metrics
        return HeuristicController.from_scenario(scenario)
    if scenario.control.architecture == "centralised" and not scenario.network.perfect:
        return CentralOverNetwork(scenario.region, scenario.density, len(scenario.agents), scenario.network,
                                  scenario.timing.comm_step)
    return EuclideanController(scenario.region, scenario.density, **hearing(scenario))


def hearing(scenario):
    """What a decentralised team hears of itself (the loader allowed only decentralisable laws)."""
    if scenario.control.architecture != "decentralised":
        return {}
    net = scenario.network
    return {"hearing": Network(len(scenario.agents), net), "comm_step": scenario.timing.comm_step,
            "radius": None if net.range is None else 0.5 * net.range}
