"""The agents' launcher (a fork server): one Python process that has imported the agent process's
modules once and forks one child per agent process the master asks for.

Every child is still its own OS process with its own pid, its own session (setsid), the master's own
stdin pipe and its command line as its process title (`ps` shows `python -m hetcov.agents.host
--spec ...`, as one string), and runs exactly what that command (or `.host_process`'s) runs with the
same arguments; it only skips starting an interpreter and importing numpy, fmpy, zenoh and
hetcov (about 0.15 to 0.3 s of CPU per process). Nothing opens a zenoh session or an FMU before the
fork: importing zenoh starts no thread (its runtimes start with the first session), and the launcher
has no thread of its own, so each child starts its zenoh runtime and loads its FMU itself.

The master talks to the launcher over a Unix socket pair (SOCK_SEQPACKET, one message a datagram):
it sends a request (JSON: the module and its arguments) with two file descriptors, the child's
stdin (the read end of the master's pipe) and its stdout/stderr (its log file); the launcher answers
with the child's pid and a pidfd for it (so the master signals exactly that process, never a later
one with the same pid) and, when the child ends, its exit code (as `subprocess.Popen.returncode`).
The launcher ends when the master's end of the socket closes (the master ended or died); the
children end on their own when their stdin pipes close, as spawned agent processes always do.

    python -m hetcov.agents.launcher --socket FD [--fmu PATH ...] [--decentralised]
"""

import argparse
import json
import os
import select
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time

import setproctitle

import hetcov.agents.host as _host
import hetcov.agents.host_process as _host_process
from hetcov.agents.batch import _stepper
from hetcov.agents.fmu_agent import _description
from hetcov.errors import HetcovError

MODULES = {"hetcov.agents.host": _host.main, "hetcov.agents.host_process": _host_process.main}
_MAX_MESSAGE = 1 << 20


def available():
    """Whether this platform can fork agents with pidfds (Linux 5.3 and later)."""
    return hasattr(os, "fork") and hasattr(os, "pidfd_open") and hasattr(signal, "pidfd_send_signal")


# ---- the launcher process ---------------------------------------------------------------------
def _preload(fmus, decentralised):
    """What every child would otherwise do first: the FMUs' model descriptions, the native stepper,
    and (decentralised runs) the agent's own outer step with its geometry."""
    for path in fmus:
        try:
            _description(path)
        except Exception:
            pass                                 # the child reports it, in its own log
    try:
        _stepper()
    except (HetcovError, OSError):
        pass                                     # no C compiler: the children step through fmpy
    if decentralised:
        import hetcov.agents.outer  # noqa: F401  (geometry, scipy, shapely: decentralised agents only)


def _child(request, stdin_fd, log_fd, sock):
    """In the forked child: become the agent process the request names; returns its exit code."""
    sock.close()
    os.setsid()
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGCHLD):
        signal.signal(signum, signal.SIG_DFL)
    os.dup2(stdin_fd, 0)
    os.dup2(log_fd, 1)
    os.dup2(log_fd, 2)
    os.close(stdin_fd)
    os.close(log_fd)
    sys.argv = [request["module"], *request["argv"]]
    # what `ps` and /proc/<pid>/cmdline show: the command this child stands for (one string)
    setproctitle.setproctitle(shlex.join([sys.executable, "-m", request["module"], *request["argv"]]))
    setproctitle.setthreadtitle(os.path.basename(sys.executable)[:15])   # its name, as exec gives it
    return MODULES[request["module"]](request["argv"])


def serve(sock):
    """Fork a child for every request until the master's end closes; returns None in the launcher,
    the child's exit code in a child."""
    children = {}                                # pidfd -> pid
    poller = select.poll()                       # (poll, not select: more than 1024 descriptors)
    poller.register(sock, select.POLLIN)
    while True:
        ready = {fd for fd, _ in poller.poll()}
        for fd in ready & children.keys():
            pid = children.pop(fd)
            poller.unregister(fd)
            _, status = os.waitpid(pid, 0)
            os.close(fd)
            _send(sock, {"exit": pid, "code": os.waitstatus_to_exitcode(status)})
        if sock.fileno() not in ready:
            continue
        try:
            data, fds, _, _ = socket.recv_fds(sock, _MAX_MESSAGE, 2)
        except OSError:
            data, fds = b"", []
        if not data:
            return None                          # the master closed its end
        request = json.loads(data)
        pid = os.fork()
        if pid == 0:
            for fd in children:
                os.close(fd)
            return _child(request, fds[0], fds[1], sock)
        for fd in fds:
            os.close(fd)
        pidfd = os.pidfd_open(pid)
        children[pidfd] = pid
        poller.register(pidfd, select.POLLIN)
        try:
            socket.send_fds(sock, [json.dumps({"pid": pid}).encode()], [pidfd])
        except OSError:
            return None                          # the master is gone


def _send(sock, message):
    try:
        sock.send(json.dumps(message).encode())
    except OSError:
        pass                                     # the master is gone


def main(argv=None):
    parser = argparse.ArgumentParser(prog="hetcov.agents.launcher")
    parser.add_argument("--socket", type=int, required=True, help="the master's socket (inherited fd)")
    parser.add_argument("--fmu", action="append", default=[], help="an FMU whose description to read once")
    parser.add_argument("--decentralised", action="store_true", help="also load the agents' own outer step")
    args = parser.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the master ends the launcher by closing the socket
    sock = socket.socket(fileno=args.socket)
    _preload(args.fmu, args.decentralised)
    code = serve(sock)
    if code is None:                             # the launcher itself: nothing to flush or close
        os._exit(0)
    return code


