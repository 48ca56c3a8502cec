"""One run of a study, as a pure function a Dask worker (or this process) calls.

`run_point(task) -> record`: the task holds the run's resolved scenario (every path absolute, so
the worker's current directory does not matter), its run directory (absolute) and whether an
earlier, unfinished run there is replaced. The run goes through the normal run path: the scenario
loaded by load_scenario, the directory prepared by prepare_run_dir, the run by cosim.master.run.
Nothing raises: a failure before or during the run comes back as a record with its reason.
"""

import fcntl
import os
import socket
import time
from contextlib import contextmanager
from pathlib import Path

import hetcov
from hetcov.agents.check import check_agents
from hetcov.cosim.master import run
from hetcov.errors import HetcovError
from hetcov.results.manifest import prepare_run_dir
from hetcov.scenario import load_scenario


@contextmanager
def _locked(folder):
    """Hold an exclusive lock on `folder` (a worker of an interrupted study may still be writing
    into it); raises HetcovError when another process holds it. File systems without locks pass."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise HetcovError(f"{folder}: another process is running this run (an earlier study "
                              "still running?); it is retried on the next run of the study") from None
        except OSError:
            pass
        yield
    finally:
        os.close(fd)


def run_point(task):
    """Run one study run; returns {run, status, reason, wall_time_s, worker}."""
    start = time.perf_counter()
    record = {"run": task["run"], "status": "error", "reason": "",
              "worker": f"{socket.gethostname()}:{os.getpid()}"}
    run_dir = Path(task["dir"])
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        with _locked(run_dir):
            scenario = load_scenario(task["source"], output_dir=run_dir, text=task["scenario"])
            prepare_run_dir(run_dir, None, force=task["replace"], option="run directory")
            if scenario.control.move != "jump":
                check_agents(scenario.agents, scenario.source,
                             instantiate=scenario.transport.kind == "inprocess")
            summary = run(scenario, out_dir=run_dir)
        record.update(status=summary["status"], reason=summary["reason"])
    except HetcovError as exc:
        record["reason"] = str(exc)
    except KeyboardInterrupt:
        record.update(status="interrupted", reason="interrupted by the user (Ctrl-C)")
    except Exception as exc:
        record["reason"] = f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"
    record["wall_time_s"] = time.perf_counter() - start
    return record


def probe(study_dir):
    """What a worker reports before a study starts: hetcov's version and whether it sees the study
    directory (it must, at the same path, on every worker)."""
    return {"version": getattr(hetcov, "__version__", "?"), "sees_study": os.path.isdir(study_dir),
            "host": socket.gethostname()}
