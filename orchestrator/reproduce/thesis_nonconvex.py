"""The thesis' Chapter 5 experiments (non-convex notch, unit-square start): its claims, and the scenario
settings under which hetcov runs them as the thesis' own code did.

The thesis reports no numbers for Chapter 5, only what its figures show: plain clipping lets some
agents leave the region (Fig. 5.3), the heuristic keeps them inside (Fig. 5.7). Its script
(`lloyd_wtd_heterogeneous.m`) runs 10 Lloyd iterations on the node grid; every iteration each agent's
Simulink model draws its path from the previous goal to the new one (single and double integrators
for 10 s, unicycles for 100 s, each from rest, the unicycle's heading carried over), and a goal
outside the region is not taken. Those drawn paths are where agents leave. `THESIS_CODE` are the
`--set` overrides that make a Chapter 5 config run that way in hetcov, with real FMUs between the
jumps: the thesis-grid integrals (with the code's guard and its pixel distance transform), the
Simulink agent models, one outer step every 100 s, 10 outer steps (9 drawn moves, as in the script,
whose last iteration's goals are never simulated) and the heuristic's clock in iterations
(e^(-0.5 k), k = 1, 2, ...). Time outside is then in seconds of the drawn paths.
"""

from dataclasses import dataclass

ITERATION_PERIOD = 100.0        # the Simulink unicycle's stop time (the integrators settle within 10 s)
ITERATIONS = 10                 # the script's numIterations

THESIS_CODE = (
    "control.integration=thesis-grid",
    "control.agent_models=simulink",
    f"timing.outer_period={ITERATION_PERIOD:g}",
    f"timing.stop_time={(ITERATIONS - 1) * ITERATION_PERIOD:g}",
    "timing.tolerance=0",
    "nonconvex.heuristic.clock=iterations",
)


@dataclass(frozen=True)
class NonconvexCase:
    name: str
    scenario: str               # the configs/thesis scenario
    claim: str                  # what the thesis' figure shows
    time_outside: float | None  # the claim as a number of seconds outside, where it is one


CASES = (
    NonconvexCase("plain", "ch5_nonconvex", "some agents leave (Fig. 5.3)", None),
    NonconvexCase("heuristic", "ch5_nonconvex_heuristic", "none leaves (Fig. 5.7)", 0.0),
)
