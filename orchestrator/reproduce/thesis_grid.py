"""The thesis' discrete grid Lloyd iteration: its cases, starts and densities, run as its script ran them.

The thesis' reported costs come from its MATLAB script (`lloyd_wtd_heterogeneous.m` in the thesis
repository, Appendix B.1), not from the agent dynamics. What it takes to reproduce them:

- Nodes: a 101 x 101 grid at spacing 0.1 on [0, 10]^2, boundary included (MATLAB `meshgrid(0:.1:10)`).
- Density: a value per node, normalised so that the nodes sum to 1. Uniform: 1 per node. Bimodal: the
  Chapter 4 basis, 9 Gaussians sigma 1.8 on {10/6, 5, 50/6}^2 scaled by 1/(sqrt(2 pi) sigma) (the
  script's `gauss_multiple`, not the 2-D normalisation 1/(2 pi sigma^2)), a = 1000 at (10/6, 10/6) and
  (50/6, 50/6), 0.1 elsewhere, plus a constant basis 1/10201 per node with a = 0.1.
- Cells: every node belongs to its nearest agent (ties to the lower index). The script tests nodes
  with `inpolygon` against the bounded Voronoi polygons, which puts a node on a cell edge into both
  cells; counting such ties twice raises the random-start initial costs above the thesis' values
  (uniform 0.88197 vs 0.87974, bimodal 0.82890 vs 0.82409) and moves the unit-start finals off by up to
  2.6 %, so nearest-agent labelling is the better reading.
- Cost per iteration: 1/2 sum_nodes ||q - C_i||^2 M(q), at the centroids C_i of the current cells,
  evaluated before the jump p <- C (the script's `cost_cell(.., cx, cy)`); the reported initial cost is
  iteration 1's.
- Unit-square start: (0.1 (i mod 4), 0.1 floor(i / sqrt 15)), i = 1..15 (the script's
  `0.01*mod(1:n, ceil(sqrt(n)))*10`, `0.01*floor((1:n)/sqrt(n))*10`).
- Stopping rule: the script runs a fixed `numIterations` (10 or 100 in its versions). On a grid the
  iteration reaches a fixed partition in finitely many steps, so we iterate until the labels repeat
  (uniform random 113 iterations, unit 131; bimodal random 70, unit 140, counting the repeat) and report that cost. After
  100 iterations the costs are already within 0.35 % of the fixed point.

Measured with these conventions (thesis in brackets): uniform random 0.87559 (0.87974) -> 0.57348
(0.57348); uniform unit 7.7648 (7.7648) -> 0.57347 (0.57366); bimodal random 0.82444 (0.82409) ->
0.35126 (0.35133); bimodal unit 8.8616 (8.8616) -> 0.36097 (0.36073). The residual 0.5 % of the
uniform random initial cost is the tie handling above (the thesis' value lies between the two
readings).
"""

import functools
from dataclasses import dataclass

import numpy as np

from hetcov.control.grid import grid_nodes, partition

RANDOM_X = (0.3, 9.2, 7.0, 1.9, 8.7, 4.2, 2.3, 1.6, 7.4, 0.7, 3.8, 9.4, 2.9, 4.4, 3.2)
RANDOM_Y = (8.6, 8.9, 0.2, 0.6, 1.5, 7.2, 6.7, 3.5, 1.7, 7.9, 6.1, 0.2, 4.7, 8.7, 4.5)
BASIS_SIGMA = 1.8
BASIS_CENTERS = np.array([(x, y) for x in (10 / 6, 5.0, 50 / 6) for y in (10 / 6, 5.0, 50 / 6)])
BASIS_A = np.array([1000.0 if x == y != 5.0 else 0.1 for x, y in BASIS_CENTERS])   # Table 4.1
CONSTANT_A = 0.1


@dataclass(frozen=True)
class ThesisCase:
    name: str
    density: str            # "uniform" | "bimodal"
    start: str              # "random" | "unit"
    initial: float          # thesis' reported cost before the first jump
    final: float            # thesis' reported final cost
    scenario: str           # the configs/thesis scenario the exact co-simulation runs


CASES = (
    ThesisCase("uniform_random", "uniform", "random", 0.87974, 0.57348, "ch3_uniform_random"),
    ThesisCase("uniform_unit", "uniform", "unit", 7.7648, 0.57366, "ch3_uniform_unit_B"),
    ThesisCase("bimodal_random", "bimodal", "random", 0.82409, 0.35133, "ch3_bimodal_random"),
    ThesisCase("bimodal_unit", "bimodal", "unit", 8.8616, 0.36073, "ch3_bimodal_unit"),
)


def thesis_masses(kind, nodes):
    """The thesis script's density per node, normalised to sum 1."""
    if kind == "uniform":
        m = np.ones(len(nodes))
    elif kind == "bimodal":
        d2 = ((nodes[:, None, :] - BASIS_CENTERS[None]) ** 2).sum(-1)
        K = np.exp(-d2 / (2 * BASIS_SIGMA ** 2)) / (np.sqrt(2 * np.pi) * BASIS_SIGMA)
        m = K @ BASIS_A + CONSTANT_A / len(nodes)
    else:
        raise ValueError(f"unknown thesis density {kind!r}")
    return m / m.sum()


def random_start():
    return np.column_stack([RANDOM_X, RANDOM_Y]).astype(float)


def unit_square_start(n=15):
    i = np.arange(1, n + 1)
    return np.column_stack([0.1 * (i % int(np.ceil(np.sqrt(n)))), 0.1 * np.floor(i / np.sqrt(n))])


@dataclass
class LloydResult:
    costs: np.ndarray       # (K,) H_centroid of iteration k, before its jump
    positions: np.ndarray   # (K + 1, n, 2) positions before each iteration and the final ones
    iterations: int
    converged: bool         # the partition repeated

    @property
    def initial(self):
        return float(self.costs[0])

    @property
    def final(self):
        return float(self.costs[-1])


def lloyd(points, nodes, masses, max_iterations=1000):
    """p <- C until the labelling repeats (a fixed point) or max_iterations."""
    p = np.asarray(points, float).copy()
    costs, positions, previous = [], [p.copy()], None
    for _ in range(max_iterations):
        part = partition(p, nodes, masses)
        costs.append(part.H_centroid)
        p = np.where(np.isfinite(part.centroid), part.centroid, p)
        positions.append(p.copy())
        if previous is not None and np.array_equal(previous, part.labels):
            return LloydResult(np.array(costs), np.array(positions), len(costs), True)
        previous = part.labels
    return LloydResult(np.array(costs), np.array(positions), len(costs), False)


@functools.lru_cache(maxsize=None)
def _run_case(name):
    case = next(c for c in CASES if c.name == name)
    nodes = grid_nodes()
    start = random_start() if case.start == "random" else unit_square_start()
    return lloyd(start, nodes, thesis_masses(case.density, nodes))


def run_case(case):
    """One thesis case by the script's conventions -> LloydResult."""
    return _run_case(case.name if isinstance(case, ThesisCase) else case)   # cached: pure and fixed