# ---- the master's side ------------------------------------------------------------------------
class LauncherGone(Exception):
    pass


class Launcher:
    """The master's handle on its launcher: `spawn` returns a ForkedProcess per agent process."""

    def __init__(self, executable, env, stderr, fmus=(), decentralised=False):
        self._sock, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        cmd = [executable, "-m", "hetcov.agents.launcher", "--socket", str(theirs.fileno())]
        cmd += [a for path in fmus for a in ("--fmu", str(path))]
        if decentralised:
            cmd.append("--decentralised")
        try:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=stderr or subprocess.DEVNULL,
                                         stderr=stderr, pass_fds=(theirs.fileno(),), start_new_session=True,
                                         env=env)
        finally:
            theirs.close()
        self._lock = threading.Lock()            # one request and its answer at a time
        self._replies = []
        self._cond = threading.Condition()
        self._procs = {}                         # pid -> ForkedProcess
        self._early = {}                         # pid -> exit code, of a child that ended before spawn() returned
        self._gone = False
        threading.Thread(target=self._read, daemon=True, name="launcher").start()

    def spawn(self, module, argv, log, timeout=60.0):
        """A child running `python -m module argv` (stdin: a new pipe from here; stdout and stderr:
        `log`, a binary file, or nothing)."""
        read_end, write_end = os.pipe()
        devnull = None
        try:
            out = log.fileno() if log is not None else (devnull := os.open(os.devnull, os.O_WRONLY))
            with self._lock:
                try:
                    socket.send_fds(self._sock, [json.dumps({"module": module, "argv": list(argv)}).encode()],
                                    [read_end, out])
                except OSError:
                    raise LauncherGone("the agents' launcher is gone") from None
                reply = self._reply(timeout)
        except BaseException:
            os.close(write_end)
            raise
        finally:
            os.close(read_end)
            if devnull is not None:
                os.close(devnull)
        pid, pidfd = reply
        proc = ForkedProcess(pid, pidfd, os.fdopen(write_end, "wb"), self)
        with self._cond:
            self._procs[pid] = proc
            early = self._early.pop(pid, None)
        if early is not None:
            proc._exited(early)
        return proc

    def _reply(self, timeout):
        deadline = time.monotonic() + timeout
        with self._cond:
            while not self._replies:
                left = deadline - time.monotonic()
                if self._gone or left <= 0:
                    raise LauncherGone("the agents' launcher is gone" if self._gone else
                                       f"the agents' launcher did not answer within {timeout:g} s")
                self._cond.wait(min(left, 3600.0))
            return self._replies.pop(0)

    def _read(self):
        while True:
            try:
                data, fds, _, _ = socket.recv_fds(self._sock, _MAX_MESSAGE, 1)
            except OSError:
                data, fds = b"", []
            if not data:
                break
            message = json.loads(data)
            if "pid" in message:
                with self._cond:
                    self._replies.append((message["pid"], fds[0]))
                    self._cond.notify_all()
                continue
            with self._cond:
                proc = self._procs.get(message["exit"])
                if proc is None:                 # it ended before spawn() registered it
                    self._early[message["exit"]] = message["code"]
            if proc is not None:
                proc._exited(message["code"])
        with self._cond:
            self._gone = True
            self._cond.notify_all()
            procs = list(self._procs.values())
        for proc in procs:
            proc._launcher_gone()

    def close(self):
        """End the launcher (after its children: their exit codes come through it)."""
        try:
            self._sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self._sock.close()
        try:
            self.proc.wait(2.0)
        except Exception:
            self.proc.kill()
            self.proc.wait()
        for proc in self._procs.values():
            proc.close()


class ForkedProcess:
    """A forked agent process, with what the master uses of subprocess.Popen: pid, stdin, poll(),
    wait(), send_signal(), terminate(), kill(), returncode."""

    def __init__(self, pid, pidfd, stdin, launcher):
        self.pid, self.stdin, self.returncode = pid, stdin, None
        self._pidfd = pidfd
        self._done = threading.Event()
        self._launcher = launcher

    def _exited(self, code):
        self.returncode = code
        self._done.set()

    def _launcher_gone(self):
        """Without the launcher nobody reports the exit code: the pidfd still says when it ends."""
        threading.Thread(target=self._watch, daemon=True, name=f"agent-{self.pid}").start()

    def _watch(self):
        fd = self._pidfd
        if fd is not None:
            try:
                poller = select.poll()
                poller.register(fd, select.POLLIN)
                poller.poll()
            except (OSError, ValueError):
                pass
        if not self._done.is_set():
            self._exited(-1)                     # ended; its code went with the launcher

    def close(self):
        fd, self._pidfd = self._pidfd, None
        if fd is not None:
            os.close(fd)

    def poll(self):
        return self.returncode

    def wait(self, timeout=None):
        if not self._done.wait(timeout):
            raise subprocess.TimeoutExpired(f"agent process {self.pid}", timeout)
        return self.returncode

    def send_signal(self, signum):
        """Signal this process (through its pidfd: never another process that got its pid later)."""
        fd = self._pidfd
        if fd is None:
            return
        try:
            signal.pidfd_send_signal(fd, signum)
        except ProcessLookupError:
            pass                                 # it ended

    def terminate(self):
        self.send_signal(signal.SIGTERM)

    def kill(self):
        self.send_signal(signal.SIGKILL)


if __name__ == "__main__":
    sys.exit(main())
