"""Where a study's runs execute: in this process, on a Dask LocalCluster of worker processes (one
per core by default), or on an existing Dask cluster (`--scheduler tcp://host:8786`).

An executor runs `worker.run_point` on every task and calls `done(task, record)` as each finishes,
in the order they finish. Ctrl-C raises KeyboardInterrupt out of `run` after the unfinished runs
are cancelled; `close()` shuts down what the executor started (never a cluster it only joined).
"""

import logging
import os
import signal
import tempfile
import uuid

import hetcov
from hetcov.errors import HetcovError

from .worker import probe, run_point

CONNECT_TIMEOUT_S = 10
WORKERS_TIMEOUT_S = 60


def local_cores():
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


class Serial:
    """Every run in this process, one after the other."""

    description = "1 worker (this process)"
    workers = 1

    def run(self, tasks, done):
        for task in tasks:
            record = run_point(task)
            done(task, record)
            if record["status"] == "interrupted":
                raise KeyboardInterrupt

    def close(self):
        pass


def _failure(exc):
    """A record's reason for a run whose task failed in Dask itself (its worker died, ...)."""
    name = type(exc).__name__
    if name == "KilledWorker":
        return ("the worker processes running it died (an FMU crashed the process, or it ran out of "
                f"memory): {' '.join(str(exc).split())[:200]}")
    if name == "CancelledError":
        return "cancelled"
    return f"{name}: {' '.join(str(exc).split())[:300]}"


class DaskCluster:
    """A Dask client: on a LocalCluster of `workers` processes this object starts, or connected
    to the scheduler at `address`. `study_dir` must be visible to every worker at the same path."""

    def __init__(self, study_dir, workers=None, address=None):
        # loaded only for parallel studies: dask.distributed takes about a second to import
        import dask
        from dask.distributed import Client, LocalCluster

        self.cluster = self.client = self.scratch = self.config = None
        logging.getLogger("distributed").setLevel(logging.ERROR)
        try:
            if address is None:
                n = workers or local_cores()
                self.scratch = tempfile.TemporaryDirectory(prefix="hetcov-dask-")
                # a run whose process dies (an FMU crash) is tried once more, then recorded as failed
                self.config = dask.config.set({"temporary-directory": self.scratch.name,
                                               "distributed.scheduler.allowed-failures": 1})
                # Worker processes inherit an ignored SIGINT: Ctrl-C stops the study here, in the
                # client, which then stops the workers (instead of each printing a traceback).
                previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
                try:
                    self.cluster = LocalCluster(
                        n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0",
                        local_directory=self.scratch.name, silence_logs=logging.ERROR)
                    self.client = Client(self.cluster, set_as_default=False)
                finally:
                    signal.signal(signal.SIGINT, previous)
                self._check_workers("the local cluster", str(study_dir))     # also loads hetcov there
                self.description = f"{n} worker processes (Dask LocalCluster)"
            else:
                try:
                    self.client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
                except (OSError, TimeoutError) as exc:
                    raise HetcovError(f"--scheduler {address}: cannot connect to a Dask scheduler "
                                      f"there: {' '.join(str(exc).split())[:200]}") from None
                try:
                    self.client.wait_for_workers(1, timeout=WORKERS_TIMEOUT_S)
                except TimeoutError:
                    raise HetcovError(f"--scheduler {address}: the cluster has no workers (waited "
                                      f"{WORKERS_TIMEOUT_S} s); start some with `dask worker "
                                      f"{address}`") from None
                self._check_workers(f"--scheduler {address}", str(study_dir))
                self.description = f"{self.workers} workers (Dask cluster at {address})"
        except BaseException:
            self.close()
            raise

    @property
    def workers(self):
        return len(self.client.scheduler_info(n_workers=-1)["workers"])

    def _check_workers(self, where, study_dir):
        """Every worker imports hetcov, has this version and sees the study directory."""
        try:
            answers = self.client.run(probe, study_dir)
        except Exception as exc:
            raise HetcovError(f"{where}: its workers cannot run hetcov ({type(exc).__name__}: "
                              f"{' '.join(str(exc).split())[:160]}); install hetcov on every "
                              "worker") from None
        for worker, answer in sorted(answers.items()):
            if answer["version"] != hetcov.__version__:
                raise HetcovError(f"{where}: worker {worker} has hetcov {answer['version']}, "
                                  f"this machine {hetcov.__version__}; install the same version on every worker")
            if not answer["sees_study"]:
                raise HetcovError(f"{where}: worker {worker} on {answer['host']} cannot see the "
                                  f"study directory {study_dir}; it must be on a file system every worker "
                                  "shares, at the same path")

    def run(self, tasks, done):
        from dask.distributed import as_completed

        session = uuid.uuid4().hex[:8]
        futures = {}
        for i, task in enumerate(tasks):
            future = self.client.submit(run_point, task, key=f"hetcov-run-{session}-{i}", pure=False,
                                        priority=-i)
            futures[future] = task
        try:
            for future in as_completed(list(futures), loop=self.client.loop):
                task = futures.pop(future)
                try:
                    record = future.result()
                except Exception as exc:
                    record = {"run": task["run"], "status": "error", "reason": _failure(exc),
                              "worker": "", "wall_time_s": None}
                done(task, record)
        except KeyboardInterrupt:
            self.client.cancel(list(futures), force=True)
            raise

    def close(self):
        for part in (self.client, self.cluster):
            if part is not None:
                try:
                    part.close()
                except Exception:
                    pass
        if self.config is not None:
            self.config.__exit__(None, None, None)
        if self.scratch is not None:
            self.scratch.cleanup()


def check_executor(workers=None, scheduler=None):
    """The command line's --workers and --scheduler make sense (raises HetcovError)."""
    if scheduler is not None and workers is not None:
        raise HetcovError("--workers and --scheduler: give one (the cluster behind --scheduler has "
                          "its own workers)")
    if workers is not None and workers < 1:
        raise HetcovError(f"--workers {workers}: expected a number of worker processes, 1 or more")


def make_executor(study_dir, workers=None, scheduler=None):
    """Serial for `workers == 1`, else a DaskCluster (local, or on `scheduler`)."""
    check_executor(workers, scheduler)
    if scheduler is None and workers == 1:
        return Serial()
    return DaskCluster(study_dir, workers, scheduler)
