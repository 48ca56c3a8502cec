"""docs/figures/external_plant_paths.png: the unicycles' paths of configs/examples/external_plant.yaml
with the wheel-motor lag (motor_tau 0.3 s) and without it (motor_tau 0), and those of hetcov's own
unicycle FMU in the same team (configs/thesis/ch3_uniform_random.yaml).

    python configs/examples/fmus/build.py
    hetcov run configs/examples/external_plant.yaml --out runs/lag --quiet
    hetcov run configs/examples/external_plant.yaml --out runs/nolag --quiet --set agents.2.components.1.set.motor_tau=0
    hetcov run configs/thesis/ch3_uniform_random.yaml --out runs/ch3 --quiet
    python docs/figures/make_external_plant_figure.py runs/lag runs/nolag runs/ch3
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from hetcov.results.reader import read_run  # noqa: E402

OUT = Path(__file__).resolve().parent / "external_plant_paths.png"
STYLES = (("external plant, motor lag 0.3 s", "C3", "-"), ("external plant, no lag", "C0", "--"),
          ("hetcov's unicycle FMU", "0.55", ":"))


def main(runs):
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    for run, (label, color, style) in zip(runs, STYLES):
        r = read_run(run)
        kinds = list(r["kinds"])
        uni = [i for i, k in enumerate(kinds) if k == "unicycle"]
        p = r["positions"]
        for j, i in enumerate(uni):
            ax.plot(p[:, i, 0], p[:, i, 1], style, color=color, lw=1.4, label=label if j == 0 else None)
            ax.plot(*p[-1, i], "o", color=color, ms=4)
        if run == runs[0]:
            ax.plot(p[0, uni, 0], p[0, uni, 1], "k^", ms=6, label="start")
    ax.set(xlim=(0, 10), ylim=(0, 10), aspect="equal", xlabel="x (m)", ylabel="y (m)",
           title="The five unicycles of the thesis team (ch3_uniform_random)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT, dpi=110)
    print(OUT)


if __name__ == "__main__":
    main(sys.argv[1:])
