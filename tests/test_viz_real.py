"""Every viz command on real runs made by `hetcov run` (FMUs, master, recorder): a mixed team on the
square, and the same team jumping (thesis iteration) on the notch."""

import base64
import re

import numpy as np
import pytest
import scipy.io
import yaml
from PIL import Image

from hetcov.cli import main as cli

TEAM = [
    {"kind": "single_integrator", "positions": [[1.0, 1.0], [2.0, 8.5]]},
    {"kind": "double_integrator", "positions": [[8.0, 2.0], [5.5, 4.5]]},
    {"kind": "unicycle", "positions": [[1.5, 4.0], [8.5, 8.5]], "headings": [0.0, 1.5], "controller": "polar"},
]


@pytest.fixture(scope="module")
def real_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("real")
    runs = {}
    for name, extra in (("square", {"timing": {"comm_step": 0.05, "outer_period": 0.05, "stop_time": 3.0}}),
                        ("notch", {"region": {"preset": "notch"}, "control": {"move": "jump"},
                                   "timing": {"comm_step": 1.0, "outer_period": 1.0, "stop_time": 12.0}})):
        sc = {"name": f"viz_real_{name}", "agents": TEAM, **extra}
        path = base / f"{name}.yaml"
        path.write_text(yaml.safe_dump(sc, sort_keys=False))
        assert cli(["run", str(path), "--out", str(base / name), "--quiet", "--plot"]) == 0
        runs[name] = base / name
    return runs


@pytest.mark.slow
def test_real_run_plot_via_run_flag(real_runs):
    for name, figs in (("square", 5), ("notch", 6)):
        pngs = sorted((real_runs[name] / "plots").glob("*.png"))
        assert len(pngs) == figs, [p.name for p in pngs]
        for p in pngs:
            with Image.open(p) as im:
                assert im.format == "PNG" and im.size[0] >= 700 and im.size[1] >= 400


@pytest.mark.slow
def test_real_run_animate_report_export_compare(real_runs, tmp_path):
    run = real_runs["square"]
    z = np.load(run / "timeseries.npz")
    assert cli(["animate", str(run), "--frames", "15", "--out", str(tmp_path / "a.gif"), "--no-mp4"]) == 0
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 15
    assert cli(["report", str(run), "--out", str(tmp_path / "r.html")]) == 0
    page = (tmp_path / "r.html").read_text()
    imgs = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page)
    assert len(imgs) == 5 and all(base64.b64decode(d)[:8] == b"\x89PNG\r\n\x1a\n" for d in imgs)
    assert cli(["export", str(run), "--format", "mat", "--out", str(tmp_path / "r.mat")]) == 0
    m = scipy.io.loadmat(tmp_path / "r.mat")
    for name in ("positions", "headings", "velocities", "setpoints", "masses", "centroids"):
        np.testing.assert_array_equal(m[name], z[name])
    np.testing.assert_array_equal(m["H"].ravel(), z["H"])
    assert cli(["compare", str(run), str(real_runs["notch"]), "--out", str(tmp_path / "cmp")]) == 0
    assert len((tmp_path / "cmp" / "compare.csv").read_text().splitlines()) == 3


@pytest.mark.slow
def test_real_run_raster_cost_agrees_with_exact_cost(real_runs):
    """The cost map's raster integral equals the run's exact H (the picture shows the right thing)."""
    from hetcov.viz import fields, load_run

    run = load_run(real_runs["square"])
    for k, j in ((0, 0), (-1, -1)):
        *_, H = fields.cost_field(run.positions[k], run.density, run.region, res=400)
        assert H == pytest.approx(run.H[j], rel=2e-3)
