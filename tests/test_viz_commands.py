"""Every viz command on small run directories: files of the right kind and size, exact round trips."""

import base64
import io
import re
import shutil

import imageio_ffmpeg  # noqa: F401 (in the test extra: animate's mp4 needs no system ffmpeg)
import numpy as np
import pytest
import scipy.io
import yaml
from PIL import Image

from hetcov.scenario.schema import Density
from hetcov.cli import main as cli
from hetcov.viz import animate, fields, load_run
from hetcov.viz.export import mat_variables
from hetcov.viz.plots import plot_run
from test_viz_fixture import make_run_dir

FIG_SIZES = {"density": (11, 4.6), "positions": (11, 5.4), "cost_map": (11, 4.8), "cost_vs_time": (7, 4.4),
             "cost_vs_iteration": (7, 4.4), "parameter_error": (11, 4.2), "outside": (16, 5)}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("viz")
    return {"plain": make_run_dir(base / "plain", n=7, steps=40),
            "adaptive": make_run_dir(base / "adaptive", n=6, steps=30, adaptive=True),
            "nonconvex": make_run_dir(base / "nonconvex", n=6, steps=30, nonconvex=True)}


def _png_size(path):
    with Image.open(path) as im:
        assert im.format == "PNG"
        return im.size


@pytest.mark.parametrize("kind,expected", [
    ("plain", {"density", "positions", "cost_map", "cost_vs_time", "cost_vs_iteration"}),
    pytest.param("adaptive", {"density", "positions", "cost_map", "cost_vs_time", "cost_vs_iteration",
                  "parameter_error", "estimated_densities"}, marks=pytest.mark.slow),
    pytest.param("nonconvex", {"density", "positions", "cost_map", "cost_vs_time", "cost_vs_iteration", "outside"},
                 marks=pytest.mark.slow),
])
def test_plot_writes_every_figure_at_its_size(runs, kind, expected, capsys):
    assert cli(["plot", str(runs[kind])]) == 0
    printed = capsys.readouterr().out.split()
    files = {p.stem: p for p in (runs[kind] / "plots").glob("*.png")}
    assert set(files) == expected and len(printed) == len(expected)
    for stem, path in files.items():
        assert path.stat().st_size > 10_000
        w, h = _png_size(path)
        if stem in FIG_SIZES:
            fw, fh = FIG_SIZES[stem]
            assert (w, h) == (round(fw * 110), round(fh * 110)), stem
        else:
            assert w > 300 and h > 300


@pytest.mark.slow
def test_plot_out_dir_and_api(runs, tmp_path):
    written = plot_run(runs["plain"], tmp_path / "figs")
    assert [p.parent for p in written] == [tmp_path / "figs"] * len(written) and len(written) == 5


