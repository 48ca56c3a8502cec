"""Every agent its own process on the zenoh bus, stepped in lock-step (wire format: agents/protocol.py).

Scenario `transport` keys (all optional):
    connect        router endpoint (multi-machine); default: listen on loopback, no router
    listen         endpoint the master listens on without a router; default tcp/127.0.0.1:<free port>
    spawn          start one agent process per agent (default true); false: wait for agents started
                   with `hetcov agent` (they may also join later)
    on_agent_loss  continue (default: the lost agent is marked dead) | stop (RunFault)
    timeout        seconds an agent may take to answer one step (default 0.8: a silent agent is
                   lost within a second, a busy machine does not lose agents by accident)
    start_timeout  seconds to wait for the agents at start (default 60 when spawning, else no limit)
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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zenoh

from hetcov.agents import bus, protocol as P
from hetcov.agents.host import spec_to_json
from hetcov.contracts import BUS_FILE, LOGS_DIR, AgentSpec
from hetcov.errors import RunFault
from hetcov.fmus.build import fmu_path
from hetcov.results.manifest import record

from .base import StepResult, Transport

_JOIN_ATTEMPTS = 3


@dataclass
class _Agent:
    """What the master knows of one agent. Changed under the transport's condition lock."""
    spec: AgentSpec
    index: int                        # row in the pose array
    alive: bool = False               # in the run: stepped, expected to answer every step
    present: bool = False             # its liveliness token is on the bus
    token_gen: int = 0                # how often its token appeared
    lost_gen: int = 0                 # token_gen when it was lost: a rejoin needs a newer token
    join_tries: int = 0
    dropped: int = 0                  # messages the agent reports having discarded
    awaiting: int | None = None       # the state index the master waits for from it
    answered: bool = False            # that state arrived (until collected)

    @property
    def id(self):
        return self.spec.id


