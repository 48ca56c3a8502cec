"""Every agent its own process on the zenoh bus, stepped in lock-step (wire format: agents/protocol.py).

Scenario `transport` keys (all optional):
    connect        router endpoint (multi-machine); default: listen on loopback, no router
    listen         endpoint the master listens on without a router; default tcp/127.0.0.1:<free port>
    spawn          start one agent process per agent (default true); false: wait for agents started
                   with `hetcov agent` (they may also join later)
    on_agent_loss  continue (default: the lost agent is marked dead) | stop (RunFault)
    timeout        seconds an agent may take to answer one step (default 0.8: a silent agent is
                   lost within a second, a busy machine does not lose agents by accident)
    start_timeout  seconds to wait for the agents at start (default 60 when spawning, else 30)
    config         zenoh configuration file (JSON5) passed through: user/password, TLS, ...
    key_prefix     default "hetcov"

Lock-step: step k publishes one STEP with every live agent's inputs, then waits for each live agent's
POSE of state k + 1. An agent whose liveliness token disappears (process died, link closed) is lost at
once; one that stays silent for `timeout` seconds is lost then (its process, if ours, is killed).
A lost agent keeps its last pose with alive=False. An agent that is not in the run yet (or whose token
reappears after a loss) joins at the end of the next step: it gets INIT at t + h, initialises its FMU
there from its scenario start and is alive from then on (stats["agents_joined"]).
While the run is up, RUN_DIR/bus.json holds the endpoint, key prefix and run id (attach a viewer to
<prefix>/pose/* or start an agent with `hetcov agent --bus RUN_DIR/bus.json`); spawned agents write
their stderr to RUN_DIR/logs/agent<id>.log.
"""

import dataclasses
import json
import os
import secrets
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from hetcov.agents import bus, protocol as P
from hetcov.errors import HetcovError, RunFault

from .base import StepResult, Transport

_JOIN_ATTEMPTS = 3


