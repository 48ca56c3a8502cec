"""The identity an agent proves at INIT, and run keys on disk."""

import hashlib
import os
import stat
import subprocess
import sys

import pytest

from hetcov.agents import identity as I
from hetcov.agents import keys as K
from hetcov.contracts import AgentSpec
from hetcov.errors import HetcovError


def spec(**params):
    base = {"k1": 3.0, "k2": 2.0, "x0": 1.0, "y0": 2.0, "heading0": 0.0, "solver_step": 0.01}
    return AgentSpec(4, "double_integrator", 1, None, {**base, **params})


def test_equal_specs_have_equal_identities_whatever_the_number_types():
    a, b = I.identity(spec()), I.identity(spec(k1=3, x0=1))       # YAML may give ints
    assert a == b and I.digest(a) == I.digest(b)
    assert I.decode(I.encode(a)) == a
    assert a["start"] == [1.0, 2.0, 0.0, 0.0, 0.0] and "x0" not in a["parameters"]
    assert a["model"].startswith("hetcov double_integrator model, sources ")


def test_differences_name_what_differs():
    mine, run = I.identity(spec(k1=4.0)), I.identity(spec(y0=5.0))
    diffs = I.differences(mine, run)
    assert diffs == ["parameters k1: 4.0 here, 3.0 in the run",
                     "start: [1.0, 2.0, 0.0, 0.0, 0.0] here, [1.0, 5.0, 0.0, 0.0, 0.0] in the run"]
    assert I.digest(mine) != I.digest(run)


def test_a_user_fmu_is_identified_by_its_bytes(tmp_path):
    first, second = tmp_path / "a.fmu", tmp_path / "b.fmu"
    first.write_bytes(b"PK one")
    second.write_bytes(b"PK two")
    one = I.identity(AgentSpec(0, "unicycle", 0, first, {}, {"x": "pos.x"}))
    two = I.identity(AgentSpec(0, "unicycle", 0, second, {}, {"x": "pos.x"}))
    assert one["model"] == f"FMU sha256 {hashlib.sha256(b'PK one').hexdigest()}"
    assert I.differences(one, two) == [f"model: {one['model']} here, {two['model']} in the run"]
    (tmp_path / "copy.fmu").write_bytes(b"PK one")
    moved = I.identity(AgentSpec(0, "unicycle", 0, tmp_path / "copy.fmu", {}, {"x": "pos.x"}))
    assert moved == one                      # the path does not matter, the bytes do
    with pytest.raises(ValueError):
        I.decode(b'{"kind": "unicycle"}')


def test_key_files_are_private_and_never_overwritten(tmp_path):
    path = tmp_path / "run.key"
    key = K.write_key_file(path)
    assert len(key) == 32 and stat.S_IMODE(path.stat().st_mode) == 0o600
    assert K.read_key_file(path) == key
    with pytest.raises(HetcovError, match="never overwritten"):
        K.write_key_file(path)
    os.chmod(path, 0o644)
    with pytest.raises(HetcovError, match="accessible to others"):
        K.read_key_file(path)
    bad = tmp_path / "bad.key"
    bad.write_text("not hex\n")
    os.chmod(bad, 0o600)
    with pytest.raises(HetcovError, match="64 hex digits"):
        K.read_key_file(bad)


def test_hetcov_key_makes_a_key_file(tmp_path):
    path = tmp_path / "shared.key"
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "key", str(path)],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0 and "0600" in proc.stdout
    assert len(K.read_key_file(path)) == 32
    again = subprocess.run([sys.executable, "-m", "hetcov.cli", "key", str(path)],
                           capture_output=True, text=True, timeout=30)
    assert again.returncode == 2 and again.stderr.count("\n") == 1 and "never overwritten" in again.stderr
