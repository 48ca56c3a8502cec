"""Seeded random placement of agents inside a region (rejection sampling, minimum spacing)."""

import numpy as np
import shapely


def random_positions(polygon, count, seed, min_spacing=0.0, margin=0.0, taken=None, max_batches=200):
    """`count` points uniformly in `polygon` (shapely), at least `min_spacing` from each other and
    from `taken` (k, 2), and at least `margin` from the boundary. Deterministic for a given seed.
    Returns None when the constraints cannot be met."""
    rng = np.random.default_rng(seed)
    inner = polygon.buffer(-margin) if margin > 0 else polygon
    if inner.is_empty:
        return None
    shapely.prepare(inner)
    xmin, ymin, xmax, ymax = inner.bounds
    placed = [] if taken is None else [np.asarray(p, float) for p in np.asarray(taken).reshape(-1, 2)]
    out = []
    batch = max(64, 8 * count)
    for _ in range(max_batches):
        cand = rng.uniform((xmin, ymin), (xmax, ymax), size=(batch, 2))
        cand = cand[shapely.contains_xy(inner, cand[:, 0], cand[:, 1])]
        for q in cand:
            if min_spacing > 0 and placed and np.min(np.hypot(*(np.asarray(placed) - q).T)) < min_spacing:
                continue
            placed.append(q)
            out.append(q)
            if len(out) == count:
                return np.array(out)
    return None
