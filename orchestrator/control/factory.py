"""Build the outer controller a scenario asks for."""

from .euclidean import EuclideanController
from .geodesic import GeodesicController
from .heuristic import HeuristicController


def make_controller(scenario):
    control = scenario.control
    adaptive = scenario.adaptive or {}
    nonconvex = scenario.nonconvex or {}
    if control.get("integration") == "thesis-grid":
        from hetcov.reproduce.thesis_grid import GridController
        return GridController.from_scenario(scenario)
    if adaptive.get("enabled", bool(adaptive)):
        from .adaptive import AdaptiveController
        return AdaptiveController.from_scenario(scenario)
    if nonconvex.get("partition") == "geodesic":
        return GeodesicController.from_scenario(scenario)
    if scenario.nonconvex is not None or not scenario.region.is_convex:
        # plain clipping when no heuristic is asked for (d = 0), always with the excursion metrics
        return HeuristicController.from_scenario(scenario)
    return EuclideanController(scenario.region, scenario.density)
