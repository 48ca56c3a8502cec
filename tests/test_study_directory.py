"""The study directory and fault tolerance, through run_study in this process: a failing run is
recorded with its reason and the study goes on; runs made from another scenario are never replaced
without --force; faults are retried only with --retry; a folder that is not this study's is refused;
files the study did not write are never replaced; one session at a time; the tables, figures and
report agree with the runs."""

import csv
import fcntl
import json
import os

import numpy as np
import pytest
import yaml

from hetcov import contracts as C
from hetcov.errors import HetcovError
from hetcov.results.reader import read_outer
from hetcov.study.figures import band_data
from hetcov.study.runner import run_study
from hetcov.study.stats import describe

SCENARIO = {"name": "tiny", "agents": [{"kind": "single_integrator", "positions": [[1, 1], [2, 1], [1, 2]]}],
            "timing": {"stop_time": 2, "tolerance": 0.01, "rest_tolerance": 0.01}}
STUDY = {"name": "faulty", "scenario": "tiny.yaml",
         "axes": [{"name": "k", "key": "agents.0.gains.k", "values": [1, 6, 1000000]}],
         "repetitions": {"count": 2, "random_starts": True},
         "fields": ["cost_centroid_final", "settling_time"]}


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(SCENARIO))
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(STUDY, sort_keys=False))
    return tmp_path


def study(**kw):
    return run_study("study.yaml", kw.pop("out", "out"), workers=1, say=lambda text: None, **kw)


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_a_failing_run_is_recorded_and_the_study_goes_on(here):
    assert study(skip=["k=6"]).ran == 4
    foreign = here / "out" / "runs" / "k=6,rep=1"
    foreign.mkdir(parents=True)
    (foreign / "mine.txt").write_text("a user's file")
    outcome = study()
    assert (outcome.ran, outcome.finished, outcome.failed, outcome.exit_code) == (2, 3, 3, 1)
    table = {r["run"]: r for r in rows(here / "out" / C.RESULTS_CSV)}
    assert [table[f"k=1000000,rep={i}"]["status"] for i in (0, 1)] == ["fault", "fault"]
    assert "agents diverged" in table["k=1000000,rep=0"]["reason"]
    assert table["k=6,rep=1"]["status"] == "error"
    assert "is not a hetcov run" in table["k=6,rep=1"]["reason"]
    assert (foreign / "mine.txt").read_text() == "a user's file"
    stats = {(r["k"], r["field"]): r for r in rows(here / "out" / C.STATS_CSV)}
    assert stats[("6", "cost_centroid_final")]["runs"] == "1" and stats[("6", "cost_centroid_final")]["failed"] == "1"
    assert stats[("1000000", "cost_centroid_final")]["count"] == "0"
    report = (here / "out" / C.REPORT_FILE).read_text()
    assert "Runs that did not finish" in report and "agents diverged" in report

    (foreign / "mine.txt").unlink()                     # the user clears the folder: the error is retried
    again = study()
    assert (again.ran, again.finished, again.failed) == (1, 4, 2)
    retried = study(retry=True)
    assert retried.ran == 2 and retried.failed == 2     # faults run again, and fault again


def test_runs_of_another_scenario_are_kept_unless_forced(here):
    study()
    summary = here / "out" / "runs" / "k=1,rep=0" / C.SUMMARY_FILE
    first = summary.read_bytes()
    changed = dict(SCENARIO, timing={**SCENARIO["timing"], "stop_time": 1})
    (here / "tiny.yaml").write_text(yaml.safe_dump(changed))
    with pytest.raises(HetcovError, match=r"--out out: 6 of the runs there were made from another scenario .*"
                                          r"e.g. runs/k=1,rep=0; add --force"):
        study()
    assert summary.read_bytes() == first
    forced = study(force=True)
    assert forced.ran == 6                              # every run: all were made from the old scenario
    assert json.loads(summary.read_text())["sim_time"] == 1.0
    (here / "study.yaml").write_text(yaml.safe_dump({**STUDY, "fields": ["cost_final"]}, sort_keys=False))
    assert study().ran == 0                             # other fields: the same runs, nothing to run


