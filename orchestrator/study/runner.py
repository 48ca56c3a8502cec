"""`run_study`: one session of a study, from its file to its tables, figures and report.

1. load and check the study; every run is loaded as a scenario first (a bad one stops everything);
2. the study directory: new, empty or an earlier session of this study, locked for the session;
3. which runs are done: a run directory with a final status and the same scenario is skipped;
   an unfinished one is run again (replaced); one made from another scenario stops the study
   unless `force`; one ended by a fault is run again only with `retry`;
4. the runs, on the executor (this process, a LocalCluster or a Dask cluster), each recorded in
   runs.jsonl as it finishes; a failing run is recorded with its reason and the study goes on;
5. results.csv (and results.parquet), stats.csv, figures/, report.html, also after Ctrl-C.
"""

import csv
import io
import json
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from hetcov import contracts as C
from hetcov.agents.check import check_agent
from hetcov.errors import HetcovError
from hetcov.fmus.build import fmu_path
from hetcov.results.manifest import listed

from . import directory as D
from .execute import check_executor, make_executor
from .load import load_study, study_yaml
from .report import page
from .results import FINISHED, csv_text, parquet_bytes, result_rows, stats_rows


@dataclass
class Outcome:
    """What a session did and where its files are."""
    study: object
    runs: int = 0               # in the plan
    done_before: int = 0        # complete before this session
    ran: int = 0                # run in this session
    finished: int = 0           # complete now
    failed: int = 0             # fault or error now
    pending: int = 0            # not run (yet)
    interrupted: bool = False
    wall_s: float = 0.0
    start_s: float = 0.0        # of wall_s: starting the workers
    executor: str = ""
    workers: int = 0
    stats: list = field(default_factory=list)
    files: list = field(default_factory=list)
    notes: list = field(default_factory=list)       # what the figures could not show

    @property
    def runs_per_minute(self):
        return 60.0 * self.ran / self.wall_s if self.wall_s > 0 and self.ran else None

    @property
    def exit_code(self):
        if self.interrupted:
            return 130
        return 1 if self.failed else 0

    def timing(self):
        if not self.ran:
            return "Nothing to run in this session: every run was done before."
        rate = self.runs_per_minute
        return (f"This session: {self.ran} runs in {duration(self.wall_s)} on {self.executor}"
                + (f", {rate:.3g} runs per minute." if rate else "."))


def duration(seconds):
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, sec = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {sec} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes} min"


def skip_runs(study, texts):
    """The runs left after --skip AXIS=LABEL[,LABEL...] (each repeatable)."""
    names = {a.name: a for a in study.axes}
    drop = []
    for text in texts:
        axis, _, labels = text.partition("=")
        if axis not in names or not labels:
            raise HetcovError(f"--skip {text}: expected AXIS=LABEL[,LABEL...] with an axis of the study "
                              f"({', '.join(names) or 'it has none'})")
        known = {str(lab) for lab in names[axis].labels} | {str(c) for c in names[axis].columns}
        for label in labels.split(","):
            if label not in known:
                raise HetcovError(f"--skip {text}: axis {axis} has no value {label!r} (its values: "
                                  f"{', '.join(map(str, names[axis].labels))})")
            drop.append((axis, label))
    keep = []
    for planned in study.runs:
        labels, columns = dict(planned.run.labels), dict(planned.run.point)
        if not any(labels[a] == lab or str(columns[a]) == lab for a, lab in drop):
            keep.append(planned)
    return keep


def _check_fmus(runs, local):
    """The pre-run check of users' FMUs, once per distinct FMU and mapping; with `local`, our own
    FMUs are built here first (the workers then find them in the cache)."""
    seen, kinds = set(), set()
    for planned in runs:
        for spec in planned.agents:
            if spec.fmu is None:
                kinds.add(spec.kind)
                continue
            key = (str(spec.fmu), json.dumps(spec.mapping, sort_keys=True, default=str))
            if key not in seen:
                seen.add(key)
                check_agent(spec, f"run {planned.run.id}")
    if local:
        for kind in sorted(kinds):
            fmu_path(kind)


def _command(study, planned):
    """The `hetcov run` command line that makes the same run directory by hand."""
    parts = ["hetcov", "run", str(study.scenario), "--out", str(planned.dir)]
    for text in planned.run.overrides:
        parts += ["--set", text]
    return shlex.join(parts)


def plan_csv(study, runs):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["run"] + study.run_columns() + ["overrides", "command"])
    for planned in runs:
        r = planned.run
        w.writerow([r.id] + [dict(r.point)[a] for a in study.point_columns] + [r.rep]
                   + ([r.seed] if study.seeded else []) + [" ".join(r.overrides), _command(study, planned)])
    return buf.getvalue()


