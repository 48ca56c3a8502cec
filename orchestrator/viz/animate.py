"""Animation of cells and agents moving: GIF (Pillow), plus MP4 where ffmpeg exists.

The static part (region, obstacles, axes, legend) is rendered once; each frame restores it and
draws only the moving artists (blitting on the Agg canvas), so a 200-agent run animates quickly."""

import shutil
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from PIL import Image  # noqa: E402

from hetcov.contracts import PLOTS_DIR  # noqa: E402
from hetcov.errors import HetcovError, writing  # noqa: E402
from hetcov.results.manifest import record  # noqa: E402

from . import style  # noqa: E402
from .rundata import RunData, load_run  # noqa: E402

TRAIL_FRAMES = 12


def animate_run(run_dir, out=None, fps=10, frames=100, mp4=True, dpi=80) -> list[Path]:
    """Write RUN/plots/animation.gif (or `out`, .gif or .mp4) and, with ffmpeg on PATH, also the
    .mp4 beside a GIF. Returns the files written."""
    run = run_dir if isinstance(run_dir, RunData) else load_run(run_dir)
    if fps <= 0 or frames < 1:
        raise HetcovError("animate: --fps and --frames must be positive")
    out = Path(out) if out is not None else run.path / PLOTS_DIR / "animation.gif"
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise HetcovError(f"{out}: animation file must end in .gif or .mp4")
    ffmpeg = find_ffmpeg()
    if out.suffix.lower() == ".mp4" and not ffmpeg:
        raise HetcovError(f"{out}: writing MP4 needs ffmpeg (on PATH, or pip install imageio-ffmpeg); write a .gif instead")
    with writing(out, "; write the animation elsewhere with --out FILE"):
        out.parent.mkdir(parents=True, exist_ok=True)
        images = render_frames(run, run.frame_indices(frames), dpi)
        written = []
        if out.suffix.lower() == ".gif":
            write_gif(images, out, fps)
            written.append(out)
            if mp4 and ffmpeg:
                written.append(write_mp4(images, out.with_suffix(".mp4"), fps, ffmpeg))
        else:
            written.append(write_mp4(images, out, fps, ffmpeg))
        record(run.path, *written)
    return written


def render_frames(run, idx, dpi=80):
    """RGB frames (PIL images) of the run at time indices `idx`."""
    P = run.positions
    kinds = np.asarray(run.kinds).astype(str)
    n = run.n
    H_at = np.interp(run.t[idx], run.outer_t, run.H) if len(run.outer_t) else np.full(len(idx), np.nan)
    fig, ax = plt.subplots(figsize=(6, 6), layout="constrained", dpi=dpi)
    style.draw_region(ax, run.region)
    style.fit_view(ax, run.region, P[idx])
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    size = 40 if n <= 30 else 14 if n <= 100 else 7
    for kind in style.kinds_in_order(kinds):          # legend proxies; the moving markers are drawn per frame
        st = style.kind_style(kind)
        ax.scatter([], [], s=40, marker=st["marker"], c=st["color"], edgecolors="k", linewidths=0.5,
                   label=st["label"])
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    title = ax.set_title(f"{run.name}   t = {run.t[-1]:7.2f} s   H = {np.nanmax(H_at):.4g}")
    fig.canvas.draw()
    fig.set_layout_engine("none")
    title.set_animated(True)                 # animated artists are left out of canvas.draw()
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    (cells,) = ax.plot([], [], color="0.45", lw=0.7, zorder=2, animated=True)   # NaN-separated: fast
    trails = LineCollection([], colors=[style.kind_style(k)["color"] for k in kinds], linewidths=0.8,
                            alpha=0.7, zorder=4, animated=True)
    ax.add_collection(trails)
    groups = []
    for kind in style.kinds_in_order(kinds):
        st = style.kind_style(kind)
        groups.append((kinds == kind, ax.scatter(P[0, kinds == kind, 0], P[0, kinds == kind, 1], s=size,
                                                 marker=st["marker"], c=st["color"], edgecolors="k",
                                                 linewidths=0.5, zorder=6, animated=True)))
    uni = kinds == "unicycle"
    arrows = None
    L = style.arrow_length(ax, n)
    if uni.any():
        p0 = np.nan_to_num(P[0, uni])
        arrows = ax.quiver(p0[:, 0], p0[:, 1], np.zeros(uni.sum()), np.zeros(uni.sum()), angles="xy",
                           scale_units="xy", scale=1, color="darkgreen", width=style.arrow_width(n),
                           zorder=7, animated=True)
    start = [idx[max(0, f - TRAIL_FRAMES)] for f in range(len(idx))]
    images = []
    try:
        for f, k in enumerate(idx):
            edges, _ = run.cells(P[k], run.t[k])
            seg = np.full((len(edges), 3, 2), np.nan)
            seg[:, 0], seg[:, 1] = edges[:, :2], edges[:, 2:]
            cells.set_data(seg[..., 0].ravel(), seg[..., 1].ravel())
            trails.set_segments(list(P[start[f]:k + 1].transpose(1, 0, 2)))
            for sel, sc in groups:
                sc.set_offsets(P[k, sel])
            if arrows is not None:
                hd = run.headings[k, uni]
                arrows.set_offsets(np.nan_to_num(P[k, uni]))
                arrows.set_UVC(L * np.cos(hd), L * np.sin(hd))
            title.set_text(f"{run.name}   t = {run.t[k]:7.2f} s   H = {H_at[f]:.4g}")
            canvas.restore_region(background)
            for artist in (cells, trails, *[g[1] for g in groups], *([arrows] if arrows else []), title):
                fig.draw_artist(artist)
            images.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy()))
    finally:
        plt.close(fig)
    return images


def write_gif(images, path, fps):
    """One shared fast-octree palette for all frames: small files, quick to write."""
    palette = images[0].quantize(colors=128, method=Image.Quantize.FASTOCTREE)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=max(1, int(round(1000 / fps))),
                   loop=0, optimize=False)
    return path


def find_ffmpeg():
    """ffmpeg on PATH, else the one the imageio-ffmpeg package ships (`pip install hetcov[video]`)."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


def write_mp4(images, path, fps, ffmpeg):
    w, h = images[0].size
    cmd = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
           "-r", f"{fps:g}", "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264",
           "-pix_fmt", "yuv420p", str(path)]
    proc = subprocess.run(cmd, input=b"".join(im.tobytes() for im in images), capture_output=True)
    if proc.returncode != 0:
        raise HetcovError(f"{path}: ffmpeg failed: {proc.stderr.decode(errors='replace').strip().splitlines()[-1:]}")
    return path