@pytest.mark.slow
def test_npz_and_csv_fallback_agree(runs, tmp_path):
    run_dir = shutil.copytree(runs["adaptive"], tmp_path / "interrupted")
    (run_dir / "timeseries.npz").unlink()
    (run_dir / "summary.json").unlink()
    with open(run_dir / "agents.csv", "a") as f:
        f.write("3.1,0,single_integrator,1.0,2.")        # cut off mid-row, as after a kill
    a, b = load_run(runs["adaptive"]), load_run(run_dir)
    assert (a.source, b.source) == ("npz", "csv") and b.status == "interrupted"
    np.testing.assert_allclose(b.t, a.t)
    for name in ("positions", "headings", "velocities", "setpoints", "masses"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(b.H, a.H, rtol=1e-11)
    np.testing.assert_allclose(b.extras["param_error"], a.extras["param_error"], rtol=1e-11)
    assert list(b.kinds) == list(a.kinds)
    assert cli(["plot", str(run_dir)]) == 0            # figures from an interrupted run


def test_csv_fallback_drops_an_incomplete_last_step(runs, tmp_path):
    run_dir = shutil.copytree(runs["plain"], tmp_path / "cut")
    (run_dir / "timeseries.npz").unlink()
    lines = (run_dir / "agents.csv").read_text().splitlines()
    (run_dir / "agents.csv").write_text("\n".join(lines[:-3]) + "\n")   # last step lost 3 of 7 agents
    run = load_run(run_dir)
    assert run.positions.shape == (40, 7, 2) and np.isfinite(run.positions).all()


def test_animate_gif_frames(runs, tmp_path):
    out = tmp_path / "a.gif"
    assert cli(["animate", str(runs["plain"]), "--frames", "12", "--fps", "5", "--out", str(out), "--no-mp4"]) == 0
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == 12 and im.size == (480, 480)
        frames = []
        for k in (0, 11):
            im.seek(k)
            frames.append(np.asarray(im.convert("L"), float))
    assert np.abs(frames[0] - frames[1]).mean() > 1.0      # agents and cells moved


def test_animate_fewer_steps_than_frames(tmp_path):
    run = make_run_dir(tmp_path / "short", n=4, steps=6)
    out = tmp_path / "b.gif"
    assert cli(["animate", str(run), "--frames", "500", "--out", str(out), "--no-mp4"]) == 0
    with Image.open(out) as im:
        assert im.n_frames == 7                              # every one of the 7 samples


@pytest.mark.slow
def test_report_embeds_every_figure(runs):
    assert cli(["report", str(runs["adaptive"])]) == 0
    page = (runs["adaptive"] / "report.html").read_text()
    images = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", page)
    assert len(images) == 7
    for data in images:
        with Image.open(io.BytesIO(base64.b64decode(data))) as im:
            assert im.format == "PNG" and im.size[0] >= 700
    assert "src='http" not in page and "<link" not in page      # self-contained
    assert "viz_fixture_adaptive" in page and "parameter_error_final" in page and "centers:" in page


def test_export_mat_round_trip(runs, tmp_path):
    out = tmp_path / "run.mat"
    assert cli(["export", str(runs["adaptive"]), "--format", "mat", "--out", str(out)]) == 0
    m = scipy.io.loadmat(out)
    z = np.load(runs["adaptive"] / "timeseries.npz")
    for name in ("positions", "headings", "velocities", "setpoints", "masses", "centroids", "a_hat"):
        np.testing.assert_array_equal(m[name], z[name])
    for name in ("t", "H", "H_centroid", "param_error", "outer_t"):
        np.testing.assert_array_equal(m[name].ravel(), z[name])
        assert m[name].shape == (len(z[name]), 1)             # column vectors, as MATLAB users expect
    assert [str(k[0]) for k in m["kinds"].ravel()] == list(z["kinds"])
    np.testing.assert_array_equal(m["final_a_hat"], np.load(runs["adaptive"] / "final_estimates.npz")["a_hat"])
    summary = m["summary"][0, 0]
    assert summary["status"][0] == "completed" and float(summary["cost_final"][0, 0]) == pytest.approx(
        load_run(runs["adaptive"]).summary["cost_final"], rel=1e-15)
    for key in m:
        if not key.startswith("__"):
            assert re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,62}", key)
    assert all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,62}", k) for k in mat_variables(load_run(runs["adaptive"])))


