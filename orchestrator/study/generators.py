"""Named generators: scenario fields computed from a study point's values.

A generator is a pure function `(base, **args) -> {--set path: value}` of the base scenario's raw
data (as read from its file, the study's fixed overrides applied) and its arguments; it raises
ValueError with a one-line message for arguments it cannot use. The values it returns are applied
as `--set` overrides, after the axes' own.
"""

import math
from dataclasses import dataclass

import numpy as np
import shapely

from hetcov.scenario.placement import random_positions


@dataclass(frozen=True)
class Generator:
    fn: object
    params: str          # for the reference page
    doc: str
    required: tuple
    optional: tuple = ()


def notch(base, depth, width, center=None, size=10.0):
    """The square [0, size]^2 with a rectangular notch cut from its top edge: `width` wide, `depth`
    deep, centred at x = `center` (default the middle). The thesis' notch is depth 5, width 10/3."""
    for name, value in (("depth", depth), ("width", width), ("size", size)):
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) \
                or value <= 0:
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    center = size / 2 if center is None else center
    left, right = center - width / 2, center + width / 2
    if depth >= size:
        raise ValueError(f"depth {depth:g} must be less than the square's side {size:g}")
    if left <= 0 or right >= size:
        raise ValueError(f"a notch {width:g} wide centred at x = {center:g} does not fit inside the "
                         f"side 0..{size:g}")
    bottom = size - depth
    exterior = [[0.0, 0.0], [size, 0.0], [size, size], [right, size], [right, bottom],
                [left, bottom], [left, size], [0.0, size]]
    return {"region": {"exterior": [[float(x), float(y)] for x, y in exterior]}}


def random_starts(base, seed, min_spacing=None, margin=None):
    """Every agent group of the base scenario placed at random with `seed` (its own positions
    dropped, its count and other placement settings kept); the groups are placed in order, each
    away from the ones before."""
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    out = {}
    for i, count in enumerate(_counts(base)):
        out[f"agents.{i}.positions"] = None
        out[f"agents.{i}.count"] = count
        out[f"agents.{i}.placement.random.seed"] = seed
        if min_spacing is not None:
            out[f"agents.{i}.placement.random.min_spacing"] = min_spacing
        if margin is not None:
            out[f"agents.{i}.placement.random.margin"] = margin
    return out


def _counts(base):
    groups = base.get("agents")
    if not isinstance(groups, list) or not groups:
        raise ValueError("the base scenario has no agent groups to place")
    counts = []
    for i, group in enumerate(groups):
        if not isinstance(group, dict):
            raise ValueError(f"agents.{i} of the base scenario is not a mapping")
        count = group.get("count")
        if count is None:
            positions = group.get("positions")
            if not isinstance(positions, list):
                raise ValueError(f"agents.{i} of the base scenario has neither count nor positions")
            count = len(positions)
        counts.append(count)
    return counts


def cluster_starts(base, seed, x, y, size, min_spacing=0.1):
    """Every agent group of the base scenario started at random inside the square [x, x + size] x
    [y, y + size] (which must lie in the region), `min_spacing` apart: a seeded family of
    clustered starts like the thesis' unit-square start."""
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    for name, value in (("x", x), ("y", y), ("size", size), ("min_spacing", min_spacing)):
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            raise ValueError(f"{name} must be a number, got {value!r}")
    if size <= 0 or min_spacing < 0:
        raise ValueError(f"size must be positive and min_spacing non-negative, got {size!r}, {min_spacing!r}")
    box = shapely.box(x, y, x + size, y + size)
    out, taken = {}, None
    for i, count in enumerate(_counts(base)):
        placed = random_positions(box, count, seed, min_spacing, 0.0, taken)
        if not placed.complete:
            raise ValueError(f"only {len(placed.points)} of agents.{i}'s {count} agents fit in the "
                             f"{size:g} square {min_spacing:g} apart; lower min_spacing or enlarge size")
        taken = placed.points if taken is None else np.concatenate([taken, placed.points])
        out[f"agents.{i}.placement"] = None
        out[f"agents.{i}.count"] = count
        out[f"agents.{i}.positions"] = placed.points.round(12).tolist()
    return out


GENERATORS = {
    "notch": Generator(notch, "`depth`, `width`; optional `center` (default: the middle), `size` "
                       "(default 10)", "`region`: the square [0, size]^2 with a notch `width` wide "
                       "and `depth` deep cut from its top edge (the thesis' notch: depth 5, width "
                       "10/3)", ("depth", "width"), ("center", "size")),
    "random_starts": Generator(random_starts, "`seed`; optional `min_spacing`, `margin`",
                               "`agents.N.positions`, `count`, `placement` of every group: seeded "
                               "random starts (also `repetitions.random_starts`)", ("seed",),
                               ("min_spacing", "margin")),
    "cluster_starts": Generator(cluster_starts, "`seed`, `x`, `y`, `size`; optional `min_spacing` "
                                "(default 0.1)", "`agents.N.positions` of every group: seeded random "
                                "starts inside the square [x, x + size] x [y, y + size] (clustered, like "
                                "the thesis' unit-square start)", ("seed", "x", "y", "size"),
                                ("min_spacing",)),
}
