"""Studies run for real: in this process, on a Dask LocalCluster of worker processes, and on a Dask
cluster of separately started `dask scheduler` / `dask worker` processes in another directory; the
results agree exactly. A study killed midway (SIGKILL, or Ctrl-C as SIGINT to its process group)
resumes without running a finished run twice and without losing one."""

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml

from hetcov import contracts as C

SCENARIO = {"name": "tiny",
            "agents": [{"kind": "single_integrator", "positions": [[1, 1], [2, 1], [1, 2]]},
                       {"kind": "unicycle", "positions": [[8, 8], [7, 8]], "headings": [0, 1]}],
            "timing": {"comm_step": 0.05, "outer_period": 0.05, "stop_time": 3, "tolerance": 0.01,
                       "rest_tolerance": 0.01}}
STUDY = {"name": "small", "scenario": "tiny.yaml",
         "axes": [{"name": "k", "key": "agents.0.gains.k", "values": [1, 3, 6]},
                  {"name": "gamma", "key": "agents.1.gains.gamma", "values": [1, 3, 5]}],
         "repetitions": {"count": 2, "seed": 4, "random_starts": True},
         "fields": ["cost_centroid_final", "settling_time", "time_to_converge"]}


def setup(folder, study=STUDY, scenario=SCENARIO):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tiny.yaml").write_text(yaml.safe_dump(scenario))
    (folder / "study.yaml").write_text(yaml.safe_dump(study, sort_keys=False))
    return folder / "study.yaml"


def hetcov(*args, cwd, timeout=600, check=True):
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def records(study_dir):
    return [json.loads(line) for line in (study_dir / C.RUNS_LOG).read_text().splitlines()]


def pids(study_dir):
    return [int(r["worker"].rsplit(":", 1)[1]) for r in records(study_dir)]


