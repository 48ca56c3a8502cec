"""Building, caching and the FMI interface of the agent FMUs."""

import ctypes
import multiprocessing
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmu_support import Slave, fmu
from hetcov.fmus import build as fmu_build
from hetcov.errors import HetcovError

KINDS = fmu_build.KINDS
ROOT = Path(__file__).resolve().parent.parent

FMI2_FUNCTIONS = """GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment
EnterInitializationMode ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean GetString SetReal
SetInteger SetBoolean SetString GetFMUstate SetFMUstate FreeFMUstate SerializedFMUstateSize SerializeFMUstate
DeSerializeFMUstate GetDirectionalDerivative EnterEventMode NewDiscreteStates EnterContinuousTimeMode
CompletedIntegratorStep SetTime SetContinuousStates GetDerivatives GetEventIndicators GetContinuousStates
GetNominalsOfContinuousStates SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep GetStatus
GetRealStatus GetIntegerStatus GetBooleanStatus GetStringStatus""".split()

COMMON = {"x": ("output", None), "y": ("output", None), "heading": ("output", None), "vx": ("output", None),
          "vy": ("output", None), "x_ref": ("input", 0.0), "y_ref": ("input", 0.0), "mass": ("input", 1.0),
          "x0": ("parameter", 0.0), "y0": ("parameter", 0.0), "heading0": ("parameter", 0.0),
          "solver_step": ("parameter", 0.01)}
CONTRACT = {
    "single_integrator": COMMON | {"k": ("parameter", 6.0)},
    "double_integrator": COMMON | {"k1": ("parameter", 3.0), "k2": ("parameter", 2.0),
                                   "vx0": ("parameter", 0.0), "vy0": ("parameter", 0.0)},
    "unicycle": COMMON | {"k3": ("parameter", 1.0), "gamma": ("parameter", 3.0), "h": ("parameter", 1.0),
                          "omega_max": ("parameter", np.pi), "v_max": ("parameter", 0.0),
                          "controller": ("parameter", 0)},
}


@pytest.mark.parametrize("kind", KINDS)
def test_validate_fmu_has_no_message(kind):
    assert validate_fmu(str(fmu(kind))) == []


@pytest.mark.parametrize("kind", KINDS)
def test_variable_contract(kind):
    md = read_model_description(str(fmu(kind)))
    got = {v.name: (v.causality, v.start) for v in md.modelVariables if v.causality != "local"}
    want = {name: (c, None if s is None else str(s) if isinstance(s, int) else s)
            for name, (c, s) in CONTRACT[kind].items()}
    assert set(got) == set(want)
    for name, (causality, start) in want.items():
        assert got[name][0] == causality, name
        if start is None:
            assert got[name][1] is None, name
        else:
            assert float(got[name][1]) == pytest.approx(float(start), rel=1e-16), name
    assert md.coSimulation is not None and md.modelExchange is not None
    files = set(zipfile.ZipFile(fmu(kind)).namelist())
    sources = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert sources == ["fmi2_wrapper.c", "model.c", "laws.c"]
    assert {f"sources/{s}" for s in sources} | {"sources/fmi2_wrapper.h", "sources/laws.h"} <= files


@pytest.mark.parametrize("kind", KINDS)
def test_all_44_fmi2_functions_exported(kind, tmp_path):
    with zipfile.ZipFile(fmu(kind)) as z:
        z.extractall(tmp_path)
    lib = ctypes.CDLL(str(next((tmp_path / "binaries").rglob(f"{kind}.*"))))
    assert len(FMI2_FUNCTIONS) == 44
    for name in FMI2_FUNCTIONS:
        assert hasattr(lib, f"fmi2{name}"), name


def test_unsupported_functions_fail_with_a_log_message(capfd):
    s = Slave("unicycle")
    with pytest.raises(FMICallException):
        s.fmu.getDirectionalDerivative([0], [5], [1.0])
    with pytest.raises(FMICallException):
        s.fmu.setRealInputDerivatives([5], [1], [0.1])
    assert "fmi2GetDirectionalDerivative: not supported" in capfd.readouterr().out


def test_bad_parameters_and_setting_outputs_are_errors(capfd):
    with pytest.raises(FMICallException):
        Slave("single_integrator", {"solver_step": 0.0})
    assert "solver_step must be a positive finite number" in capfd.readouterr().out
    with pytest.raises(FMICallException):
        Slave("unicycle", {"controller": 3})          # 0 polar, 1 projection, 2 simulink
    with pytest.raises(FMICallException):
        Slave("double_integrator", {"k2": -1.0})
    assert "k2 must be >= 0" in capfd.readouterr().out
    s = Slave("single_integrator")
    with pytest.raises(FMICallException):
        s.fmu.setReal([s.vr["x"]], [1.0])
    with pytest.raises(FMICallException):
        s.set(k=2.0)  # fixed parameter after initialisation
    assert "parameter k can only be set before the end of initialization" in capfd.readouterr().out


def test_unstable_solver_step_is_reported_not_nan(capfd):
    s = Slave("single_integrator", {"k": 6.0, "solver_step": 1.0}, {"x_ref": 1.0})
    with pytest.raises(FMICallException):
        for _ in range(2000):
            s.step(1.0)
    assert "became non-finite" in capfd.readouterr().out


