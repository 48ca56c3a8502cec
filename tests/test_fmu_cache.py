"""FMUs are unzipped into hetcov's cache once per content, atomically, never into the temp folder."""

import multiprocessing
import os
import shutil
import subprocess
import sys
import time

import pytest

from hetcov.fmus import build as fmu_build
from hetcov.fmus import cache
from tests.fmu_support import fmu


@pytest.fixture
def fmu_copy(tmp_path, monkeypatch):
    """A copy of our single integrator FMU, with the cache in tmp_path."""
    path = tmp_path / "si.fmu"
    shutil.copy(fmu("single_integrator"), path)
    monkeypatch.setenv("HETCOV_CACHE", str(tmp_path / "cache"))
    return path


def test_the_cache_root_is_shared_with_the_fmu_builder(tmp_path, monkeypatch):
    monkeypatch.setenv("HETCOV_CACHE", str(tmp_path / "c"))
    assert cache.cache_root() == tmp_path / "c"
    assert fmu_build.cache_dir() == tmp_path / "c" / "fmus"
    monkeypatch.delenv("HETCOV_CACHE")
    assert cache.cache_root() == cache.Path("~/.cache/hetcov").expanduser()


def test_same_content_same_folder_extracted_once(fmu_copy, tmp_path):
    folder = cache.unzipped(fmu_copy)
    digest = cache.file_digest(fmu_copy)
    assert folder == tmp_path / "cache" / "unzipped" / digest / "fmu"
    assert (folder / "modelDescription.xml").is_file()
    stamp = (folder / "modelDescription.xml").stat().st_mtime_ns
    other = tmp_path / "elsewhere.fmu"
    shutil.copy(fmu_copy, other)
    assert cache.unzipped(other) == folder
    assert (folder / "modelDescription.xml").stat().st_mtime_ns == stamp
    assert os.listdir(folder.parent) == ["fmu"]          # no partial extraction left


def test_different_content_different_folder(fmu_copy, tmp_path):
    dbl = tmp_path / "di.fmu"
    shutil.copy(fmu("double_integrator"), dbl)
    assert cache.unzipped(dbl) != cache.unzipped(fmu_copy)


def test_private_copies_are_distinct_and_persist_across_processes(fmu_copy):
    shared = cache.unzipped(fmu_copy)
    first, second = cache.unzipped(fmu_copy, private=True), cache.unzipped(fmu_copy, private=True)
    assert len({shared, first, second}) == 3
    assert first.name.startswith("copy") and second.name.startswith("copy")
    assert (first / "modelDescription.xml").is_file() and (second / "modelDescription.xml").is_file()
    code = ("import sys; from hetcov.fmus.cache import unzipped; "
            "print(unzipped(sys.argv[1], private=True)); print(unzipped(sys.argv[1], private=True))")
    out = subprocess.run([sys.executable, "-c", code, str(fmu_copy)], capture_output=True, text=True,
                         check=True, env=os.environ).stdout.split()
    assert [p.rsplit("/", 1)[1] for p in out] == ["copy0", "copy1"]
    assert out[0].rsplit("/", 1)[0] == str(shared.parent)


def _unzip_in(args):
    cache_dir, path = args
    os.environ["HETCOV_CACHE"] = cache_dir
    from hetcov.fmus.cache import unzipped
    return str(unzipped(path))


@pytest.mark.slow
def test_concurrent_extractions_agree(fmu_copy, tmp_path):
    with multiprocessing.get_context("spawn").Pool(3) as pool:
        folders = pool.map(_unzip_in, [(str(tmp_path / "cache"), str(fmu_copy))] * 6)
    assert len(set(folders)) == 1
    assert os.listdir(cache.Path(folders[0]).parent) == ["fmu"]


def test_a_lost_race_uses_the_winners_copy(fmu_copy, monkeypatch):
    target = cache.cache_root() / "unzipped" / cache.file_digest(fmu_copy) / "fmu"
    real_rename = os.rename

    def winner_first(src, dst):         # another process renames its complete copy in just before us
        shutil.copytree(src, target)
        (target / "winner").write_text("")
        real_rename(src, dst)

    monkeypatch.setattr(cache.os, "rename", winner_first)
    assert cache.unzipped(fmu_copy) == target
    assert (target / "winner").is_file()
    assert os.listdir(target.parent) == ["fmu"]


def test_a_failed_extraction_leaves_nothing(fmu_copy, tmp_path):
    broken = tmp_path / "broken.fmu"
    broken.write_bytes(b"not a zip")
    with pytest.raises(Exception):
        cache.unzipped(broken)
    assert os.listdir(tmp_path / "cache" / "unzipped" / cache.file_digest(broken)) == []


def test_stale_partial_extractions_are_swept(fmu_copy):
    base = cache.cache_root() / "unzipped" / cache.file_digest(fmu_copy)
    stale, fresh = base / ".partial-killed", base / ".partial-running"
    for folder in (stale, fresh):
        folder.mkdir(parents=True)
    old = time.time() - 2 * cache.STALE_PARTIAL_S
    os.utime(stale, (old, old))
    cache.unzipped(fmu_copy)
    assert sorted(os.listdir(base)) == [".partial-running", "fmu"]