class _Progress:
    def __init__(self, total, done, name, enabled):
        self.bar = None
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=done, unit="run", desc=name, dynamic_ncols=True,
                            mininterval=0.25, file=sys.stderr)
        self.failed = 0

    def update(self, record):
        if record["status"] not in FINISHED:
            self.failed += 1
        if self.bar is not None:
            if self.failed:
                self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run_study(file, out=None, workers=None, scheduler=None, force=False, retry=False, skip=(),
              overrides=(), progress=False, say=None):
    """One session of the study in `file`; returns an Outcome. Raises HetcovError (one line) on bad
    input; a Ctrl-C ends the session with `interrupted` set and the tables written."""
    say = say or (lambda text: print(f"hetcov: {text}", file=sys.stderr))
    check_executor(workers, scheduler)
    study = load_study(file, out, overrides)
    runs = skip_runs(study, skip)
    shown = out if out is not None else relative(study.out)
    for warning in dict.fromkeys(w for p in runs for w in p.warnings):
        say(f"warning: {study.scenario}: {warning}")
    D.prepare_study_dir(study.out, study.name, shown)
    outcome = Outcome(study, runs=len(runs))
    with D.locked(study.out, shown):
        states = {p.run.id: D.run_state(p) for p in runs}
        changed = [p for p in runs if states[p.run.id][0] == D.CHANGED]
        if changed and not force:
            raise HetcovError(f"--out {shown}: {len(changed)} of the runs there were made from another "
                              f"scenario (the study or its base scenario changed since), e.g. "
                              f"{C.STUDY_RUNS_DIR}/{changed[0].run.id}; add --force to run them again, "
                              "or choose another --out")
        again = {D.NEW: False, D.UNFINISHED: True, D.CHANGED: True}
        if retry:
            again[D.FAULT] = True
        todo = [p for p in runs if states[p.run.id][0] in again]
        outcome.done_before = len(runs) - len(todo)
        _check_fmus(todo, local=scheduler is None)
        D.write_file(study.out, C.STUDY_FILE, study_yaml(study))
        D.write_file(study.out, C.PLAN_CSV, plan_csv(study, runs))
        log = D.Log(study.out, C.RUNS_LOG)
        sessions = D.Log(study.out, C.SESSIONS_LOG)
        start = time.perf_counter()
        started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        if todo:
            outcome.ran = _execute(study, todo, states, again, log, outcome, workers, scheduler, progress,
                                   say)
        outcome.wall_s = time.perf_counter() - start
        sessions.append({"started": started, "wall_time_s": outcome.wall_s, "start_s": outcome.start_s,
                         "executor": outcome.executor,
                         "workers": outcome.workers, "runs": len(runs), "ran": outcome.ran,
                         "interrupted": outcome.interrupted})
        write_outputs(study, runs, log, sessions, outcome)
    for note in outcome.notes:
        say(f"warning: {study.file}: {note}")
    return outcome


def _execute(study, todo, states, again, log, outcome, workers, scheduler, progress, say):
    tasks = [{"run": p.run.id, "dir": str(p.dir), "source": str(study.scenario), "scenario": p.text,
              "replace": again[states[p.run.id][0]]} for p in todo]
    started = time.perf_counter()
    executor = make_executor(study.out, workers, scheduler)
    outcome.start_s = time.perf_counter() - started
    outcome.executor = executor.description
    outcome.workers = executor.workers
    say(f"study {study.name}: {outcome.runs} runs, {outcome.done_before} done before, "
        f"{len(tasks)} to run on {outcome.executor}")
    bar = _Progress(outcome.runs, outcome.done_before, study.name, progress)
    ran = 0

    def done(task, record):
        nonlocal ran
        ran += 1
        log.append({**record, "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
        bar.update(record)

    try:
        executor.run(tasks, done)
    except KeyboardInterrupt:
        outcome.interrupted = True
    finally:
        bar.close()
        executor.close()
    return ran


def relative(path):
    try:
        return Path(path).relative_to(Path.cwd())
    except ValueError:
        return Path(path)


def write_outputs(study, runs, log, sessions, outcome):
    """results.csv (+ .parquet), stats.csv, figures/, report.html of the planned `runs`."""
    # matplotlib loads only when the figures are drawn, after the runs
    from . import figures as F

    view = SessionView(study, runs)
    states = {p.run.id: D.run_state(p) for p in runs}
    records = {}
    for entry in log.entries():
        if "run" in entry:
            records[entry["run"]] = entry
    columns, rows = result_rows(view, states, records)
    stat_columns, stats = stats_rows(view, rows)
    files = [D.write_file(study.out, C.RESULTS_CSV, csv_text(columns, rows))]
    parquet = parquet_bytes(columns, rows)
    if parquet is not None:
        files.append(D.write_file(study.out, C.RESULTS_PARQUET, parquet))
    files.append(D.write_file(study.out, C.STATS_CSV, csv_text(stat_columns, stats)))
    outcome.finished = sum(r["status"] in FINISHED for r in rows)
    outcome.failed = sum(r["status"] in ("fault", "error") for r in rows)
    outcome.pending = len(rows) - outcome.finished - outcome.failed
    outcome.stats = stats
    drawn = []
    notes = []
    for name, fig, caption in F.figures(view, rows, notes):
        data = F.png(fig)
        files.append(D.write_file(study.out, f"{C.FIGURES_DIR}/{name}", data))
        drawn.append((name, data, caption))
    for rel in listed(study.out):
        if rel.startswith(f"{C.FIGURES_DIR}/") and rel.split("/", 1)[1] not in {n for n, _, _ in drawn}:
            D.remove_file(study.out, rel)       # a figure of an earlier session that no longer applies
    summary = {"runs": outcome.runs, "finished": outcome.finished, "failed": outcome.failed,
               "pending": outcome.pending, "timing": outcome.timing(), "sessions": sessions.entries()}
    files.append(D.write_file(study.out, C.REPORT_FILE, page(view, summary, stats, rows, drawn)))
    outcome.files = files
    outcome.notes = notes
    return files


class SessionView:
    """The study with only this session's runs (after --skip)."""

    def __init__(self, study, runs):
        self._study, self.runs = study, tuple(runs)

    def __getattr__(self, name):
        return getattr(self._study, name)

    def run_columns(self):
        return self._study.run_columns()