class ZenohTransport(Transport):
    def __init__(self, config, run_dir=None):
        """`config`: the scenario's checked `transport` section (hetcov.scenario.schema.Transport)."""
        self.config = config
        self.run_dir = None if run_dir is None else Path(run_dir)
        self.connect = list(config.connect)
        self.listen = list(config.listen)
        self.spawn = config.spawn
        self.on_agent_loss = config.on_agent_loss
        self.timeout = float(config.timeout)
        self.start_timeout = config.start_wait
        self.zenoh_config = config.config
        self.key_prefix = config.key_prefix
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
        self._agents = [_Agent(spec, i) for i, spec in enumerate(self.specs)]
        self._by_id = {a.id: a for a in self._agents}
        self._ids = np.array([spec.id for spec in self.specs], dtype=np.uint32)
        self._poses = np.array([s.start_pose() for s in self.specs], dtype=float).reshape(-1, 5)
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
            present = [a for a in self._agents if a.present]
            answered = self._init(present, 0, t0, deadline=time.monotonic() + self.start_timeout,
                                  retry=0.5)
            missing = [a.id for a in present if a not in answered]
            if missing:
                raise RunFault(f"agents {missing} did not initialise within {self.start_timeout:g} s")
            self._raise_faults()
            for a in answered:
                a.alive = True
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
        lv = s.liveliness()
        self._entities += [
            lv.declare_subscriber(self.keys["agent"].format(id="*"), bus.callback(self._on_agent_token),
                                  history=True),
            s.declare_subscriber(self.keys["pose"].format(id="*"), bus.callback(self._on_pose)),
        ]
        self._step_pub = s.declare_publisher(self.keys["step"], congestion_control=zenoh.CongestionControl.BLOCK,
                                             express=True)
        self._entities += [self._step_pub, lv.declare_token(self.keys["master"])]
        if self.run_dir is not None:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            self.bus_file = self.run_dir / BUS_FILE
            record(self.run_dir, self.bus_file)
            self.bus_file.write_text(json.dumps({
                "endpoint": self.endpoint, "endpoints": self.endpoints, "key_prefix": self.prefix,
                "run_id": f"{self.run_id:016x}", "protocol": P.PROTOCOL_VERSION, "keys": self.keys,
                "agents": len(self.specs), "master_pid": os.getpid()}, indent=2) + "\n")

    def _spawn_agents(self):
        log_dir = None
        if self.run_dir is not None:
            log_dir = self.run_dir / LOGS_DIR
            log_dir.mkdir(parents=True, exist_ok=True)
        built = {}
        for spec in self.specs:
            if spec.fmu is None:               # build/look up our FMU once here, not in every agent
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
                record(self.run_dir, log_dir / f"agent{spec.id}.log")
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
            while not all(a.present for a in self._agents):
                for agent_id, proc in self._procs.items():
                    if proc.poll() is not None and not self._by_id[agent_id].present:
                        raise RunFault(f"agent {agent_id} process exited with code {proc.returncode} "
                                       f"before joining{self._log_hint(agent_id)}")
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(min(left, 0.1) if self._procs else min(left, 1.0))
        missing = [a.id for a in self._agents if not a.present]
        if self.spawn and missing:
            raise RunFault(f"agents {missing} did not appear on the bus within {self.start_timeout:g} s")
        if len(missing) == len(self._agents):
            raise RunFault(f"no agent joined within {self.start_timeout:g} s (start them with "
                           f"`hetcov agent --connect {self.endpoint}`)")

    def _log_hint(self, agent_id):
        if self.run_dir is None:
            return ""
        path = self.run_dir / LOGS_DIR / f"agent{agent_id}.log"
        try:
            lines = path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return f": {lines[-1]}" if lines else ""

    # ---- lock-step ---------------------------------------------------------------------------
    def step(self, k, t, h, setpoints, masses):
        self._k = k
        lost = []
        with self._cond:
            gone = [a for a in self._agents if a.alive and not a.present]     # token gone since the last step
        for a in gone:
            lost.append(a.id)
            self._lose(a, t)
        live = [a for a in self._agents if a.alive]
        joiners = [a for a in self._agents if a.present and not a.alive
                   and a.token_gen > a.lost_gen and a.join_tries < _JOIN_ATTEMPTS]
        setpoints = np.asarray(setpoints, dtype=float)
        masses = np.asarray(masses, dtype=float)
        rows = [a.index for a in live]
        with self._cond:
            self._expect(live, k + 1)
            self._expect(joiners, k + 1)
        self._step_pub.put(P.encode_step(self.run_id, k, t, h, self._ids[rows], setpoints[rows], masses[rows]))
        for a in joiners:
            self._session.put(self.keys["init"].format(id=a.id), P.encode_init(self.run_id, k + 1, a.id, t + h))
        answered = self._collect(time.monotonic() + self.timeout)
        self._raise_faults()
        for a in live:
            if a not in answered:
                lost.append(a.id)
                self._lose(a, t + h)
        for a in joiners:
            if a in answered:
                a.alive = True
                self.stats["agents_joined"].append({"id": a.id, "time": t + h})
            else:
                a.join_tries += 1
        self._update_stats()
        if lost and not any(a.alive for a in self._agents):
            raise RunFault(f"every agent lost by t={t + h:.6g}")
        if lost and self.on_agent_loss == "stop":
            raise RunFault(f"agent{'s' if len(lost) > 1 else ''} {', '.join(map(str, lost))} lost at "
                           f"t={t + h:.6g} (transport.on_agent_loss: stop)")
        return StepResult(self._poses.copy(), np.array([a.alive for a in self._agents]), lost)

    def _init(self, agents, k, t, deadline, retry=None):
        """Send INIT to the given agents and collect their poses for state index k."""
        agents = list(agents)
        with self._cond:
            self._expect(agents, k)
        answered = []
        while True:
            with self._cond:
                waiting = [a for a in agents if a.awaiting == k and not a.answered]
            for a in waiting:
                self._session.put(self.keys["init"].format(id=a.id), P.encode_init(self.run_id, k, a.id, t))
            if not waiting:
                break                          # every agent answered or vanished
            now = time.monotonic()
            answered += self._collect(min(deadline, now + retry) if retry else deadline, clear=False)
            if time.monotonic() >= deadline or self._faults:
                break
        with self._cond:
            for a in agents:
                if a.awaiting == k:
                    self._forget(a)
        return answered

    def _expect(self, agents, k):
        for a in agents:
            if a.awaiting is None or a.answered:
                self._remaining += 1
            a.awaiting, a.answered = k, False

    def _forget(self, a):
        """Stop waiting for an agent that has not answered."""
        if a.awaiting is not None and not a.answered:
            self._remaining -= 1
        a.awaiting, a.answered = None, False

    def _collect(self, deadline, clear=True):
        """Wait until every awaited agent answered, died or the deadline passed; returns those that
        answered (and stops waiting for them)."""
        with self._cond:
            while self._remaining > 0 and not self._faults:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            answered = [a for a in self._agents if a.answered]
            for a in answered:
                a.awaiting, a.answered = None, False
            if clear:
                for a in self._agents:
                    a.awaiting = None
                self._remaining = 0
            return answered

    def _lose(self, a, t):
        a.alive = False
        a.lost_gen = a.token_gen
        self.stats["agents_lost"].append({"id": a.id, "time": t})
        proc = self._procs.get(a.id)
        if proc is not None and proc.poll() is None:
            proc.kill()

    def _raise_faults(self):
        if self._faults:
            agent_id, text = self._faults[0]
            raise RunFault(f"agent {agent_id} ({self._by_id[agent_id].spec.kind}) {text}")

    # ---- callbacks (zenoh threads) -----------------------------------------------------------
    def _on_agent_token(self, sample):
        try:
            a = self._by_id[int(str(sample.key_expr).rsplit("/", 1)[1])]
        except (ValueError, KeyError):
            with self._cond:
                self._dropped += 1
            return
        with self._cond:
            if sample.kind == zenoh.SampleKind.PUT:
                a.present = True
                a.token_gen += 1
            else:
                a.present = False
                self._forget(a)
            self._cond.notify_all()

    def _on_pose(self, sample):
        try:
            msg = P.decode(sample.payload.to_bytes(), self.run_id)
            a = self._by_id[msg.id]
            if msg.type not in (P.POSE, P.FAULT) or str(sample.key_expr) != self.keys["pose"].format(id=msg.id):
                raise P.ProtocolError("wrong key")
        except (P.ProtocolError, KeyError):
            with self._cond:
                self._dropped += 1
            return
        with self._cond:
            if a.awaiting != msg.k or a.answered:
                self._dropped += 1                      # stale, duplicate or unasked
                return
            if msg.type == P.FAULT:
                self._faults.append((msg.id, msg.text))
            else:
                self._poses[a.index] = msg.pose
                a.dropped = msg.dropped
            a.answered = True
            self._remaining -= 1
            if self._remaining == 0 or self._faults:
                self._cond.notify_all()

    def _update_stats(self):
        self.stats["dropped_messages"] = int(self._dropped + sum(a.dropped for a in self._agents))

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