class ZenohTransport(Transport):
    def __init__(self, run_dir=None, config=None):
        cfg = dict(config or {})
        self.run_dir = None if run_dir is None else Path(run_dir)
        self.connect = _endpoints(cfg, "connect")
        self.listen = _endpoints(cfg, "listen")
        self.spawn = bool(cfg.get("spawn", True))
        self.on_agent_loss = cfg.get("on_agent_loss") or "continue"
        if self.on_agent_loss not in ("continue", "stop"):
            raise HetcovError(f"transport.on_agent_loss: expected continue or stop, got {self.on_agent_loss!r}")
        self.timeout = _positive(cfg, "timeout", 0.8)
        self.start_timeout = _positive(cfg, "start_timeout", 60.0 if self.spawn else 30.0)
        self.zenoh_config = cfg.get("config")
        self.key_prefix = cfg.get("key_prefix") or bus.DEFAULT_KEY_PREFIX
        self.stats = {"dropped_messages": 0, "agents_lost": [], "agents_joined": []}
        self._session = None
        self._procs = {}
        self._logs = []
        self._entities = []
        self._cond = threading.Condition()
        self._dropped = 0
        self._k = 0
        self.bus_file = None

    # ---- start -------------------------------------------------------------------------------
    def start(self, agents, t0):
        self.specs = list(agents)
        n = len(self.specs)
        self._index = {spec.id: i for i, spec in enumerate(self.specs)}
        self._ids = np.array([spec.id for spec in self.specs], dtype=np.uint32)
        self._poses = np.array([s.start_pose() for s in self.specs],
                               dtype=float).reshape(n, 5)
        self._alive = np.zeros(n, dtype=bool)
        self._present = np.zeros(n, dtype=bool)
        self._token_gen = np.zeros(n, dtype=int)
        self._lost_gen = np.zeros(n, dtype=int)
        self._join_tries = np.zeros(n, dtype=int)
        self._agent_dropped = np.zeros(n, dtype=np.int64)
        self._await = np.full(n, -1, dtype=np.int64)      # state index awaited from each agent, -1 none
        self._remaining = 0
        self._faults = []
        self.run_id = secrets.randbits(63)
        self.prefix = P.run_prefix(self.key_prefix, self.run_id)
        self.keys = P.keys(self.prefix)
        try:
            self._open_bus()
            if self.spawn:
                self._spawn_agents()
            self._wait_for_agents()
            present = np.flatnonzero(self._present)
            answered = self._init(present, 0, t0, deadline=time.monotonic() + self.start_timeout,
                                  retry=0.5)
            missing = [int(self._ids[i]) for i in present if i not in answered]
            if missing:
                raise RunFault(f"agents {missing} did not initialise within {self.start_timeout:g} s")
            self._raise_faults()
            for i in answered:
                self._alive[i] = True
            self._update_stats()
            return self._poses.copy()
        except BaseException:
            self.close()
            raise

    def _open_bus(self):
        if self.connect:
            self.endpoints = self.connect
            config = bus.make_config("client", connect=self.connect, config_file=self.zenoh_config)
        else:
            self.endpoints = self.listen or [bus.free_endpoint()]
            config = bus.make_config("peer", listen=self.endpoints, config_file=self.zenoh_config)
        self.endpoint = self.endpoints[0]
        self._session = s = bus.open_session(config, f"zenoh master on {self.endpoint}")
        # zenoh runs Python callbacks in non-daemon helper threads; close before the interpreter
        # waits for them, also when a caller forgets to
        register = getattr(threading, "_register_atexit", None)
        if register is not None:
            register(self.close)
        lv = s.liveliness()
        self._entities += [
            lv.declare_subscriber(self.keys["agent"].format(id="*"), self._on_agent_token, history=True),
            s.declare_subscriber(self.keys["pose"].format(id="*"), self._on_pose),
        ]
        self._step_pub = s.declare_publisher(self.keys["step"], congestion_control=zenoh.CongestionControl.BLOCK,
                                             express=True)
        self._entities += [self._step_pub, lv.declare_token(self.keys["master"])]
        if self.run_dir is not None:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            self.bus_file = self.run_dir / "bus.json"
            self.bus_file.write_text(json.dumps({
                "endpoint": self.endpoint, "endpoints": self.endpoints, "key_prefix": self.prefix, "run_id": f"{self.run_id:016x}",
                "protocol": P.PROTOCOL_VERSION, "keys": self.keys, "agents": len(self.specs),
                "master_pid": os.getpid()}, indent=2) + "\n")

    def _spawn_agents(self):
        from hetcov.agents.host import spec_to_json
        log_dir = None
        if self.run_dir is not None:
            log_dir = self.run_dir / "logs"
            log_dir.mkdir(parents=True, exist_ok=True)
        built = {}
        for spec in self.specs:
            if spec.fmu is None:               # build/look up our FMU once here, not in every agent
                from hetcov.fmus.build import fmu_path
                if spec.kind not in built:
                    built[spec.kind] = fmu_path(spec.kind)
                spec = dataclasses.replace(spec, fmu=built[spec.kind])
            cmd = [sys.executable, "-m", "hetcov.agents.host", "--spec", spec_to_json(spec),
                   *[a for e in self.endpoints for a in ("--connect", e)], "--run", f"{self.run_id:016x}",
                   "--key-prefix", self.key_prefix, "--wait", str(self.start_timeout)]
            if self.zenoh_config:
                cmd += ["--zenoh-config", str(self.zenoh_config)]
            log = None
            if log_dir is not None:
                log = open(log_dir / f"agent{spec.id}.log", "wb")
                self._logs.append(log)
            # own session: a Ctrl-C in the terminal reaches only the master, which then ends the
            # agents with BYE instead of seeing them all vanish mid-step
            self._procs[spec.id] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL,
                                                    stdout=log or subprocess.DEVNULL, stderr=log,
                                                    start_new_session=True)

    def _wait_for_agents(self):
        deadline = time.monotonic() + self.start_timeout
        with self._cond:
            while not self._present.all():
                for agent_id, proc in self._procs.items():
                    if proc.poll() is not None and not self._present[self._index[agent_id]]:
                        raise RunFault(f"agent {agent_id} process exited with code {proc.returncode} "
                                       f"before joining{self._log_hint(agent_id)}")
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(min(left, 0.1) if self._procs else left)
        if self.spawn and not self._present.all():
            missing = [int(i) for i in self._ids[~self._present]]
            raise RunFault(f"agents {missing} did not appear on the bus within {self.start_timeout:g} s")
        if not self._present.any():
            raise RunFault(f"no agent joined within {self.start_timeout:g} s (start them with "
                           f"`hetcov agent --connect {self.endpoint}`)")

    def _log_hint(self, agent_id):
        if self.run_dir is None:
            return ""
        path = self.run_dir / "logs" / f"agent{agent_id}.log"
        try:
            lines = path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return f": {lines[-1]}" if lines else ""

    # ---- lock-step ---------------------------------------------------------------------------
    def step(self, k, t, h, setpoints, masses):
        self._k = k
        lost = []
        for i in np.flatnonzero(self._alive & ~self._present):     # token gone since the last step
            lost.append(int(self._ids[i]))
            self._lose(i, t)
        live = np.flatnonzero(self._alive)
        joiners = [i for i in np.flatnonzero(self._present & ~self._alive)
                   if self._token_gen[i] > self._lost_gen[i] and self._join_tries[i] < _JOIN_ATTEMPTS]
        setpoints = np.asarray(setpoints, dtype=float)
        masses = np.asarray(masses, dtype=float)
        with self._cond:
            self._expect(live, k + 1)
            self._expect(joiners, k + 1)
        self._step_pub.put(P.encode_step(self.run_id, k, t, h, self._ids[live], setpoints[live], masses[live]))
        for i in joiners:
            agent_id = int(self._ids[i])
            self._session.put(self.keys["init"].format(id=agent_id), P.encode_init(self.run_id, k + 1, agent_id, t + h))
        answered = self._collect(time.monotonic() + self.timeout)
        self._raise_faults()
        for i in live:
            if i not in answered:
                lost.append(int(self._ids[i]))
                self._lose(i, t + h)
        for i in joiners:
            if i in answered:
                self._alive[i] = True
                self.stats["agents_joined"].append({"id": int(self._ids[i]), "time": t + h})
            else:
                self._join_tries[i] += 1
        self._update_stats()
        if lost and not self._alive.any():
            raise RunFault(f"every agent lost by t={t + h:.6g}")
        if lost and self.on_agent_loss == "stop":
            raise RunFault(f"agent{'s' if len(lost) > 1 else ''} {', '.join(map(str, lost))} lost at "
                           f"t={t + h:.6g} (transport.on_agent_loss: stop)")
        return StepResult(self._poses.copy(), self._alive.copy(), lost)

    def _init(self, indices, k, t, deadline, retry=None):
        """Send INIT to the given agents and collect their poses for state index k."""
        indices = list(indices)
        with self._cond:
            self._expect(indices, k)
        answered = set()
        while True:
            with self._cond:
                waiting = [i for i in indices if self._await[i] == k]
            for i in waiting:
                agent_id = int(self._ids[i])
                self._session.put(self.keys["init"].format(id=agent_id), P.encode_init(self.run_id, k, agent_id, t))
            if not waiting:
                break                          # every agent answered or vanished
            now = time.monotonic()
            answered |= self._collect(min(deadline, now + retry) if retry else deadline, clear=False)
            if time.monotonic() >= deadline or self._faults:
                break
        with self._cond:
            for i in indices:
                if self._await[i] == k:
                    self._await[i] = -1
                    self._remaining -= 1
        return answered

    def _expect(self, indices, k):
        for i in indices:
            if self._await[i] < 0:
                self._remaining += 1
            self._await[i] = k

    def _collect(self, deadline, clear=True):
        """Wait until every awaited agent answered, died or the deadline passed."""
        with self._cond:
            while self._remaining > 0 and not self._faults:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            answered = {i for i in range(len(self.specs)) if self._await[i] == -2}
            for i in answered:
                self._await[i] = -1
            if clear:
                self._await[self._await >= 0] = -1
                self._remaining = 0
            return answered

    def _lose(self, i, t):
        self._alive[i] = False
        self._lost_gen[i] = self._token_gen[i]
        agent_id = int(self._ids[i])
        self.stats["agents_lost"].append({"id": agent_id, "time": t})
        proc = self._procs.get(agent_id)
        if proc is not None and proc.poll() is None:
            proc.kill()

    def _raise_faults(self):
        if self._faults:
            agent_id, text = self._faults[0]
            spec = self.specs[self._index[agent_id]]
            raise RunFault(f"agent {agent_id} ({spec.kind}) {text}")

    # ---- callbacks (zenoh threads) -----------------------------------------------------------
    def _on_agent_token(self, sample):
        try:
            i = self._index[int(str(sample.key_expr).rsplit("/", 1)[1])]
        except (ValueError, KeyError):
            with self._cond:
                self._dropped += 1
            return
        with self._cond:
            if sample.kind == zenoh.SampleKind.PUT:
                self._present[i] = True
                self._token_gen[i] += 1
            else:
                self._present[i] = False
                if self._await[i] >= 0:
                    self._await[i] = -1
                    self._remaining -= 1
            self._cond.notify_all()

    def _on_pose(self, sample):
        try:
            msg = P.decode(sample.payload.to_bytes(), self.run_id)
            i = self._index[msg.id]
            if msg.type not in (P.POSE, P.FAULT) or str(sample.key_expr) != self.keys["pose"].format(id=msg.id):
                raise P.ProtocolError("wrong key")
        except (P.ProtocolError, KeyError):
            with self._cond:
                self._dropped += 1
            return
        with self._cond:
            if self._await[i] != msg.k:
                self._dropped += 1                      # stale, duplicate or unasked
                return
            if msg.type == P.FAULT:
                self._faults.append((msg.id, msg.text))
            else:
                self._poses[i] = msg.pose
                self._agent_dropped[i] = msg.dropped
            self._await[i] = -2
            self._remaining -= 1
            if self._remaining == 0 or self._faults:
                self._cond.notify_all()

    def _update_stats(self):
        self.stats["dropped_messages"] = int(self._dropped + self._agent_dropped.sum())

    # ---- close -------------------------------------------------------------------------------
    def close(self):
        if self._session is not None:
            try:
                self._step_pub.put(P.encode_bye(self.run_id, self._k))
            except Exception:
                pass
            for entity in reversed(self._entities):
                try:
                    entity.undeclare()
                except Exception:
                    pass
            self._entities = []
        deadline = time.monotonic() + 2.0
        for proc in self._procs.values():
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.terminate()
        for proc in self._procs.values():
            try:
                proc.wait(1.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self._procs = {}
        if self._session is not None:
            try:
                self._session.close()
            except Exception:
                pass
            self._session = None
        for log in self._logs:
            log.close()
        self._logs = []
        if self.bus_file is not None:
            self.bus_file.unlink(missing_ok=True)
            self.bus_file = None


def _endpoints(cfg, key):
    value = cfg.get(key)
    if value is None or value == []:
        return []
    values = [value] if isinstance(value, str) else value
    if not isinstance(values, (list, tuple)) or not all(isinstance(v, str) and "/" in v for v in values):
        raise HetcovError(f"transport.{key}: expected a zenoh endpoint like tcp/10.0.0.5:7447 or a list of them, "
                          f"got {value!r}")
    return list(values)


def _positive(cfg, key, default):
    value = cfg.get(key)
    if value is None:
        return default
    try:
        value = float(value)
    except (TypeError, ValueError):
        value = -1.0
    if value <= 0:
        raise HetcovError(f"transport.{key}: expected a positive number of seconds, got {cfg.get(key)!r}")
    return value
