"""A distributed run as on several machines: a `hetcov router`, a master and agent processes, each
on a host of a `Network` (bench/netns.py), or all on loopback when there is no network.

Used by the namespace tests and the router benchmark; every process is a real `hetcov` command.
"""

import json
import subprocess
import sys
import time
from pathlib import Path

from hetcov.agents.bus import free_endpoint

ROUTER_PORT = 7447
KINDS = ("single_integrator", "double_integrator", "unicycle")


def spread_team(n, steps, name, **extra):
    """A scenario (dict) of n agents of the three kinds in turn, spread over the square, running for
    exactly `steps` communication steps (0.05 s; outer step every 10)."""
    groups = []
    for g, kind in enumerate(KINDS):
        ids = [i for i in range(n) if i % 3 == g]
        group = {"kind": kind,
                 "positions": [[0.5 + 9 * ((i * 37) % 97) / 97, 0.5 + 9 * ((i * 61) % 89) / 89] for i in ids]}
        if kind == "unicycle":
            group["headings"] = [0.1 * i for i in ids]
        groups.append(group)
    return {"name": name, "agents": groups, "control": {"mass_input": "one"},
            "timing": {"comm_step": 0.05, "outer_period": 0.5, "stop_time": steps * 0.05, "solver_step": 0.01,
                       "tolerance": 0.0}, **extra}


def hetcov(*args):
    return [sys.executable, "-m", "hetcov.cli", *map(str, args)]


class Cluster:
    """`net`: a Network with hosts "router", "master" and agent hosts, or None (loopback)."""

    def __init__(self, net, folder, tls=None, users=None):
        """`tls`: {"cert", "key", "ca"} PEM paths (the certificate must name the router's address);
        `users`: {user: password} the router accepts (the first one is used by everybody)."""
        self.net, self.folder = net, Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.tls, self.users = tls, users
        self.procs = []
        host = net.address("router") if net else "127.0.0.1"
        port = ROUTER_PORT if net else int(free_endpoint().rsplit(":", 1)[1])
        self.endpoint = f"{'tls' if tls else 'tcp'}/{host}:{port}"
        self.client_config = self._client_config()

    # ---- processes -----------------------------------------------------------------------------
    def popen(self, host, args, **kwargs):
        kwargs.setdefault("stdin", subprocess.DEVNULL)
        if self.net is not None:
            proc = self.net.popen(host, args, **kwargs)
        else:
            proc = subprocess.Popen(args, **kwargs)
        self.procs.append(proc)
        return proc

    def start_router(self, timeout=30):
        args = ["router", "--listen", self.endpoint]
        if self.users:
            creds = self.folder / "credentials.txt"
            creds.write_text("".join(f"{u}:{p}\n" for u, p in self.users.items()))
            args += ["--auth", creds]
        if self.tls:
            conf = self.folder / "router.json5"
            conf.write_text(json.dumps({"transport": {"link": {"tls": {
                "listen_certificate": str(self.tls["cert"]), "listen_private_key": str(self.tls["key"])}}}}))
            args += ["--zenoh-config", conf]
        proc = self.popen("router", hetcov(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = proc.stdout.readline()
        if "listening" not in line:
            proc.kill()
            raise RuntimeError(f"router did not start: {line} {proc.stderr.read()}")
        return proc

    def _client_config(self):
        config = {}
        if self.users:
            user, password = next(iter(self.users.items()))
            config.setdefault("transport", {})["auth"] = {"usrpwd": {"user": user, "password": password}}
        if self.tls:
            config.setdefault("transport", {})["link"] = {"tls": {"root_ca_certificate": str(self.tls["ca"])}}
        if not config:
            return None
        path = self.folder / "client.json5"
        path.write_text(json.dumps(config))
        return path

    def transport_sets(self, key_file=None):
        """The --set overrides that put a master of a scenario on this cluster, agents started by hand."""
        sets = ["transport.kind=zenoh", f"transport.connect={self.endpoint}", "transport.spawn=false",
                "transport.start_timeout=300"]
        if self.client_config:
            sets.append(f"transport.config={self.client_config}")
        if key_file:
            sets.append(f"transport.key_file={key_file}")
        return sets

    def start_master(self, scenario, out, key_file=None, sets=(), host="master"):
        overrides = [*self.transport_sets(key_file), *sets]
        args = hetcov("run", scenario, "--out", out, "--quiet", *[a for s in overrides for a in ("--set", s)])
        return self.popen(host, args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def start_agent(self, scenario, agent_id, host, key_file=None, wait=120, extra=(), log=None):
        args = ["agent", "--scenario", scenario, "--id", agent_id, "--connect", self.endpoint, "--wait", wait]
        if self.client_config:
            args += ["--zenoh-config", self.client_config]
        if key_file:
            args += ["--key-file", key_file]
        out = open(log, "w") if log else subprocess.DEVNULL
        try:
            return self.popen(host, hetcov(*args, *extra), stdout=out, stderr=subprocess.STDOUT)
        finally:
            if log:
                out.close()

    def start_agents(self, scenario, hosts_of, key_file=None, logs=None, **kwargs):
        """`hosts_of`: {agent id: host}; returns {agent id: process}."""
        return {i: self.start_agent(scenario, i, host, key_file,
                                    log=None if logs is None else Path(logs) / f"agent{i}.log", **kwargs)
                for i, host in hosts_of.items()}

    def close(self):
        for proc in self.procs:
            if proc.poll() is None:
                proc.terminate()
        deadline = time.monotonic() + 5
        for proc in self.procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self.procs = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
