"""The session check of tests/conftest.py: a test session that leaves a temporary folder or file
behind fails, naming it, whether the test itself or a subprocess made it; pytest's own tmp_path
folders do not count."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

CONFTEST = Path(__file__).with_name("conftest.py")

LEAKY = '''
import subprocess, sys, tempfile

def test_leaks_a_folder(tmp_path):
    (tmp_path / "fine").write_text("pytest's own tmp_path does not count")
    tempfile.mkdtemp(prefix="hetcov-fmu-")

def test_a_subprocess_leaks_a_file():
    subprocess.run([sys.executable, "-c", "import tempfile; tempfile.mkstemp(prefix='leaky-')"],
                   check=True)
'''

CLEAN = '''
import tempfile

def test_clean(tmp_path):
    (tmp_path / "fine").write_text("")
    with tempfile.TemporaryDirectory() as folder:
        open(folder + "/x", "w").close()
'''


def _session(tmp_path, source):
    project = tmp_path / "project"
    project.mkdir()
    shutil.copy(CONFTEST, project / "conftest.py")
    (project / "pytest.ini").write_text("[pytest]\n")
    (project / "test_it.py").write_text(source)
    temproot = tmp_path / "temproot"
    temproot.mkdir()
    env = dict(os.environ, TMPDIR=str(temproot))
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(project)],
                          cwd=project, env=env, capture_output=True, text=True)
    return proc, temproot


@pytest.mark.slow
def test_a_leaking_session_fails_and_names_what_it_left(tmp_path):
    proc, temproot = _session(tmp_path, LEAKY)
    assert "2 passed" in proc.stdout
    assert proc.returncode == pytest.ExitCode.TESTS_FAILED, proc.stdout + proc.stderr
    line = next(line for line in proc.stdout.splitlines() if "left temporary files behind" in line)
    left = line.rsplit(": ", 1)[1].split(", ")
    assert [name.split("-")[0] for name in left] == ["hetcov", "leaky"]   # not basetemp
    [kept] = list(temproot.iterdir())                    # kept for inspection
    assert kept.name.startswith("hetcov-tests-")


@pytest.mark.slow
def test_a_clean_session_passes_and_removes_its_folder(tmp_path):
    proc, temproot = _session(tmp_path, CLEAN)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "left temporary files behind" not in proc.stdout
    assert list(temproot.iterdir()) == []