def complete_summaries(study_dir):
    """run id -> (inode, mtime_ns, bytes) of every summary.json with a final status."""
    out = {}
    for path in sorted((study_dir / "runs").glob("*/summary.json")):
        data = path.read_bytes()
        if json.loads(data)["status"] in C.FINAL_STATUSES:
            st = path.stat()
            out[path.parent.name] = (st.st_ino, st.st_mtime_ns, data)
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small study run in this process (--workers 1): 18 runs."""
    folder = tmp_path_factory.mktemp("reference")
    setup(folder)
    proc = hetcov("study", "study.yaml", "--out", "serial", "--workers", "1", cwd=folder)
    return folder, proc


@pytest.mark.slow
def test_a_small_study_in_this_process(reference):
    folder, proc = reference
    out = folder / "serial"
    rows = (out / C.RESULTS_CSV).read_text().splitlines()
    assert len(rows) == 1 + 18 and rows[0].startswith("run,k,gamma,rep,seed,status,reason,cost_centroid_final,")
    assert all(",completed," in r or ",converged," in r for r in rows[1:])
    assert len(set(pids(out))) == 1                    # every run in the hetcov process itself
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(r.split(",rep=")[0].strip('"') + ",rep="
                                                                      + r.split(",rep=")[1].split('"')[0]
                                                                      for r in rows[1:])
    for run_dir in (out / "runs").iterdir():           # every run is an ordinary run directory
        assert (run_dir / C.SUMMARY_FILE).is_file() and (run_dir / C.MANIFEST_FILE).is_file()
    plot = hetcov("plot", out / "runs" / "k=3,gamma=5,rep=1", cwd=folder)
    assert "cost_vs_time.png" in plot.stdout
    assert "small: 18 of 18 runs finished" in proc.stdout and "on 1 worker (this process)" in proc.stdout


@pytest.mark.slow
def test_a_local_cluster_of_worker_processes_gives_the_same_results(reference):
    folder, _ = reference
    proc = hetcov("study", "study.yaml", "--out", "cluster", "--workers", "2", cwd=folder)
    assert "on 2 worker processes (Dask LocalCluster)" in proc.stdout
    for name in (C.RESULTS_CSV, C.STATS_CSV, C.PLAN_CSV):
        serial = (folder / "serial" / name).read_text().replace(str(folder / "serial"), "OUT")
        cluster = (folder / "cluster" / name).read_text().replace(str(folder / "cluster"), "OUT")
        assert cluster == serial, name
    workers = set(pids(folder / "cluster"))
    assert len(workers) == 2 and not workers & set(pids(folder / "serial"))


def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_dask_cluster_started_elsewhere_gives_the_same_results(reference, tmp_path):
    folder, _ = reference
    elsewhere = tmp_path / "elsewhere"              # the workers' current directory: not the study's
    elsewhere.mkdir()
    env = dict(os.environ, TMPDIR=str(elsewhere))
    dask = Path(sys.executable).parent / "dask"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                  "--dashboard-address", "127.0.0.1:0"], cwd=elsewhere, env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = subprocess.Popen([dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--host",
                                "127.0.0.1", "--dashboard-address", "127.0.0.1:0", "--local-directory",
                                str(elsewhere / "scratch")], cwd=elsewhere, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        proc = hetcov("study", "study.yaml", "--out", "remote", "--scheduler", address, cwd=folder)
        assert f"on 2 workers (Dask cluster at {address})" in proc.stdout
        for name in (C.RESULTS_CSV, C.STATS_CSV):
            serial = (folder / "serial" / name).read_text()
            assert (folder / "remote" / name).read_text() == serial, name
        assert len(set(pids(folder / "remote"))) == 2
        assert not list(elsewhere.glob("runs*")) and not list(elsewhere.glob("studies"))
        again = hetcov("study", "study.yaml", "--out", "remote", "--scheduler", address, cwd=folder)
        assert "Nothing to run in this session" in again.stdout
    finally:
        for proc in (workers, scheduler):          # workers first: the scheduler then stops at once
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.mark.slow
def test_a_scheduler_that_is_not_there_is_one_line(tmp_path):
    setup(tmp_path)
    proc = hetcov("study", "study.yaml", "--scheduler", f"tcp://127.0.0.1:{_free_port()}", cwd=tmp_path,
                  check=False)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "cannot connect to a Dask scheduler there" in proc.stderr


SLOW_STUDY = {**STUDY, "name": "slow"}
SLOW_SCENARIO = {**SCENARIO, "timing": {**SCENARIO["timing"], "stop_time": 12, "tolerance": 0}}


@pytest.fixture(scope="module")
def slow_reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("slow_reference")
    setup(folder, SLOW_STUDY, SLOW_SCENARIO)
    hetcov("study", "study.yaml", "--out", "ref", "--workers", "1", cwd=folder)
    return (folder / "ref" / C.RESULTS_CSV).read_text().replace(str(folder / "ref"), "OUT")


@pytest.mark.slow
@pytest.mark.parametrize("sig, workers", [(signal.SIGKILL, 2), (signal.SIGINT, 2), (signal.SIGINT, 1)],
                         ids=["SIGKILL-cluster", "SIGINT-cluster", "SIGINT-this-process"])
def test_a_study_killed_midway_resumes_without_running_anything_twice(slow_reference, tmp_path, sig, workers):
    setup(tmp_path, SLOW_STUDY, SLOW_SCENARIO)
    out = tmp_path / "study"
    scratch = tmp_path / "tmp"                       # what a killed process cannot clean up stays here
    scratch.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "study", "study.yaml", "--out", "study",
                             "--workers", str(workers)], cwd=tmp_path, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, TMPDIR=str(scratch)))
    deadline = time.monotonic() + 300
    while not ((out / C.RUNS_LOG).is_file() and len(records(out)) >= 5):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    os.killpg(proc.pid, sig)                           # the whole group, as a terminal's Ctrl-C does
    stdout, stderr = proc.communicate(timeout=120)
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == 130, stderr
        assert "interrupted" in stderr and "run the same command again to resume" in stderr
        assert "Traceback" not in stderr
        rows = (out / C.RESULTS_CSV).read_text().splitlines()
        assert len(rows) == 19                          # every run listed, finished or not
        done = complete_summaries(out)
        for row in rows[1:]:
            run = row.split('"')[1]
            assert (",completed," in row) == (run in done), row
        assert (out / "report.html").is_file() and not list(out.rglob(".hetcov-*"))
    before = complete_summaries(out)
    assert 5 <= len(before) < 18
    logged = len(records(out))
    gone = time.monotonic() + 60                        # every process of the killed group has ended
    while True:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() < gone, "processes of the killed study are still running"
        time.sleep(0.1)
    hetcov("study", "study.yaml", "--out", "study", "--workers", str(workers), cwd=tmp_path)
    after = complete_summaries(out)
    assert len(after) == 18
    assert {run: after[run] for run in before} == before, "a finished run was run again"
    session2 = [r["run"] for r in records(out)[logged:]]
    assert not set(session2) & set(before)
    assert sorted(session2) == sorted(set(after) - set(before))
    assert max(Counter(r["run"] for r in records(out) if r["status"] in C.FINAL_STATUSES).values()) == 1
    results = (out / C.RESULTS_CSV).read_text().replace(str(out), "OUT")
    assert results == slow_reference, "the resumed study lost or changed a result"
