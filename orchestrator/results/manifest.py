"""Which files of a run directory hetcov wrote, and replacing an earlier run without touching
anything else.

Every file hetcov writes into a run directory (the run itself, and later `hetcov plot`, `report`,
`export`, `animate`) is listed in contracts.MANIFEST_FILE, one relative path a line, when it is
created. A directory is an earlier hetcov run when it holds that list beside scenario.yaml and
events.jsonl (contracts.RUN_MARKERS). `prepare_run_dir` lets a run start in a new or empty
directory; an earlier run is replaced only when asked (`force`), and then exactly the listed files
are removed, with the folders that this leaves empty. A folder holding anything else is refused.
"""

import json
import os
from pathlib import Path, PurePosixPath

from hetcov import contracts as C
from hetcov.errors import HetcovError


def _inside(path, folder):
    """`path` as a relative POSIX path inside `folder`, or None (both made absolute, not resolved:
    a symbolic link inside the folder is the folder's own entry)."""
    path, folder = Path(os.path.abspath(path)), Path(os.path.abspath(folder))
    try:
        rel = path.relative_to(folder)
    except ValueError:
        return None
    return rel.as_posix() if rel.parts else None


def listed(run_dir):
    """The relative paths the manifest lists (only plain paths inside the folder)."""
    try:
        lines = (Path(run_dir) / C.MANIFEST_FILE).read_text().splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    out = []
    for line in lines:
        rel = PurePosixPath(line.strip())
        if line.strip() and not rel.is_absolute() and ".." not in rel.parts and rel.parts[0] != "." \
                and str(rel) not in out:
            out.append(str(rel))
    return out


def record(run_dir, *paths):
    """Add `paths` (files hetcov has just created) to the run directory's manifest. Paths outside
    the folder are ignored, and so is a folder without a manifest: figures written into a folder
    of the user's are not claimed."""
    run_dir = Path(run_dir)
    manifest = run_dir / C.MANIFEST_FILE
    if not manifest.is_file():
        return
    have = set(listed(run_dir))
    new = [rel for rel in (_inside(p, run_dir) for p in paths) if rel and rel not in have
           and rel != C.MANIFEST_FILE]
    if new:
        with open(manifest, "a") as f:
            f.write("".join(f"{rel}\n" for rel in dict.fromkeys(new)))


def is_run_dir(path):
    path = Path(path)
    return path.is_dir() and all((path / name).is_file() for name in C.RUN_MARKERS)


def _started_run(path, entries):
    """A run stopped before it wrote its markers: a manifest, and nothing beside what it lists."""
    if C.MANIFEST_FILE not in entries:
        return False
    ours = {PurePosixPath(rel).parts[0] for rel in listed(path)} | {C.MANIFEST_FILE}
    return set(entries) <= ours


def _status(path):
    try:
        summary = json.loads((path / C.SUMMARY_FILE).read_text())
        return f"status {summary.get('status')}"
    except (OSError, ValueError, AttributeError):
        return "no summary: it was interrupted or is still running"


def _clear(path, scenario_file):
    """Remove exactly the files the manifest lists, then the folders that leaves empty."""
    names = listed(path)
    source = _inside(scenario_file, path) if scenario_file is not None else None
    if source is not None and (source in names or source in (C.SCENARIO_FILE, C.MANIFEST_FILE)):
        raise HetcovError(f"{path}: the scenario being run, {scenario_file}, belongs to the earlier run "
                          "there and would be replaced; copy it elsewhere first, or choose another --out")
    folders = set()
    try:
        for rel in names:
            target = path / rel
            if target.is_symlink() or target.is_file():
                target.unlink()
            folders.update(p for p in PurePosixPath(rel).parents if str(p) != ".")
        for rel in sorted(folders, key=lambda p: len(p.parts), reverse=True):
            folder = path / str(rel)
            if folder.is_dir() and not folder.is_symlink() and not any(folder.iterdir()):
                folder.rmdir()
        (path / C.MANIFEST_FILE).unlink(missing_ok=True)
    except OSError as exc:
        raise HetcovError(f"{path}: cannot remove the earlier run: {exc.strerror} "
                          f"({exc.filename})") from None


def prepare_run_dir(path, scenario_file=None, force=False, option="--out"):
    """Make `path` ready for a new run and return it: created when missing; an empty folder is
    used as it is; an earlier hetcov run is replaced only with `force`; anything else is refused.
    The scenario file being run is never removed. Raises HetcovError (one line)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise HetcovError(f"{option} {path}: is a file, not a directory; choose a new directory "
                          "for the run")
    if path.is_dir():
        try:
            entries = sorted(p.name for p in path.iterdir())
        except OSError as exc:
            raise HetcovError(f"{option} {path}: cannot read the directory: {exc.strerror}") from None
        if entries and not (is_run_dir(path) or _started_run(path, entries)):
            shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise HetcovError(f"{option} {path}: directory is not empty and is not a hetcov run "
                              f"({shown}); hetcov never writes over other files: choose a new or "
                              "empty directory")
        if entries and not force:
            raise HetcovError(f"{option} {path}: holds an earlier run ({_status(path)}); add --force "
                              "to replace it, or choose another directory with --out")
        if entries:
            _clear(path, scenario_file)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / C.MANIFEST_FILE
        probe.touch()
    except OSError as exc:
        raise HetcovError(f"{option} {path}: cannot write the run directory: "
                          f"{exc.strerror or exc}") from None
    return path
