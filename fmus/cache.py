"""hetcov's file cache: its one root folder, and FMUs unzipped there once per content.

The root is $HETCOV_CACHE, default ~/.cache/hetcov. Below it:

    fmus/<kind>-<source digest>.fmu        our own FMUs, built by hetcov.fmus.build
    unzipped/<sha256 of the FMU>/fmu/       an FMU's extracted files, shared by every instance
    unzipped/<sha256 of the FMU>/copy<j>/   private copies for FMUs that can be instantiated
                                            only once per process (see `unzipped`)

An extraction is written into a temporary sibling in the same folder and renamed into place, so a
folder that exists is complete; when two processes race, the loser drops its own copy and uses the
winner's. Nothing is extracted into the system temp folder: a process killed while extracting
leaves a `.partial-*` folder in the cache, which a later extraction of that FMU removes once it is
an hour old.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import threading
import time
from pathlib import Path

from ..errors import HetcovError
from ..native import cache_root

PARTIAL_PREFIX = ".partial-"
STALE_PARTIAL_S = 3600.0            # an unfinished extraction older than this was abandoned

_digests: dict = {}
_slots: dict = {}                   # FMU digest -> private copies handed out in this process
_lock = threading.Lock()


def file_digest(path: str | os.PathLike) -> str:
    """sha256 of a file's bytes, computed once per (file, size, modification time) in a process."""
    path = Path(path).resolve()
    stat = path.stat()
    key = (str(path), stat.st_ino, stat.st_size, stat.st_mtime_ns)
    digest = _digests.get(key)
    if digest is None:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        digest = _digests[key] = h.hexdigest()
    return digest


def _sweep_partials(folder: Path) -> None:
    now = time.time()
    for entry in folder.glob(PARTIAL_PREFIX + "*"):
        try:
            if now - entry.stat().st_mtime > STALE_PARTIAL_S:
                shutil.rmtree(entry, ignore_errors=True)
        except OSError:
            pass


def _extract(fmu_file: Path, target: Path) -> Path:
    """Unzip fmu_file into target (a folder that does not exist yet), atomically."""
    from fmpy import extract           # fmpy's extract checks the archive's member names

    if target.is_dir():
        return target
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        _sweep_partials(parent)
        partial = Path(tempfile.mkdtemp(prefix=PARTIAL_PREFIX, dir=parent))
    except OSError as exc:
        raise HetcovError(f"cannot create the FMU folder {parent}: {exc.strerror}") from None
    try:
        extract(fmu_file, unzipdir=partial)
        try:
            os.rename(partial, target)
        except OSError:
            if not target.is_dir():             # not a lost race: a real error
                raise
            shutil.rmtree(partial, ignore_errors=True)   # another process was first: use its copy
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return target


def unzipped(fmu_file: str | os.PathLike, private: bool = False) -> Path:
    """The folder holding the extracted files of an FMU, in the cache, keyed by the FMU's content.

    Every caller gets the same shared folder (instances then share the loaded shared library),
    except with `private`: for FMUs that can be instantiated only once per process, each call in
    this process gets a folder of its own, `copy<j>` with j counting up from 0, so that its shared
    library is loaded separately. The copies persist: the next process uses copy0, copy1, ... again.
    A copy is never handed out twice in one process, since a library once loaded may stay loaded."""
    fmu_file = Path(fmu_file)
    base = cache_root() / "unzipped" / file_digest(fmu_file)
    if not private:
        return _extract(fmu_file, base / "fmu")
    with _lock:
        slot = _slots.get(base, 0)
        _slots[base] = slot + 1
    return _extract(fmu_file, base / f"copy{slot}")
