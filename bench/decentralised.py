"""The outer step of one agent of a decentralised team (control.local: its own cell from the poses it
knows) against the centralised step of the whole team (the same function with everyone hearing
everyone), for 15 and 60 agents in the square under bench/outer_step.py's 16-Gaussian mixture. With
unlimited range an agent computes the team's whole diagram (the central cost, once per agent); with a
range (3 m for 15 agents, scaled with the cell size) it needs only its neighbours' limited-range cells.
`error` = max |C - C_ref| / region diameter against the team's cells (limited-range cells of all)."""

import numpy as np

from hetcov.bench.common import median_ms, row
from hetcov.bench.outer_step import scene
from hetcov.bench.runner import table
from hetcov.control.hearing import Perfect
from hetcov.control.local import local_cells
from hetcov.density.base import cell_moments
from hetcov.geometry.limited import limited_voronoi_cells

SIZES = (15, 60)


def run(quick=False):
    region, dens = scene()
    d = dens["mixture16"]
    repeat = 3 if quick else 7
    rows = []
    rng = np.random.default_rng(7)
    for n in SIZES:
        p = np.zeros((n, 5))
        p[:, :2] = rng.uniform(0.5, 9.5, (n, 2))
        everyone = np.ones(n, bool)
        net = Perfect()
        net.send(0, 0.0, p, everyone)
        views = net.views(0.0)
        central = local_cells(views, everyone, region, d)
        t = median_ms(lambda: local_cells(views, everyone, region, d), repeat=repeat)
        rows.append(row("decentralised_step", n, "central: the team's step", t, 0.0))
        me = np.zeros(n, bool)
        me[0] = True
        one = local_cells(views, me, region, d)
        err = float(np.abs(one.centroid[0] - central.centroid[0]).max()) / region.diameter
        t = median_ms(lambda: local_cells(views, me, region, d), repeat=repeat)
        rows.append(row("decentralised_step", n, "one agent, unlimited range", t, err))
        r = 1.5 * np.sqrt(15 / n)                                    # range 2r: 3 m for 15 agents
        ref = cell_moments(d, limited_voronoi_cells(p[:, :2], region, r)).centroid
        heard = np.linalg.norm(p[:, :2] - p[0, :2], axis=1) <= 2 * r
        one = local_cells(views, me, region, d, r)
        err = float(np.abs(one.centroid[0] - ref[0]).max()) / region.diameter
        t = median_ms(lambda: local_cells(views, me, region, d, r), repeat=repeat)
        rows.append(row("decentralised_step", n, f"one agent, range {2 * r:.2g} m ({heard.sum() - 1} heard)",
                        t, err))
    return rows


if __name__ == "__main__":
    print(table(run()))
