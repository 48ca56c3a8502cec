"""Agent processes forked by the launcher (agents/launcher.py): each its own process and session,
the same trajectories as agents started as new interpreters, and nothing left behind when the
launcher or the master dies."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from hetcov.scenario.schema import Transport
from hetcov.transport.zenoh import ZenohTransport
from zenoh_support import drive, gone, make_specs, reference, setpoints_for  # noqa: F401 (fixture)


def _stat(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[1]), int(fields[3])          # parent, session


def test_forked_agents_are_processes_of_their_own_and_step_as_exec_ones(make_specs, tmp_path):
    specs = make_specs(3)
    ref = reference(specs, 15)
    runs, seen = {}, {}
    for method in ("fork", "exec"):
        tr = ZenohTransport(Transport.parse({"spawn_method": method}), run_dir=tmp_path / method)

        def look(k, transport, method=method):
            if k == 2:
                seen[method] = {i: p.pid for i, p in transport._procs.items()}
                if method == "fork":
                    seen["launcher"] = transport._launcher.proc.pid
                    seen["stat"] = {pid: _stat(pid) for pid in seen[method].values()}

        try:
            runs[method], results = drive(tr, specs, 15, look)
        finally:
            tr.close()
        assert all(r.alive.all() for r in results)
    assert runs["fork"].tobytes() == runs["exec"].tobytes() == ref.tobytes()
    pids = list(seen["fork"].values())
    assert len(set(pids)) == 3
    assert all(seen["stat"][pid] == (seen["launcher"], pid) for pid in pids)   # the launcher's, own session
    assert all(gone(pid) for pid in pids + [seen["launcher"]])


def test_a_killed_launcher_leaves_its_agents_running_and_lost_ones_still_seen(make_specs, tmp_path):
    specs = make_specs(3)
    tr = ZenohTransport(Transport.parse({"timeout": 0.5}), run_dir=tmp_path)
    try:
        drive(tr, specs, 3)
        launcher = tr._launcher.proc
        launcher.kill()
        launcher.wait(5)
        results = drive_on(tr, 3, 6)
        assert all(r.alive.all() for r in results)
        victim = tr._procs[1]
        victim.kill()                            # through its pidfd: the launcher is gone
        victim.wait(5)
        assert victim.returncode == -1           # its code went with the launcher
        results = drive_on(tr, 6, 9)
        assert results[-1].alive.tolist() == [True, False, True]
        pids = [p.pid for p in tr._procs.values()]
    finally:
        tr.close()
    assert all(gone(pid) for pid in pids)


def drive_on(tr, k0, k1):
    results = []
    for k in range(k0, k1):
        sp, m = setpoints_for(k, len(tr.specs))
        results.append(tr.step(k, k * 0.05, 0.05, sp, m))
    return results


MASTER = textwrap.dedent('''
    import sys, json
    from hetcov.contracts import AgentSpec
    from hetcov.scenario.schema import Transport
    from hetcov.transport.zenoh import ZenohTransport
    specs = [AgentSpec(**s) for s in json.loads(sys.argv[1])]
    tr = ZenohTransport(Transport(), run_dir=sys.argv[2])
    tr.start(specs, 0.0)
    print(json.dumps([tr._launcher.proc.pid] + [p.pid for p in tr._procs.values()]), flush=True)
    sys.stdin.read()
''')


def test_a_killed_master_takes_its_launcher_and_agents_with_it(make_specs, tmp_path):
    specs = [{"id": s.id, "kind": s.kind, "group": s.group, "fmu": None, "parameters": s.parameters}
             for s in make_specs(3)]
    master = subprocess.Popen([sys.executable, "-c", MASTER, json.dumps(specs), str(tmp_path)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    pids = []
    try:
        pids = json.loads(master.stdout.readline())
        assert len(set(pids)) == 4
        master.send_signal(signal.SIGKILL)
        master.wait(5)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and not all(gone(pid) for pid in pids):
            time.sleep(0.05)
        assert all(gone(pid) for pid in pids)
    finally:
        if master.poll() is None:
            master.kill()
        for pid in pids:
            if not gone(pid):
                os.kill(pid, signal.SIGKILL)


def _threads(pid):
    return sorted((Path(f"/proc/{pid}/task") / t / "comm").read_text().strip()
                  for t in os.listdir(f"/proc/{pid}/task"))


def test_spawned_agents_run_one_zenoh_runtime_thread_unless_the_user_set_zenoh_runtime(
        make_specs, tmp_path, monkeypatch):
    monkeypatch.delenv("ZENOH_RUNTIME", raising=False)    # (`hetcov router` run in this process sets it)
    specs = make_specs(2)
    for method in ("fork", "exec"):
        tr = ZenohTransport(Transport.parse({"spawn_method": method}), run_dir=tmp_path / method)
        try:
            drive(tr, specs, 2)
            for proc in tr._procs.values():
                # (a forked child's title took the memory /proc shows as its environment: its
                # launcher's environment is the child's)
                pid = tr._launcher.proc.pid if method == "fork" else proc.pid
                environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
                assert any(e.startswith(b"ZENOH_RUNTIME=(app: (worker_threads: 1)") for e in environ)
                zenoh_threads = [t for t in _threads(proc.pid) if t.split("-")[0] in
                                 ("app", "acc", "tx", "rx", "net")]
                assert zenoh_threads and all(t.startswith("app-") for t in zenoh_threads), \
                    (method, _threads(proc.pid))          # (an app-1 may stand in while app-0 blocks)
                assert os.path.basename(sys.executable)[:15] in _threads(proc.pid)    # its name, as exec's
        finally:
            tr.close()
    monkeypatch.setenv("ZENOH_RUNTIME", "(rx: (worker_threads: 3))")     # the user's own stands
    tr = ZenohTransport(Transport(), run_dir=tmp_path / "own")
    try:
        drive(tr, specs, 2)
        pid = tr._procs[0].pid
        environ = Path(f"/proc/{tr._launcher.proc.pid}/environ").read_bytes().split(b"\0")
        assert b"ZENOH_RUNTIME=(rx: (worker_threads: 3))" in environ
        assert sum(t.startswith("rx-") for t in _threads(pid)) == 3, _threads(pid)
    finally:
        tr.close()
