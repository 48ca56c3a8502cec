"""docs/figures/geodesic_cells_exact.png: exact geodesic Voronoi cells of 15 random agents on the
`notch` and `L-obstacle` presets (geometry.geodesic_cells): the boundaries between cells are
segments and hyperbola arcs through the reflex corners (green squares).

    python docs/figures/make_geodesic_cells_figure.py
"""

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hetcov.geometry.geodesic import field_for  # noqa: E402
from hetcov.geometry.geodesic_cells import geodesic_cells  # noqa: E402
from hetcov.geometry.region import Region  # noqa: E402

OUT = Path(__file__).resolve().parent / "geodesic_cells_exact.png"


def main():
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5))
    for ax, preset in zip(axes, ("notch", "L-obstacle")):
        region = Region.from_preset(preset)
        P = np.random.default_rng(1).uniform(0, 10, (40, 2))
        P = P[region.contains(P)][:15]
        cells = geodesic_cells(field_for(region, 0.1), P, None, 1.0)
        ax.plot(*region.polygon.exterior.xy, color="black", lw=1.5)
        for line in cells.boundaries(0.02):
            ax.plot(line[:, 0], line[:, 1], color="tab:blue", lw=1)
        ax.plot(P[:, 0], P[:, 1], "o", color="tab:red", ms=4, label="agents")
        ax.plot(*cells.sources[len(P):].T, "s", color="tab:green", ms=5, label="reflex corners")
        ax.set_aspect("equal")
        ax.set_title(f"{preset}: sum of cell areas {cells.mass.sum():.12f}, |Q| {region.area:.12f}",
                     fontsize=9)
    axes[0].legend(loc="upper right", fontsize=8)
    fig.savefig(OUT, dpi=90, bbox_inches="tight")


if __name__ == "__main__":
    main()
