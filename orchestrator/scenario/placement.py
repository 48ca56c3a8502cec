"""Seeded random placement of agents inside a region: uniform candidates, rejected when closer than
`min_spacing` to an agent already placed (random sequential adsorption), on a background grid.

The grid's cells are min_spacing / sqrt(2) wide, so a cell holds at most one placed agent and a
candidate needs to look at the 5 x 5 cells around its own: every batch of candidates is checked in
a few vectorised passes, whatever the number of agents. When the region is full (a whole batch
places nobody) the placement stops and says how many agents fit; a count above the packing bound
fails at once.
"""

import math

import numpy as np
import shapely
from scipy.spatial import cKDTree

BATCH = 1 << 16           # candidates drawn at a time (at most)
MAX_BATCHES = 400
FULL_AFTER = 2 * BATCH    # the region is full when this many candidates in a row found no place


class Placed:
    """The outcome: `points` (k, 2) placed in order; `complete` when all `count` fit."""

    def __init__(self, points, count):
        self.points, self.count = points, count

    @property
    def complete(self):
        return len(self.points) == self.count


def packing_bound(polygon, min_spacing, margin=0.0):
    """An upper bound on how many points `min_spacing` apart fit in `polygon` (margin applied):
    disks of radius min_spacing / 2 around them are disjoint and lie in the region grown by that
    radius, and no packing of equal disks covers more than pi / sqrt(12) of the plane."""
    if min_spacing <= 0:
        return math.inf
    inner = polygon.buffer(-margin) if margin > 0 else polygon
    if inner.is_empty:
        return 0
    r = min_spacing / 2
    return int(inner.buffer(r).area * (math.pi / math.sqrt(12)) / (math.pi * r * r)) + 1


def random_positions(polygon, count, seed, min_spacing=0.0, margin=0.0, taken=None):
    """Up to `count` points uniformly in `polygon` (shapely), at least `min_spacing` from each other
    and from `taken` (k, 2), and at least `margin` from the boundary. Deterministic for a seed.
    Returns a Placed: fewer points than `count` when the region is full."""
    rng = np.random.default_rng(seed)
    inner = polygon.buffer(-margin) if margin > 0 else polygon
    if inner.is_empty or count <= 0:
        return Placed(np.empty((0, 2)), count)
    shapely.prepare(inner)
    lo = np.array(inner.bounds[:2], float)
    hi = np.array(inner.bounds[2:], float)
    taken = np.empty((0, 2)) if taken is None else np.asarray(taken, float).reshape(-1, 2)
    taken_tree = cKDTree(taken) if len(taken) and min_spacing > 0 else None
    grid = _Grid(lo, hi, min_spacing) if min_spacing > 0 else None
    out = []
    placed = misses = 0
    for _ in range(MAX_BATCHES):
        size = min(BATCH, max(64, 8 * (count - placed)))
        cand = rng.uniform(lo, hi, size=(size, 2))
        cand = cand[shapely.contains_xy(inner, cand[:, 0], cand[:, 1])]
        if taken_tree is not None and len(cand):
            dist, _ = taken_tree.query(cand, k=1, distance_upper_bound=min_spacing)
            cand = cand[dist >= min_spacing]
        if grid is not None:
            cand = grid.add(cand)
        cand = cand[:count - placed]
        out.append(cand)
        placed += len(cand)
        misses = 0 if len(cand) else misses + size
        if placed == count or misses >= FULL_AFTER:
            break
    return Placed(np.concatenate(out) if out else np.empty((0, 2)), count)


class _Grid:
    """Placed points on a grid of cells min_spacing / sqrt(2) wide (one point per cell at most)."""

    def __init__(self, lo, hi, spacing):
        self.lo, self.s = lo, spacing
        self.w = spacing / math.sqrt(2)
        self.shape = tuple(int(v) + 5 for v in np.ceil((hi - lo) / self.w))   # 2 cells of border around
        self.index = np.full(self.shape, -1, dtype=np.int64)
        self.points = np.empty((0, 2))

    def _cells(self, pts):
        return (np.floor((pts - self.lo) / self.w).astype(np.int64) + 2).T

    def add(self, cand):
        """Place, in order, the candidates that are min_spacing from every placed point and from every
        earlier accepted candidate; returns those placed. A candidate conflicting with an earlier one
        of the same batch is dropped even when that one is dropped too (batches stay vectorised)."""
        if not len(cand):
            return cand
        cx, cy = self._cells(cand)
        ok = np.ones(len(cand), bool)
        for dx in range(-2, 3):
            for dy in range(-2, 3):
                j = self.index[cx + dx, cy + dy]
                has = j >= 0
                d = np.full(len(cand), np.inf)
                d[has] = np.hypot(*(self.points[j[has]] - cand[has]).T)
                ok &= d >= self.s
        cand, cx, cy = cand[ok], cx[ok], cy[ok]
        # within the batch: the first candidate of each cell, then no earlier neighbour closer than s
        flat = cx * self.shape[1] + cy
        _, first = np.unique(flat, return_index=True)
        keep = np.zeros(len(cand), bool)
        keep[first] = True
        order = np.full(self.shape, -1, dtype=np.int64)
        order[cx[keep], cy[keep]] = np.flatnonzero(keep)
        for dx in range(-2, 3):
            for dy in range(-2, 3):
                if dx == 0 and dy == 0:
                    continue
                j = order[cx + dx, cy + dy]
                near = (j >= 0) & (j < np.arange(len(cand)))
                d = np.full(len(cand), np.inf)
                d[near] = np.hypot(*(cand[j[near]] - cand[near]).T)
                keep &= d >= self.s
        cand, cx, cy = cand[keep], cx[keep], cy[keep]
        self.index[cx, cy] = np.arange(len(self.points), len(self.points) + len(cand))
        self.points = np.concatenate([self.points, cand])
        return cand
