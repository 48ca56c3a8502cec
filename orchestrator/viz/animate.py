"""Animation of cells and agents moving: GIF (Pillow), plus MP4 where ffmpeg exists."""

import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import animation  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

from orchestrator.errors import HetcovError  # noqa: E402

from . import style  # noqa: E402
from .rundata import RunData, load_run  # noqa: E402

TRAIL_FRAMES = 12


def animate_run(run_dir, out=None, fps=10, frames=100, mp4=True, dpi=80) -> list[Path]:
    """Write RUN/plots/animation.gif (or `out`) and, with ffmpeg on PATH, the same as .mp4."""
    run = run_dir if isinstance(run_dir, RunData) else load_run(run_dir)
    if fps <= 0 or frames < 1:
        raise HetcovError("animate: --fps and --frames must be positive")
    out = Path(out) if out is not None else run.path / "plots" / "animation.gif"
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise HetcovError(f"{out}: animation file must end in .gif or .mp4")
    out.parent.mkdir(parents=True, exist_ok=True)
    idx = run.frame_indices(frames)
    P = run.positions
    kinds = np.asarray(run.kinds).astype(str)
    H_at = np.interp(run.t[idx], run.outer_t, run.H) if len(run.outer_t) else np.full(len(idx), np.nan)

    fig, ax = plt.subplots(figsize=(6, 6), layout="constrained")
    style.draw_region(ax, run.region)
    cells = LineCollection([], colors="0.45", linewidths=0.7, zorder=2)
    ax.add_collection(cells)
    trail_idx = [np.arange(max(0, idx[max(0, f - TRAIL_FRAMES)]), idx[f] + 1) for f in range(len(idx))]
    trails = LineCollection([], colors=[style.kind_style(k)["color"] for k in kinds], linewidths=0.8,
                            alpha=0.7, zorder=4)
    ax.add_collection(trails)
    groups = {}
    size = 40 if run.n <= 30 else 14 if run.n <= 100 else 7
    for kind in sorted(set(kinds)):
        st = style.kind_style(kind)
        groups[kind] = (kinds == kind, ax.scatter([], [], s=size, marker=st["marker"], c=st["color"],
                                                  edgecolors="k", linewidths=0.5, zorder=6, label=st["label"]))
    uni = kinds == "unicycle"
    arrows = None
    if uni.any():
        L = 0.045 * max(np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()))
        p0 = np.nan_to_num(P[0, uni])
        arrows = ax.quiver(p0[:, 0], p0[:, 1], np.zeros(uni.sum()), np.zeros(uni.sum()), angles="xy",
                           scale_units="xy", scale=1, color="darkgreen", width=0.005, zorder=7)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    title = ax.set_title("")

    def draw(f):
        k = idx[f]
        edges, _ = run.cells(P[k])
        cells.set_segments(edges.reshape(-1, 2, 2))
        trails.set_segments(list(P[trail_idx[f]].transpose(1, 0, 2)))
        for sel, sc in groups.values():
            sc.set_offsets(P[k, sel])
        if arrows is not None:
            hd = run.headings[k, uni]
            arrows.set_offsets(np.nan_to_num(P[k, uni]))
            arrows.set_UVC(L * np.cos(hd), L * np.sin(hd))
        title.set_text(f"{run.name}   t = {run.t[k]:7.2f} s   H = {H_at[f]:.4g}")

    draw(0)
    fig.canvas.draw()
    fig.set_layout_engine("none")          # freeze the layout: one draw per frame from here on
    targets = [out]
    if mp4 and out.suffix.lower() == ".gif" and shutil.which("ffmpeg"):
        targets.append(out.with_suffix(".mp4"))
    writers = []
    for target in targets:
        if target.suffix.lower() == ".gif":
            writers.append(animation.PillowWriter(fps=fps))
        elif shutil.which("ffmpeg"):
            writers.append(animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"]))
        else:
            plt.close(fig)
            raise HetcovError(f"{target}: writing MP4 needs ffmpeg on PATH; write a .gif instead")
    try:
        for w, target in zip(writers, targets):
            w.setup(fig, target, dpi=dpi)
        for f in range(len(idx)):
            draw(f)
            for w in writers:
                w.grab_frame()
        for w in writers:
            w.finish()
    finally:
        plt.close(fig)
    return targets
