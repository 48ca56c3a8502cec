"""A plain install: the wheel adds one import name, `hetcov`, carries the C sources and scenarios, and
works from a fresh virtual environment in another directory (FMU build, an in-process run, a zenoh
run), with nothing of the checkout on its path."""

import os
import signal
import subprocess
import sys
import urllib.request
import venv
import zipfile
from pathlib import Path

import pytest

from hetcov import contracts as C

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(out), str(ROOT)],
                   check=True, capture_output=True, text=True)
    (path,) = out.glob("hetcov-*.whl")
    return path


@pytest.mark.slow
def test_the_wheel_adds_exactly_one_import_name(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        info = next(n for n in names if n.endswith(".dist-info/top_level.txt"))
        assert z.read(info).decode().split() == ["hetcov"]
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"hetcov"}
    for source in ("hetcov/fmus/common/fmi2_wrapper.c", "hetcov/fmus/common/describe.c",
                   "hetcov/fmus/unicycle/model.c", "hetcov/configs/thesis/ch3_uniform_random.yaml",
                   "hetcov/view/static/index.html", "hetcov/view/static/viewer.js",
                   "hetcov/view/static/viewer.css",
                   "hetcov/configs/studies/polar_vs_projection.yaml", "hetcov/study/worker.py",
                   "hetcov/geometry/segment_basis.c", "hetcov/geometry/gaussian_rays.c"):
        assert source in names, source


@pytest.mark.slow
@pytest.mark.timeout(1800)                 # a whole install into a new environment
def test_a_fresh_environment_elsewhere_builds_and_runs(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", str(wheel)], check=True,
                   capture_output=True, text=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["HETCOV_CACHE"] = str(tmp_path / "cache")            # build the FMUs from the installed sources
    hetcov = [str(env_dir / "bin" / "hetcov")]

    def run(*args):
        proc = subprocess.run(hetcov + list(args), cwd=work, env=env, capture_output=True, text=True,
                              timeout=300)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout

    where = subprocess.run([str(py), "-c", "import hetcov, sys; print(hetcov.__file__); print(sys.path)"],
                           cwd=work, env=env, capture_output=True, text=True, check=True).stdout
    assert str(env_dir) in where.splitlines()[0] and str(ROOT) not in where
    built = run("fmus", "build", "--out", "fmus")
    kernel = subprocess.run([str(py), "-c", "from hetcov.geometry import segment_kernel as k; "
                             "print(k.kernel() is not None, k.unavailable())"],
                            cwd=work, env=env, capture_output=True, text=True, check=True).stdout
    assert kernel.startswith("True"), kernel             # the Gaussian kernel compiled from the wheel
    assert list((tmp_path / "cache" / "native").glob("segment-basis-*.so"))
    assert all((work / "fmus" / f"{kind}.fmu").is_file() for kind in C.KINDS), built
    scenario = work / "s.yaml"
    scenario.write_text((ROOT / "configs" / "thesis" / "ch3_uniform_random.yaml").read_text())
    run("run", str(scenario), "--set", "timing.stop_time=1", "--out", "local", "--quiet")
    run("run", str(scenario), "--set", "timing.stop_time=1", "--out", "bus", "--transport", "zenoh", "--quiet")
    import json
    local = json.loads((work / "local" / C.SUMMARY_FILE).read_text())
    bus = json.loads((work / "bus" / C.SUMMARY_FILE).read_text())
    assert local["status"] == bus["status"] == "completed"
    assert local["cost_final"] == bus["cost_final"]
    viewer = subprocess.Popen(hetcov + ["view", "local", "--listen", "127.0.0.1:0"], cwd=work, env=env,
                              stderr=subprocess.PIPE, text=True)
    try:                                                     # the page is served from the installed package
        url = viewer.stderr.readline().split(" at ")[1].split()[0]
        with urllib.request.urlopen(url + "static/viewer.js", timeout=10) as r:
            assert b"__hetcov" in r.read()
    finally:
        viewer.send_signal(signal.SIGINT)
        assert viewer.wait(30) == 0
    (work / "study.yaml").write_text("scenario: s.yaml\nset: {timing.stop_time: 1}\n"
                                     "axes: [{name: law, key: agents.2.controller, values: [polar, projection]}]\n")
    out = run("study", "study.yaml", "--workers", "2", "--out", "study")      # worker processes, installed hetcov
    assert "2 of 2 runs finished" in out and "on 2 worker processes" in out
    assert (work / "study" / C.RESULTS_CSV).read_text().count(",completed,") == 2
