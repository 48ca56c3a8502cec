"""The study directory: which folder may hold a study, its lock, its own files (written whole or not
at all, listed in its hetcov-files.txt), its logs, and the state of each planned run.

A study directory is new, empty, or an earlier session of the same study (hetcov-files.txt and
study.yaml, contracts.STUDY_MARKERS); anything else is refused. hetcov writes only the files its
manifest lists and the run directories below runs/ (each with its own manifest, replaced only
through results.manifest.prepare_run_dir).
"""

import fcntl
import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import yaml

from hetcov import contracts as C
from hetcov.errors import HetcovError
from hetcov.results.manifest import is_run_dir, listed, record
from hetcov.scenario.load import YamlError, parse_yaml

TMP_PREFIX = ".hetcov-"
TMP_SUFFIX = ".tmp"

NEW, COMPLETE, CHANGED, UNFINISHED, FAULT = "new", "complete", "changed", "unfinished", "fault"


def _entries(path):
    try:
        return sorted(p.name for p in path.iterdir())
    except OSError as exc:
        raise HetcovError(f"--out {path}: cannot read the directory: {exc.strerror}") from None


def is_study_dir(path):
    return all((Path(path) / name).is_file() for name in C.STUDY_MARKERS)


def prepare_study_dir(path, name, shown):
    """Make `path` ready for a session of the study `name`: created when missing, or an empty folder,
    or an earlier session of the same study. Raises HetcovError (one line)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise HetcovError(f"--out {shown}: is a file, not a directory; choose a new directory for the study")
    if path.is_dir():
        entries = _entries(path)
        if entries and not is_study_dir(path):
            what = "a hetcov run" if is_run_dir(path) else "not a hetcov study"
            listing = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
            raise HetcovError(f"--out {shown}: directory is not empty and is {what} ({listing}); hetcov "
                              "never writes over other files: choose a new or empty directory")
        if entries:
            other = _study_name(path / C.STUDY_FILE)
            if other != name:
                raise HetcovError(f"--out {shown}: holds the study {other!r}, not {name!r}; choose "
                                  "another directory with --out")
    try:
        path.mkdir(parents=True, exist_ok=True)
        (path / C.MANIFEST_FILE).touch()
    except OSError as exc:
        raise HetcovError(f"--out {shown}: cannot write the study directory: {exc.strerror or exc}") from None
    for leftover in list(path.glob(f"{TMP_PREFIX}*{TMP_SUFFIX}")) + \
            list((path / C.FIGURES_DIR).glob(f"{TMP_PREFIX}*{TMP_SUFFIX}")):
        leftover.unlink(missing_ok=True)        # a write cut off by a kill: ours by its name
    return path


def _study_name(file):
    try:
        data = parse_yaml(file.read_text())
    except (OSError, UnicodeDecodeError, YamlError):
        return None
    return data.get("name") if isinstance(data, dict) else None


@contextmanager
def locked(path, shown):
    """Hold the study directory for this session; a second `hetcov study` on it is refused."""
    fd = os.open(path, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise HetcovError(f"--out {shown}: another hetcov study is running in this directory") from None
        except OSError:
            pass
        yield
    finally:
        os.close(fd)


def write_file(study_dir, rel, data):
    """Write `data` (str or bytes) to STUDY/rel whole: into a temporary sibling, then renamed over
    the old one. A file there that the study did not write is never replaced."""
    study_dir = Path(study_dir)
    target = study_dir / rel
    if target.exists() and rel not in listed(study_dir):
        raise HetcovError(f"{target}: exists and was not written by this study; move it away")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=TMP_PREFIX, suffix=TMP_SUFFIX, dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    record(study_dir, target)
    return target


def remove_file(study_dir, rel):
    """Remove a file the study wrote earlier (e.g. a figure that no longer applies)."""
    target = Path(study_dir) / rel
    if rel in listed(study_dir):
        target.unlink(missing_ok=True)


class Log:
    """An append-only JSON-lines log of the study (runs.jsonl, sessions.jsonl): each line written
    and flushed whole; a line cut off by a kill is skipped when read."""

    def __init__(self, study_dir, name):
        self.path = Path(study_dir) / name
        if self.path.exists() and name not in listed(study_dir):
            raise HetcovError(f"{self.path}: exists and was not written by this study; move it away")
        record(study_dir, self.path)
        self.path.touch()

    def append(self, entry):
        with open(self.path, "rb+") as f:
            f.seek(0, os.SEEK_END)
            if f.tell():
                f.seek(-1, os.SEEK_END)
                if f.read(1) != b"\n":
                    f.write(b"\n")
            f.write((json.dumps(entry, allow_nan=False, default=str) + "\n").encode())
            f.flush()
            os.fsync(f.fileno())

    def entries(self):
        out = []
        try:
            lines = self.path.read_text().splitlines()
        except (OSError, UnicodeDecodeError):
            return out
        for line in lines:
            try:
                entry = json.loads(line)
            except ValueError:
                continue
            if isinstance(entry, dict):
                out.append(entry)
        return out


def read_summary(run_dir):
    try:
        summary = json.loads((Path(run_dir) / C.SUMMARY_FILE).read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return summary if isinstance(summary, dict) else None


def _comparable(resolved):
    data = dict(resolved)
    data["output"] = None           # the study directory may have moved since
    return data


LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)    # libyaml's when there: 10x faster


def _recorded_scenario(run_dir):
    """The run directory's scenario.yaml (written by hetcov with yaml.safe_dump, so the plain YAML
    loader reads it exactly)."""
    try:
        data = yaml.load((Path(run_dir) / C.SCENARIO_FILE).read_text(), Loader=LOADER)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None
    return data if isinstance(data, dict) else None


def run_state(planned):
    """(state, summary) of a planned run's directory: NEW (missing or empty), COMPLETE (a final
    status, the same scenario), FAULT (ended by a fault, the same scenario), CHANGED (finished, but
    another scenario: the study or its base scenario changed), UNFINISHED (interrupted, killed or
    still running elsewhere, or not a hetcov run at all)."""
    path = planned.dir
    if not path.is_dir() or not any(path.iterdir()):
        return NEW, None
    summary = read_summary(path)
    if summary is None or summary.get("status") not in C.FINAL_STATUSES or not is_run_dir(path):
        return UNFINISHED, summary
    recorded = _recorded_scenario(path)
    if recorded is None or _comparable(recorded) != _comparable(planned.resolved):
        return CHANGED, summary
    return (FAULT if summary["status"] == "fault" else COMPLETE), summary