def test_export_csv_round_trip(runs, tmp_path):
    out = tmp_path / "traj.csv"
    assert cli(["export", str(runs["nonconvex"]), "--format", "csv", "--out", str(out)]) == 0
    z = np.load(runs["nonconvex"] / "timeseries.npz")
    K, n = z["positions"].shape[:2]
    header = out.read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "id", "kind"] and header[-1] == "outside_distance"
    cols = [i for i, h in enumerate(header) if h != "kind"]
    table = np.loadtxt(out, delimiter=",", skiprows=1, usecols=cols)
    assert table.shape == (K * n, len(header) - 1)
    np.testing.assert_allclose(table[:, 2:4].reshape(K, n, 2), z["positions"], rtol=1e-9)
    excursions = np.load(runs["nonconvex"] / "excursions.npz")
    np.testing.assert_allclose(table[:, -1].reshape(K, n), excursions["outside_distance"], rtol=1e-9, atol=1e-12)
    outer = np.loadtxt(tmp_path / "traj_outer.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(outer[:, 1], z["H"], rtol=1e-11)


def test_compare_table_and_overlay(runs, tmp_path, capsys):
    dirs = [str(runs[k]) for k in ("plain", "adaptive", "nonconvex")]
    assert cli(["compare", *dirs, "--out", str(tmp_path / "cmp")]) == 0
    text = capsys.readouterr().out
    for name in ("viz_fixture ", "viz_fixture_adaptive", "viz_fixture_nonconvex"):
        assert name in text
    rows = (tmp_path / "cmp" / "compare.csv").read_text().splitlines()
    assert len(rows) == 4 and rows[0].startswith("run,status,agents")
    assert _png_size(tmp_path / "cmp" / "compare_cost.png") == (1320, 506)
    assert (tmp_path / "cmp" / "compare_param_error.png").stat().st_size > 10_000


@pytest.mark.parametrize("setup,message", [
    (lambda d: None, "no such directory"),
    (lambda d: d.mkdir(), "no scenario.yaml"),
    (lambda d: (d.mkdir(), (d / "scenario.yaml").write_text("name: x\n")), "no trajectories"),
    (lambda d: (d.mkdir(), (d / "scenario.yaml").write_text("a: [1,\n")), "not valid YAML"),
])
@pytest.mark.parametrize("command", [["plot"], ["animate"], ["report"], ["export", "--format", "mat"], ["compare"]])
def test_bad_run_dir_is_one_line_exit_2(tmp_path, capsys, setup, message, command):
    d = tmp_path / "run"
    setup(d)
    assert cli([command[0], str(d), *command[1:]]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message in err and "Traceback" not in err


def test_raster_cost_matches_closed_form():
    """One agent at the centre of [0,10]^2, uniform phi = 1/100: H = 1/2 * (2 * 10 * 250/3) / 100."""
    from hetcov.density import make_density
    from hetcov.geometry.region import Region

    region = Region.from_preset("square")
    density = make_density(Density.parse({"kind": "uniform"}), region)
    *_, H = fields.cost_field(np.array([[5.0, 5.0]]), density, region.polygon, res=400)
    assert H == pytest.approx(25 / 3, rel=1e-4)


def test_time_outside_closed_form():
    t = np.arange(11) * 0.5
    d = np.zeros((11, 3))
    d[2:6, 1] = 0.3                      # outside over [1.0, 3.0)
    d[10, 2] = 1.0                       # only at the last sample: no time yet
    np.testing.assert_allclose(fields.time_outside(t, d), [0.0, 2.0, 0.0])


def test_cells_partition_the_region(runs):
    """Cells from the run's geometry tile the region (areas by the shoelace formula over the edges)."""
    run = load_run(runs["nonconvex"])
    pts = run.positions[-1]
    pts = pts[run.region.contains(__import__("shapely").points(pts))]
    edges, owner = run.cells(pts)
    cross = edges[:, 0] * edges[:, 3] - edges[:, 2] * edges[:, 1]
    areas = 0.5 * np.bincount(owner, weights=cross, minlength=len(pts))
    assert areas.min() > 0 and areas.sum() == pytest.approx(run.region.area, rel=1e-9)
    for i in range(len(pts)):                # the cell of i is where i is the nearest agent
        cell = np.vstack([edges[owner == i, :2]])
        probe = 0.5 * (cell.mean(axis=0) + pts[i])
        assert np.argmin(((pts - probe) ** 2).sum(-1)) == i


def test_animate_mp4_beside_gif(runs, tmp_path):
    out = tmp_path / "c.gif"
    assert cli(["animate", str(runs["plain"]), "--frames", "8", "--out", str(out)]) == 0
    mp4 = out.with_suffix(".mp4")
    assert mp4.stat().st_size > 1000 and mp4.read_bytes()[4:8] == b"ftyp"


def test_animate_mp4_without_ffmpeg_is_a_user_error(runs, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))          # a PATH without ffmpeg
    monkeypatch.setattr(animate, "find_ffmpeg", lambda: None)
    assert cli(["animate", str(runs["plain"]), "--out", str(tmp_path / "x.mp4")]) == 2
    assert "ffmpeg" in capsys.readouterr().err


@pytest.mark.slow
def test_plot_vector_formats(runs, tmp_path):
    assert cli(["plot", str(runs["plain"]), "--out", str(tmp_path / "pdf"), "--format", "pdf"]) == 0
    pdfs = sorted((tmp_path / "pdf").glob("*.pdf"))
    assert len(pdfs) == 5 and all(p.read_bytes()[:5] == b"%PDF-" for p in pdfs)


@pytest.mark.slow
def test_region_with_holes_exports_and_plots(runs, tmp_path):
    import yaml

    run_dir = shutil.copytree(runs["plain"], tmp_path / "holes")
    sc = yaml.safe_load((run_dir / "scenario.yaml").read_text())
    hole_a = [[4, 4], [4, 5], [5, 5], [5, 4]]
    hole_b = [[7, 7], [7, 8], [8, 8], [8, 7]]
    sc["region"] = {"exterior": [[0, 0], [10, 0], [10, 10], [0, 10]], "holes": [hole_a, hole_b]}
    (run_dir / "scenario.yaml").write_text(yaml.safe_dump(sc))
    run = load_run(run_dir)
    assert run.region.area == pytest.approx(98.0) and run.is_nonconvex
    out = tmp_path / "h.mat"
    assert cli(["export", str(run_dir), "--format", "mat", "--out", str(out)]) == 0
    m = scipy.io.loadmat(out)
    holes = [np.asarray(h, float) for h in m["region_holes"].ravel()]
    assert len(holes) == 2 and all(h.shape == (4, 2) for h in holes)
    assert {tuple(np.round(h.mean(axis=0), 6)) for h in holes} == {(4.5, 4.5), (7.5, 7.5)}
    np.testing.assert_allclose(np.abs(m["region_exterior"]).max(), 10.0)
    assert "outside" in {p.stem for p in plot_run(run)}


def test_outside_data_prefers_the_controllers_monitor(runs, tmp_path):
    """excursions.npz (the non-convex controller's monitor) and its per-agent summary lists win over
    distances recomputed from the sampled positions."""
    import json

    from hetcov.viz.plots import outside_data

    run_dir = shutil.copytree(runs["nonconvex"], tmp_path / "mon")
    z = np.load(run_dir / "timeseries.npz")
    t = np.linspace(0, 3, 7)
    d = np.zeros((7, z["positions"].shape[1]))
    d[1:4, 2] = 0.25
    np.savez(run_dir / "excursions.npz", t=t, outside_distance=d)
    t_out, _, tout, exc = outside_data(load_run(run_dir))
    np.testing.assert_array_equal(t_out, t)
    np.testing.assert_allclose(tout, np.where(np.arange(d.shape[1]) == 2, 1.5, 0.0))
    np.testing.assert_allclose(exc, d.max(axis=0))
    summary = json.loads((run_dir / "summary.json").read_text())
    summary["time_outside_per_agent"] = list(range(d.shape[1]))
    (run_dir / "summary.json").write_text(json.dumps(summary))
    np.testing.assert_allclose(outside_data(load_run(run_dir))[2], np.arange(d.shape[1]))


def test_run_cut_before_the_first_outer_row(runs, tmp_path, capsys):
    run_dir = shutil.copytree(runs["plain"], tmp_path / "early")
    for name in ("timeseries.npz", "summary.json", "outer.csv"):
        (run_dir / name).unlink()
    run = load_run(run_dir)
    assert run.source == "csv" and len(run.H) == 0 and run.positions.shape == (41, 7, 2)
    assert {p.stem for p in plot_run(run, tmp_path / "p")} == {"density", "positions", "cost_map"}
    (run_dir / "agents.csv").write_text("t,id,kind,x,y,heading,vx,vy,x_ref,y_ref,mass\n")
    assert cli(["plot", str(run_dir)]) == 2
    assert "no time steps" in capsys.readouterr().err


@pytest.mark.slow
def test_report_with_animation(runs, tmp_path):
    out = tmp_path / "r.html"
    assert cli(["report", str(runs["plain"]), "--out", str(out), "--animation"]) == 0
    page = out.read_text()
    gif = re.findall(r"data:image/gif;base64,([A-Za-z0-9+/=]+)", page)
    assert len(gif) == 1
    with Image.open(io.BytesIO(base64.b64decode(gif[0]))) as im:
        assert im.n_frames == 41


def test_lost_agent_with_nan_rows(runs, tmp_path):
    """An agent lost mid-run (NaN samples from then on): every command still works, the agent gets
    no final cell and is marked lost."""
    import json

    run_dir = shutil.copytree(runs["plain"], tmp_path / "lost")
    z = dict(np.load(run_dir / "timeseries.npz"))
    for key in ("positions", "headings", "velocities", "setpoints", "masses", "centroids"):
        z[key][20:, 3] = np.nan
    np.savez(run_dir / "timeseries.npz", **z)
    summary = json.loads((run_dir / "summary.json").read_text())
    summary["agents_lost"] = [{"id": 3, "time": 2.0}]
    (run_dir / "summary.json").write_text(json.dumps(summary))
    run = load_run(run_dir)
    edges, owner = run.cells(run.positions[-1])
    assert 3 not in set(owner) and len(set(owner)) == 6
    assert len(plot_run(run, tmp_path / "p")) == 5
    assert cli(["animate", str(run_dir), "--frames", "6", "--out", str(tmp_path / "l.gif"), "--no-mp4"]) == 0
    assert cli(["export", str(run_dir), "--format", "mat", "--out", str(tmp_path / "l.mat")]) == 0
    m = scipy.io.loadmat(tmp_path / "l.mat")
    assert np.isnan(m["positions"][20:, 3]).all() and m["agents_lost"].tolist() == [[3.0, 2.0]]


def test_a_run_whose_fmu_is_missing_here_still_plots(runs, tmp_path):
    """A run directory copied to a machine without the user's FMU: region, density and cells are
    rebuilt from the resolved scenario alone."""
    import shutil

    copy = tmp_path / "copied"
    shutil.copytree(runs["nonconvex"], copy)
    sc = yaml.safe_load((copy / "scenario.yaml").read_text())
    sc["agents"][0]["fmu"] = str(tmp_path / "not_here.fmu")
    (copy / "scenario.yaml").write_text(yaml.safe_dump(sc, sort_keys=False))
    run, original = load_run(copy), load_run(runs["nonconvex"])
    assert run._scenario_obj is None
    assert run.region.symmetric_difference(original.region).area < 1e-12
    q = np.random.default_rng(0).uniform(0.2, 9.8, (200, 2))
    np.testing.assert_allclose(run.density(q), original.density(q))
    pts = run.positions[-1]
    pts = pts[shapely_contains(run.region, pts)]
    np.testing.assert_allclose(_areas(*run.cells(pts), len(pts)), _areas(*original.cells(pts), len(pts)))
    assert plot_run(copy)


def shapely_contains(polygon, pts):
    import shapely

    return shapely.contains_xy(polygon, pts[:, 0], pts[:, 1])


def _areas(edges, owner, n):
    cross = edges[:, 0] * edges[:, 3] - edges[:, 2] * edges[:, 1]
    return 0.5 * np.bincount(owner, weights=cross, minlength=n)
