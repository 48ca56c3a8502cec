"""Pictures, animation, HTML report, exports and comparisons of run directories.

Everything here reads a run directory (docs/DESIGN.md, "Run directory") through `load_run`;
nothing here runs a simulation."""

from .rundata import RunData, load_run

__all__ = ["RunData", "load_run", "plot_run"]


def plot_run(run_dir, out_dir=None, fmt="png"):
    """Write every figure that fits the run (PNG by default); returns the paths written."""
    from .plots import plot_run as _plot_run     # matplotlib loads only when figures are made

    return _plot_run(run_dir, out_dir, fmt)
