"""Hosts for tests and benchmarks: Linux network namespaces on one private /24, joined by veth links to a bridge.

    with Network(["router", "master", "a", "b"]) as net:
        net.address("router")                      # 10.77.0.1
        proc = net.popen("a", [sys.executable, ...]) # a real process inside host a
        net.cut("b"); net.mend("b")                # pull and replug host b's cable

The bridge lives in a namespace of its own, so nothing is added to the root namespace. Every name
carries this process's pid and a counter: test runs of other people on the same machine do not
collide, and the addresses exist only inside these namespaces. `close` (also on a failing test,
and at interpreter exit) kills the processes started here and deletes every namespace; the
namespaces of a run killed outright (its pid gone, no process inside) are deleted by the next one.
"""

import atexit
import itertools
import os
import re
import shutil
import subprocess
import time

SUBNET = "10.77.0"
_counter = itertools.count()
_open = set()


def _ip(*args, check=True):
    proc = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
    if check and proc.returncode != 0:
        raise OSError(f"ip {' '.join(args)}: {proc.stderr.strip() or proc.returncode}")
    return proc


def unavailable():
    """Why namespaces cannot be made here (None when they can)."""
    if shutil.which("ip") is None:
        return "the `ip` command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root"
    name = f"hcprobe{os.getpid()}"
    try:
        _ip("netns", "add", name)
    except OSError as exc:
        return f"cannot create a network namespace: {exc}"
    try:
        _ip("link", "add", "p0", "netns", name, "type", "veth", "peer", "name", "p1", "netns", name)
    except OSError as exc:
        return f"cannot create a veth link: {exc}"
    finally:
        _ip("netns", "del", name, check=False)
    return None


def _sweep_stale():
    """Delete the namespaces of earlier runs that were killed before they could close them."""
    listed = _ip("netns", "list", check=False).stdout.split("\n")
    for name in (line.split()[0] for line in listed if line.strip()):
        owner = re.fullmatch(r"hc(\d+)n\d+\w*", name)
        if owner is None or int(owner.group(1)) == os.getpid() or os.path.exists(f"/proc/{owner.group(1)}"):
            continue
        if not _ip("netns", "pids", name, check=False).stdout.strip():
            _ip("netns", "del", name, check=False)


class Network:
    def __init__(self, hosts):
        _sweep_stale()
        self.tag = f"hc{os.getpid()}n{next(_counter)}"
        self.hosts = list(hosts)
        self.bridge = f"{self.tag}br"
        self._procs = []
        self._made = []
        _open.add(self)
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    def _build(self):
        self._add(self.bridge)
        _ip("-n", self.bridge, "link", "add", "br0", "type", "bridge")
        _ip("-n", self.bridge, "link", "set", "br0", "up")
        for i, host in enumerate(self.hosts, 1):
            ns = self.namespace(host)
            self._add(ns)
            _ip("link", "add", "eth0", "netns", ns, "type", "veth", "peer", "name", f"p{i}",
                "netns", self.bridge)
            _ip("-n", self.bridge, "link", "set", f"p{i}", "master", "br0")
            _ip("-n", self.bridge, "link", "set", f"p{i}", "up")
            _ip("-n", ns, "addr", "add", f"{self.address(host)}/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")

    def _add(self, ns):
        _ip("netns", "add", ns)
        self._made.append(ns)
        _ip("-n", ns, "link", "set", "lo", "up")

    def namespace(self, host):
        return f"{self.tag}{host}"

    def address(self, host):
        return f"{SUBNET}.{self.hosts.index(host) + 1}"

    def command(self, host, args):
        return ["ip", "netns", "exec", self.namespace(host), *map(str, args)]

    def popen(self, host, args, **kwargs):
        """A process inside `host` (ip netns exec execs it: the pid is the process itself)."""
        kwargs.setdefault("stdin", subprocess.DEVNULL)
        proc = subprocess.Popen(self.command(host, args), **kwargs)
        self._procs.append(proc)
        return proc

    def run(self, host, args, **kwargs):
        kwargs.setdefault("capture_output", True)
        kwargs.setdefault("text", True)
        kwargs.setdefault("timeout", 60)
        return subprocess.run(self.command(host, args), **kwargs)

    def _port(self, host):
        return f"p{self.hosts.index(host) + 1}"

    def cut(self, host):
        """Unplug the host's cable (its bridge port goes down; the others see it time out)."""
        _ip("-n", self.bridge, "link", "set", self._port(host), "down")

    def mend(self, host):
        _ip("-n", self.bridge, "link", "set", self._port(host), "up")

    def close(self):
        for proc in self._procs:
            if proc.poll() is None:
                proc.kill()
        for proc in self._procs:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                pass
        self._procs = []
        for ns in reversed(self._made):
            for _ in range(50):                # a namespace is busy until its last process is reaped
                if _ip("netns", "del", ns, check=False).returncode == 0:
                    break
                time.sleep(0.1)
        self._made = []
        _open.discard(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@atexit.register
def _close_all():
    for net in list(_open):
        net.close()