def test_fmu_state_round_trip_and_serialisation():
    s = Slave("double_integrator", {"x0": 3.0}, {"x_ref": 7.0, "y_ref": 1.0})
    s.step(0.5)
    state = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(state)
    first = s.step(0.5)
    s.fmu.setFMUstate(s.fmu.deSerializeFMUstate(blob))
    s.t = 0.5
    assert np.array_equal(s.step(0.5), first)


def test_fmu_path_caches_and_rebuilds_when_a_source_changes(tmp_path, monkeypatch):
    src = tmp_path / "fmus"
    shutil.copytree(ROOT / "fmus", src)
    monkeypatch.setattr(fmu_build, "FMUS_DIR", src)
    monkeypatch.setenv("HETCOV_CACHE", str(tmp_path / "cache"))
    first = fmu_build.fmu_path("single_integrator")
    assert first.is_file() and first.parent == tmp_path / "cache" / "fmus"
    mtime = first.stat().st_mtime_ns
    assert fmu_build.fmu_path("single_integrator") == first and first.stat().st_mtime_ns == mtime
    model = src / "single_integrator" / "model.c"
    model.write_text(model.read_text().replace('"fixed", 6, 0', '"fixed", 2.5, 0'))
    second = fmu_build.fmu_path("single_integrator")
    assert second != first and second.is_file()
    k = next(v for v in read_model_description(str(second)).modelVariables if v.name == "k")
    assert float(k.start) == 2.5
    s = Slave("single_integrator", inputs={"x_ref": 1.0}, path=second)
    assert s.outputs()[3] == pytest.approx(2.5)  # vx = -k (0 - 1): the new binary, not the old one


def _build_into(cache):
    os.environ["HETCOV_CACHE"] = cache
    return str(fmu_build.fmu_path("unicycle"))


@pytest.mark.slow
def test_concurrent_builds_are_safe(tmp_path):
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        paths = pool.map(_build_into, [str(tmp_path)] * 2)
    assert paths[0] == paths[1]
    assert validate_fmu(paths[0]) == []
    assert [p.name for p in (tmp_path / "fmus").iterdir()] == [Path(paths[0]).name]  # no temp files left


def test_no_compiler_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(HetcovError, match="no C compiler found"):
        fmu_build.find_compiler()
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    with pytest.raises(HetcovError, match="no-such-compiler-xyz"):
        fmu_build.build_fmu("unicycle", tmp_path / "u.fmu")


def test_unknown_kind_is_a_clear_error():
    with pytest.raises(HetcovError, match="unknown FMU model .hovercraft.; expected one of single_integrator"):
        fmu_build.fmu_path("hovercraft")


@pytest.mark.slow
def test_cli_fmus_build(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "fmus", "build", "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{k}.fmu" for k in KINDS)
    for kind in KINDS:
        assert kind in proc.stdout
        assert validate_fmu(str(out / f"{kind}.fmu")) == []


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy rebuilds FMUs with cmake")
def test_fmpy_can_rebuild_the_binary_from_the_shipped_sources(tmp_path):
    from fmpy.build import build_platform_binary

    with zipfile.ZipFile(fmu("unicycle")) as z:
        z.extractall(tmp_path / "u")
    for lib in (tmp_path / "u" / "binaries").rglob("unicycle.*"):
        lib.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(tmp_path / "u", build_dir=tmp_path / "build")
    rebuilt = tmp_path / "rebuilt.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", tmp_path / "u")
    rebuilt.with_suffix(".zip").rename(rebuilt)
    params = {"x0": 8.0, "y0": 1.0, "heading0": 2.5}
    a = Slave("unicycle", params, {"x_ref": 5.0, "y_ref": 5.0}, path=rebuilt).run(0.05, 40)[1]
    b = Slave("unicycle", params, {"x_ref": 5.0, "y_ref": 5.0}).run(0.05, 40)[1]
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)


def test_c_sources_are_warning_free():
    cc = fmu_build.find_compiler()
    include = ["-I", str(fmu_build.fmi_include_dir()), "-I", str(ROOT / "fmus" / "common")]
    common = [str(ROOT / "fmus" / "common" / name) for name in ("fmi2_wrapper.c", "describe.c", "laws.c")]
    models = [str(ROOT / "fmus" / model / "model.c") for model in fmu_build.MODELS]
    cmd = cc + ["-fsyntax-only", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Werror",
                *include, *common, *models]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_reset_gives_the_same_run_again():
    s = Slave("unicycle", {"x0": 9.0, "y0": 1.0, "heading0": 2.0}, {"x_ref": 5.0, "y_ref": 5.0})
    first = s.run(0.05, 20)[1]
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(x0=9.0, y0=1.0, heading0=2.0, x_ref=5.0, y_ref=5.0)
    s.fmu.exitInitializationMode()
    s.t = 0.0
    assert np.array_equal(s.run(0.05, 20)[1], first)


def test_cli_unwritable_output_is_a_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "fmus", "build", "--out", str(blocker / "x")],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.startswith("hetcov: error: cannot create the FMU directory") and "Traceback" not in proc.stderr