def test_skip_leaves_points_out_and_a_later_session_adds_them(here):
    outcome = study(skip=["k=1000000"])
    assert (outcome.runs, outcome.ran, outcome.failed) == (4, 4, 0)
    assert len(rows(here / "out" / C.RESULTS_CSV)) == 4
    assert study().ran == 2
    with pytest.raises(HetcovError, match="--skip k=2: axis k has no value '2'"):
        study(skip=["k=2"])
    with pytest.raises(HetcovError, match="--skip kk=1: expected AXIS=LABEL"):
        study(skip=["kk=1"])


def test_folders_that_are_not_this_study_are_refused(here):
    (here / "busy").mkdir()
    (here / "busy" / "notes.txt").write_text("x")
    with pytest.raises(HetcovError, match="--out busy: directory is not empty and is not a hetcov study"):
        study(out="busy")
    (here / "afile").write_text("x")
    with pytest.raises(HetcovError, match="--out afile: is a file"):
        study(out="afile")
    study(skip=["k=1000000"])
    other = {**STUDY, "name": "other"}
    (here / "study.yaml").write_text(yaml.safe_dump(other, sort_keys=False))
    with pytest.raises(HetcovError, match="--out out: holds the study 'faulty', not 'other'"):
        study()
    assert (here / "busy" / "notes.txt").read_text() == "x"


def test_files_the_study_did_not_write_are_not_replaced(here):
    study(skip=["k=1000000"])
    results = here / "out" / C.RESULTS_CSV
    manifest = here / "out" / C.MANIFEST_FILE
    manifest.write_text("\n".join(line for line in manifest.read_text().splitlines() if line != C.RESULTS_CSV) + "\n")
    results.write_text("my own table\n")
    with pytest.raises(HetcovError, match="results.csv: exists and was not written by this study"):
        study(skip=["k=1000000"])
    assert results.read_text() == "my own table\n"


def test_one_session_at_a_time(here):
    study(skip=["k=1000000"])
    fd = os.open(here / "out", os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(HetcovError, match="another hetcov study is running in this directory"):
            study()
    finally:
        os.close(fd)


def test_the_tables_figures_and_report_agree_with_the_runs(here):
    study(skip=["k=1000000"])
    out = here / "out"
    table = rows(out / C.RESULTS_CSV)
    for row in table:
        summary = json.loads((out / "runs" / row["run"] / C.SUMMARY_FILE).read_text())
        assert float(row["cost_centroid_final"]) == summary["cost_centroid_final"]      # exact
        assert row["status"] == summary["status"] and "wall_time_s" not in row
    for stat in rows(out / C.STATS_CSV):
        values = [float(r[stat["field"]]) for r in table if r["k"] == stat["k"] and r[stat["field"]]]
        expected = describe(values)
        for key in ("count", "mean", "std", "ci95_low", "ci95_high", "min", "median", "max"):
            assert float(stat[key]) == pytest.approx(expected[key], rel=1e-15, abs=0), key
    bands = band_data(_study(here), [{"status": r["status"]} for r in table], "H_centroid")
    t, q1, med, q3, n = bands["k=6"]
    series = [read_outer(out / "runs" / f"k=6,rep={i}") for i in (0, 1)]
    k = len(t) // 2
    values = [s["H_centroid"][min(k, len(s["t"]) - 1)] for s in series]
    assert n == 2 and med[k] == pytest.approx(np.median(values), rel=1e-15)
    assert q1[k] == pytest.approx(np.percentile(values, 25), rel=1e-15)
    figures = sorted(p.name for p in (out / C.FIGURES_DIR).iterdir())
    assert figures == ["bands_H_centroid.png", "by_k.png"]
    report = (out / C.REPORT_FILE).read_text()
    assert report.count("data:image/png;base64,") == 2
    assert all(f"href='runs/{r['run']}/'" in report for r in table)
    assert (out / C.RESULTS_PARQUET).is_file()
    import pyarrow.parquet as pq
    parquet = pq.read_table(out / C.RESULTS_PARQUET).to_pylist()
    assert [r["cost_centroid_final"] for r in parquet] == [float(r["cost_centroid_final"]) for r in table]


def _study(here):
    from hetcov.study.load import load_study
    from hetcov.study.runner import skip_runs, SessionView
    s = load_study("study.yaml", "out")
    return SessionView(s, skip_runs(s, ["k=1000000"]))
