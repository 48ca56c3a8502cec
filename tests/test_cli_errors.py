"""The command line's edge: an internal error is one line (its traceback with --debug); read-only
file systems, damaged run files and runs that a fault ended at t = 0 are one line with the right exit
code; tolerance 0 runs to stop_time; the example-FMU builder says what to install."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hetcov import cli

ROOT = Path(__file__).resolve().parents[1]
CH3 = ROOT / "configs" / "thesis" / "ch3_uniform_random.yaml"
SMALL = "agents:\n  - kind: single_integrator\n    positions: [[1, 1], [2, 2], [8, 8]]\ntiming: {stop_time: 0.5}\n"
READERS = [["plot"], ["report"], ["export", "--format", "csv"], ["export", "--format", "mat"], ["animate"]]


def hetcov(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def run_dir(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(SMALL)
    out = tmp_path / "run"
    assert hetcov(capsys, "run", tmp_path / "s.yaml", "--out", out, "--quiet")[0] == 0
    return out


def test_an_internal_error_is_one_line_and_debug_shows_the_traceback(run_dir, capsys, monkeypatch):
    import importlib
    plots = importlib.import_module("hetcov.viz.plots")

    def broken(*args, **kwargs):
        raise ZeroDivisionError("float division by zero\nsecond line")

    monkeypatch.setattr(plots, "plot_run", broken)
    code, out, err = hetcov(capsys, "plot", run_dir)
    assert code == 1 and out == ""
    assert err == ("hetcov: internal error: ZeroDivisionError: float division by zero second line "
                   "(rerun with --debug for the traceback)\n")
    for args in (["--debug", "plot", run_dir], ["plot", run_dir, "--debug"]):
        code, _, err = hetcov(capsys, *args)
        assert code == 1 and err.startswith("Traceback (most recent call last):")
        assert "in broken" in err and err.endswith("hetcov: internal error: ZeroDivisionError: float division "
                                                   "by zero second line\n")


def _read_only(path, *command, cwd):
    """Run `hetcov COMMAND` as a real process in a private mount namespace where `path` is mounted
    read-only (a bind mount, or an empty read-only tmpfs if `path` does not exist yet). The mounts
    vanish with the namespace."""
    if os.geteuid() != 0:
        pytest.skip("needs root: the read-only file system is a mount in a private namespace")
    path = Path(path)
    if path.exists():
        mount = f"mount --bind '{path}' '{path}' && mount -o remount,bind,ro '{path}'"
    else:
        path.mkdir(parents=True)
        mount = f"mount -t tmpfs -o ro,size=1m tmpfs '{path}'"
    hetcov_cmd = " ".join(f"'{a}'" for a in [sys.executable, "-m", "hetcov.cli", *map(str, command)])
    return subprocess.run(["unshare", "--mount", "sh", "-c", f"{mount} && exec {hetcov_cmd}"], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_read_only_file_systems_are_one_line(run_dir, tmp_path):
    proc = _read_only(tmp_path / "ro", "run", tmp_path / "s.yaml", "--out", tmp_path / "ro" / "run", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == f"hetcov: error: --out {tmp_path}/ro/run: cannot write the run directory: Read-only file system\n"
    for command in READERS:
        proc = _read_only(run_dir, command[0], run_dir, *command[1:], cwd=tmp_path)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
        assert "cannot write: Read-only file system; write" in proc.stderr and "elsewhere with --out" in proc.stderr
    # written elsewhere, a read-only run is reported and exported all the same
    proc = _read_only(run_dir, "report", run_dir, "--out", tmp_path / "report.html", cwd=tmp_path)
    assert proc.returncode == 0 and (tmp_path / "report.html").stat().st_size > 10_000, proc.stderr
    proc = _read_only(run_dir, "export", run_dir, "--format", "mat", "--out", tmp_path / "x.mat", cwd=tmp_path)
    assert proc.returncode == 0 and (tmp_path / "x.mat").exists(), proc.stderr


def test_a_damaged_timeseries_is_read_from_the_csv_files(run_dir, capsys):
    good = dict(np.load(run_dir / "timeseries.npz"))
    variants = {"not a zip": lambda p: p.write_text("garbage"),
                "cut in half": lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
                "wrong shapes": lambda p: np.savez(p, **dict(good, positions=good["positions"][:, :, :1])),
                "t of another length": lambda p: np.savez(p, **dict(good, t=good["t"][:-3]))}
    for name, damage in variants.items():
        damage(run_dir / "timeseries.npz")
        code, out, err = hetcov(capsys, "export", run_dir, "--format", "csv")
        assert code == 0 and err == "", (name, err)
        rows = (run_dir / "export" / "s.csv").read_text().splitlines()
        assert len(rows) == 1 + 3 * len(good["t"]), name
    (run_dir / "agents.csv").unlink()
    code, _, err = hetcov(capsys, "plot", run_dir)
    assert code == 2 and err.count("\n") == 1 and "(timeseries.npz is damaged)" in err


@pytest.mark.slow
def test_a_run_ended_by_a_fault_at_t0_is_one_line_with_its_reason(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(SMALL)
    out = tmp_path / "run"
    code, _, err = hetcov(capsys, "run", tmp_path / "s.yaml", "--out", out, "--quiet", "--transport", "zenoh",
                          "--set", "transport.spawn=false", "--set", "transport.start_timeout=0.3")
    assert code == 1 and "no agent joined within 0.3 s" in err
    assert json.loads((out / "summary.json").read_text())["steps"] == 0
    for command in READERS + [["compare"]]:
        code, stdout, err = hetcov(capsys, command[0], out, *command[1:])
        assert code == 1 and stdout == "" and err.count("\n") == 1, (command, err)
        assert err.startswith(f"hetcov: error: {out}: nothing to show: the run ended by a fault before its "
                              "first step: no agent joined within 0.3 s")


def test_tolerance_zero_runs_to_stop_time_also_when_agents_jump(tmp_path, capsys):
    grid = ["--set", "control.integration=thesis-grid", "--set", "control.move=jump", "--set", "timing.stop_time=8"]
    code, _, err = hetcov(capsys, "run", CH3, "--out", tmp_path / "a", "--quiet", *grid, "--set", "timing.tolerance=0")
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert code == 0 and summary["status"] == "completed" and summary["sim_time"] == 8.0, err
    costs = np.loadtxt(tmp_path / "a" / "outer.csv", delimiter=",", skiprows=1)[:, 2]
    assert len(costs) == 161 and np.ptp(costs[-40:]) == 0      # at the grid's fixed point, and still running
    code, _, _ = hetcov(capsys, "run", CH3, "--out", tmp_path / "b", "--quiet", *grid)
    converged = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert converged["status"] == "converged" and converged["sim_time"] < 8     # tolerance 0.01 of the file


def test_the_example_fmu_builder_says_what_to_install(tmp_path):
    hide = ("import runpy, sys; sys.modules['pythonfmu'] = sys.modules['pythonfmu3'] = None; "
            f"sys.argv = ['build.py', {str(tmp_path)!r}]; "
            f"runpy.run_path({str(ROOT / 'configs/examples/fmus/build.py')!r}, run_name='__main__')")
    proc = subprocess.run([sys.executable, "-c", hide], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and "pip install 'hetcov[examples]'" in proc.stderr
    extras = (ROOT / "pyproject.toml").read_text().split("[project.optional-dependencies]")[1]
    assert 'examples = ["pythonfmu' in extras


def test_a_geodesic_run_says_it_is_slow(tmp_path, capsys):
    code, _, err = hetcov(capsys, "run", ROOT / "configs/examples/geodesic_notch.yaml", "--out", tmp_path / "g",
                          "--set", "timing.stop_time=0.05")
    assert code == 0 and err.startswith("hetcov: note: geodesic cells") and "about 100 s" in err
