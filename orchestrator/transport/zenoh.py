"""Every agent its own process on the zenoh bus, stepped in lock-step (wire format and the quality
of service of each message type: agents/protocol.py).

Scenario `transport` keys (all optional; hetcov.scenario.schema.Transport):
    connect        router endpoint (multi-machine); default: listen on loopback, no router
    listen         endpoint the master listens on without a router; default tcp/127.0.0.1:<free port>
    spawn          start the agent processes (default true); false: wait for agents started with
                   `hetcov agent` (they may also join later)
    processes      per-agent (default: one process per agent) | per-core | a number: processes that
                   host several agents each (agents/host_process.py) and answer a STEP with one
                   POSES for all of them; every agent is still lost and rejoins by itself
    spawn_method   fork (default: one launcher process imports the agent's modules once and forks
                   every agent process, agents/launcher.py) | exec (a new interpreter each)
    on_agent_loss  continue (default: the lost agent is marked dead) | stop (RunFault)
    timeout        seconds an agent may take to answer one step (default 0.8)
    start_timeout  seconds to wait for the agents at start (default 60 when spawning, else no limit)
    config         zenoh configuration file (JSON5) passed through: user/password, TLS, ...
    key_prefix     default "hetcov"
    auth           sign and check every message with the run key (default true)
    key_file       the run key (hetcov key FILE); default: a new key for every run

Lock-step: step k publishes one STEP with every live agent's inputs, then waits for each live agent's
POSE of state k + 1; an agent that has not answered after timeout / 4 gets the STEP again on its
own key (a zenoh queue may drop a message under load; the agent answers a repeat with the same
pose), and so do the agents that had answered (is a link down behind them too?), until heard. The
answers come through a channel drained by one thread (agents.bus.drained_subscriber). An agent whose
liveliness token disappears (process died, link closed) is lost at once; one that stays silent for
`timeout` seconds while asked is lost then (its process, if ours, is killed) - unless no agent at all
is heard: then the bus is stalled, not the agents, and the master waits on for up to 10 s. A lost
agent keeps its last pose with alive=False. An agent that is not in the run (yet; or again: its token
is newer than its loss, or it said HELLO) joins at the end of the next step: INIT at t + h carries the
run's identity of the agent, which initialises its FMU there from its scenario start and answers READY
with the digest of what it runs; one whose identity differs answers REFUSE (stats["agents_refused"])
and does not join. A failed join attempt is retried after 1 s, then after twice as long each time.

Decentralised runs (a `plan`, agents.outer.Plan): every spawned agent gets the team's plan on its
stdin pipe and takes its own outer step (docs/decentralised.md); STEP lists the agents to step with
NaN inputs, and an agent's answer of an outer state counts only with its REPORT before it (else the
master asks again); `reports()` hands the reports to the master's controller.

While the run is up, RUN_DIR/bus.json holds the endpoints, key prefix, run id and (with auth) the
path of the run's key file, RUN_DIR/run.key (0600) unless `key_file` names one; spawned agents get
the key on their stdin pipe and write their stderr to RUN_DIR/logs/agent<id>.log (a process of
several agents: RUN_DIR/logs/agents<first>-<last>.log). A lost agent's process is killed when it
hosts no agent in the run any more.
"""

import base64
import json
import os
import pickle
import secrets
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import zenoh

from hetcov.agents import bus, identity, keys as K, launcher as L, protocol as P
from hetcov.agents.host import spec_to_json
from hetcov.control.reported import Report
from hetcov.contracts import BUS_FILE, KEY_FILE, LOGS_DIR, AgentSpec
from hetcov.errors import RunFault
from hetcov.fmus.build import fmu_path
from hetcov.results.manifest import record

from .base import StepResult, Transport

_RESENDS_PER_TIMEOUT = 4    # a STEP or INIT is repeated every timeout / 4 until answered
_DIRECT_REPEATS = 16        # a repeat to more agents than this is one STEP on the shared key
_STALL_LIMIT = 10.0         # seconds to wait on while no agent at all is heard (zenoh's lease)
_ANSWERS = (P.POSE, P.READY, P.FAULT, P.REFUSE, P.HELLO, P.REPORT)    # what agents send the master
_JOIN_BACKOFF = (1.0, 30.0) # after a failed join attempt wait 1 s, then twice as long, up to 30 s
# An agent does no linear algebra: one BLAS thread spares each process starting numpy's thread pool
# (15 agent processes starting at once on 2 cores: 2.7 s of imports instead of 1.9 s). An agent
# process has one link (to the master or a router): one zenoh runtime thread for all of zenoh's
# runtimes instead of six threads (measured on a bare echo of 15 clients on 2 cores: a third less
# CPU per round in each client). A user's own settings stand.
_AGENT_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "ZENOH_RUNTIME": "(app: (worker_threads: 1), rx: (handover: app), tx: (handover: app), "
                               "acc: (handover: app), net: (handover: app))"}


@dataclass(eq=False)
class _Agent:
    """What the master knows of one agent. Changed under the transport's condition lock. (Equal
    only to itself: the master tests membership in sets of agents.)"""
    spec: AgentSpec
    index: int                        # row in the pose array
    identity: bytes = b""             # the run's identity of the agent (JSON), sent in INIT
    digest: bytes = b""               # its sha256, expected in READY
    alive: bool = False               # in the run: stepped, expected to answer every step
    present: bool = False             # its liveliness token is on the bus
    token_gen: int = 0                # how often its token appeared
    lost_gen: int = 0                 # token_gen when it was lost: joining needs a newer one, or HELLO
    refused_gen: int = -1             # token_gen when it refused: joining needs a newer one
    wants_join: bool = False          # it said HELLO since it was lost
    join_fails: int = 0               # failed join attempts in a row
    next_join: float = 0.0            # no join attempt before this (monotonic time)
    heard: float = 0.0                # when the last authentic message of it arrived (monotonic time)
    dropped: tuple = (0, 0, 0, 0)     # what the agent reports having discarded, by AGENT_DROP_TYPES
    awaiting: int | None = None       # the state index the master waits for from it
    expect: int = P.POSE              # POSE, or READY after INIT
    answered: bool = False            # that state arrived (until collected)
    refused: str = ""                 # the agent's REFUSE text for the awaited INIT
    when: float = 0.0                 # simulation time of the awaited state
    init_k: int | None = None         # the state index of the last INIT it was sent
    last: tuple = (None, None)        # (type, k) of its last accepted answer: repeats are duplicates

    @property
    def id(self):
        return self.spec.id


def write_bus_file(path, info):
    """Write bus.json whole or not at all: agents started by hand and `hetcov attach` may read it at any
    moment, also while the master rewrites it."""
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(info, indent=2) + "\n")
    os.replace(partial, path)


class ZenohTransport(Transport):
    def __init__(self, config, run_dir=None, plan=None):
        """`config`: the scenario's checked `transport` section (hetcov.scenario.schema.Transport);
        `plan`: a decentralised team's agents.outer.Plan (every agent takes its own outer step)."""
        self.config = config
        self.plan = plan
        self._reports = {}                # decentralised: row -> the agent's last control.reported.Report
        self.run_dir = None if run_dir is None else Path(run_dir)
        self.connect = list(config.connect)
        self.listen = list(config.listen)
        self.spawn = config.spawn
        self.on_agent_loss = config.on_agent_loss
        self.timeout = float(config.timeout)
        self.start_timeout = config.start_wait
        self.zenoh_config = config.config
        self.key_prefix = config.key_prefix
        self.stats = {"dropped_messages": 0, "dropped_by_type": {}, "dropped_by_reason": {},
                      "resent": 0, "duplicates": 0, "stalls": 0, "agents_lost": [], "agents_joined": [],
                      "agents_refused": [], "auth": bool(config.auth)}
        self._session = None
        self._procs = {}                  # agent id -> its process (shared by the agents of a host)
        self._launcher = None             # spawn_method fork: agents/launcher.py's Launcher
        self._log_of = {}                 # agent id -> its process's log file
        self._logs = []
        self._entities = []
        self._to = {}
        self._cond = threading.Condition()
        self._agents = []
        self._drops = {}                  # (type name, reason) -> count, of messages to the master
        self._k = 0
        self.bus_file = None
        self.key_path = None
        self._own_key_file = False
        self.codec = None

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
            self._identities()
            key = self._run_key()
            self.codec = P.Codec(self.run_id, P.MASTER, key)
            self._open_bus()
            if self.spawn:
                self._spawn_agents(key)
            self._wait_for_agents()
            present = [a for a in self._agents if a.present]
            answered = set(self._init(present, 0, t0, deadline=time.monotonic() + self.start_timeout))
            self._raise_faults()
            refused = [a for a in present if a.refused]
            missing = [a.id for a in present if a not in answered and not a.refused]
            if missing:
                raise RunFault(f"agents {missing} did not initialise within {self.start_timeout:g} s")
            if refused and len(refused) == len(present):
                raise RunFault(f"every agent refused to join: {refused[0].refused}")
            for a in answered:
                if not a.refused:
                    a.alive = True
            self._update_stats()
            return self._poses.copy()
        except BaseException:
            self.close()
            raise

    def _identities(self):
        for a in self._agents:
            try:
                ident = identity.identity(a.spec)
            except OSError as exc:
                raise RunFault(f"agent {a.id}: cannot read its FMU {a.spec.fmu}: {exc.strerror}") from None
            a.identity, a.digest = identity.encode(ident), identity.digest(ident)

    def _run_key(self):
        if not self.config.auth:
            return None
        if self.config.key_file:
            self.key_path = Path(self.config.key_file)
            return K.read_key_file(self.key_path)
        key = K.new_key()
        if self.run_dir is not None:             # for agents started by hand on this machine
            self.run_dir.mkdir(parents=True, exist_ok=True)
            self.key_path = self.run_dir / KEY_FILE
            if self.key_path.exists():                 # the key of an earlier run killed outright
                K.read_key_file(self.key_path)         # (anything else there is not ours to replace)
                self.key_path.unlink()
            K.write_key_file(self.key_path, key)
            self._own_key_file = True
        return key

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
            bus.drained_subscriber(s, self.keys["pose"].format(id="*"), self._on_answer, "answers"),
            bus.drained_subscriber(s, self.keys["poses"].format(sender="*"), self._on_poses, "host answers"),
        ]
        self._step_pub = bus.publisher(s, self.keys["step"], P.STEP)
        self._bye_pub = bus.publisher(s, self.keys["step"], P.BYE)
        self._to = {a.id: bus.publisher(s, self.keys["to"].format(id=a.id), P.INIT) for a in self._agents}
        self._entities += [self._step_pub, self._bye_pub, *self._to.values(), lv.declare_token(self.keys["master"])]
        if self.run_dir is not None:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            self.bus_file = self.run_dir / BUS_FILE
            record(self.run_dir, self.bus_file)
            write_bus_file(self.bus_file, {
                "endpoint": self.endpoint, "endpoints": self.endpoints, "key_prefix": self.prefix,
                "run_id": f"{self.run_id:016x}", "protocol": P.PROTOCOL_VERSION, "keys": self.keys,
                "auth": self.codec.signed,
                "key_file": None if self.key_path is None else str(self.key_path.resolve()),
                "agents": len(self.specs), "master_pid": os.getpid()})

    def _spawn_agents(self, key):
        log_dir = None
        if self.run_dir is not None:
            log_dir = self.run_dir / LOGS_DIR
            log_dir.mkdir(parents=True, exist_ok=True)
        fmus = [fmu_path(kind) for kind in sorted({spec.kind for spec in self.specs if spec.fmu is None})]
        # (our FMUs are built once here, not in every agent)
        if self.config.spawn_method == "fork" and L.available():
            fmus += sorted({str(spec.fmu) for spec in self.specs if spec.fmu is not None})
            log = self._open_log(log_dir, "launcher.log")
            self._launcher = L.Launcher(sys.executable, {**_AGENT_ENV, **os.environ}, log, fmus,
                                        decentralised=self.plan is not None)
        common = [*[a for e in self.endpoints for a in ("--connect", e)], "--run", f"{self.run_id:016x}",
                  "--key-prefix", self.key_prefix, "--wait", str(self.start_timeout), "--spawned"]
        if self.zenoh_config:
            common += ["--zenoh-config", str(self.zenoh_config)]
        count = self.config.process_count(len(self.specs), os.cpu_count() or 1)
        plan_line = "\n" if self.plan is None else base64.b64encode(pickle.dumps(self.plan)).decode() + "\n"
        started = []
        if count is None:
            for spec in self.specs:
                started.append(self._spawn([spec], "hetcov.agents.host", ["--spec", spec_to_json(spec), *common],
                                           f"agent{spec.id}.log", log_dir))
        else:
            for group in np.array_split(np.arange(len(self.specs)), count):
                specs = [self.specs[i] for i in group]
                started.append(self._spawn(specs, "hetcov.agents.host_process", common,
                                           f"agents{specs[0].id}-{specs[-1].id}.log", log_dir,
                                           json.dumps([spec.to_dict() for spec in specs])))
        # written once every process is starting: a host's line of specs may fill the pipe until it reads
        for proc, specs_line in started:
            # an agent process reads its run key, then a decentralised team's plan; a host its agents
            lines = (key or b"").hex() + "\n" + (plan_line if specs_line is None else specs_line + "\n")
            try:
                proc.stdin.write(lines.encode())
                proc.stdin.flush()
            except OSError:
                pass                           # it died at once: reported while waiting for it

    def _open_log(self, log_dir, log_name):
        if log_dir is None:
            return None
        record(self.run_dir, log_dir / log_name)
        log = open(log_dir / log_name, "wb")
        self._logs.append(log)
        return log

    def _spawn(self, specs, module, args, log_name, log_dir, specs_line=None):
        log = self._open_log(log_dir, log_name)
        if log is not None:
            self._log_of.update({spec.id: log_dir / log_name for spec in specs})
        # own session: a Ctrl-C in the terminal reaches only the master, which then ends the
        # agents with BYE instead of seeing them all vanish mid-step. The key (and a host's
        # specs) go down the stdin pipe, which stays open: the process ends when it closes.
        if self._launcher is not None:
            try:
                proc = self._launcher.spawn(module, args, log, timeout=self.start_timeout)
            except L.LauncherGone as exc:
                raise RunFault(f"agent {specs[0].id}: {exc}{self._log_hint(None, 'launcher.log')}") from None
        else:
            proc = subprocess.Popen([sys.executable, "-m", module, *args], stdin=subprocess.PIPE,
                                    stdout=log or subprocess.DEVNULL, stderr=log, start_new_session=True,
                                    env={**_AGENT_ENV, **os.environ})
        self._procs.update({spec.id: proc for spec in specs})
        return proc, specs_line

    def _wait_for_agents(self):
        deadline = time.monotonic() + self.start_timeout
        with self._cond:
            while not all(a.present for a in self._agents):
                for proc in {id(p): p for p in self._procs.values()}.values():
                    if proc.poll() is None:
                        continue
                    agent_id = next((i for i, p in self._procs.items() if p is proc
                                     and not self._by_id[i].present), None)
                    if agent_id is not None:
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

    def _log_hint(self, agent_id, name=None):
        path = self._log_of.get(agent_id) if name is None else self.run_dir and self.run_dir / LOGS_DIR / name
        if path is None:
            return ""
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
            self._lose(a, t, "left the bus")
        now = time.monotonic()
        live = [a for a in self._agents if a.alive]
        with self._cond:
            joiners = [a for a in self._agents if self._may_join(a, now)]
            self._expect(live, k + 1, P.POSE, t + h)
            self._expect(joiners, k + 1, P.READY, t + h)
        setpoints = np.asarray(setpoints, dtype=float)
        masses = np.asarray(masses, dtype=float)
        if self.plan is not None:                 # the agents steer by their own outer steps
            setpoints, masses = np.full_like(setpoints, np.nan), np.full_like(masses, np.nan)
        rows = [a.index for a in live]
        raw = P.step_entries(self._ids[rows], setpoints[rows], masses[rows])
        self._step_pub.put(self.codec.step_entries(k, t, h, raw, len(rows)))
        for a in joiners:
            self._to[a.id].put(self.codec.init(k + 1, a.id, t + h, a.identity))

        def resend(a):
            if a.expect == P.READY:
                return self.codec.init(k + 1, a.id, t + h, a.identity)
            return self.codec.step_entries(k, t, h, raw, len(rows))

        answered, probed_at = self._gather(live + joiners, time.monotonic() + self.timeout, resend,
                                           probe=live, broadcast=lambda: self._step_pub.put(
                                               self.codec.step_entries(k, t, h, raw, len(rows))))
        answered = set(answered)
        self._raise_faults()
        for a in live:
            if a not in answered:
                lost.append(a.id)
                self._lose(a, t + h, f"silent for {self.timeout:g} s" if a.present else "left the bus")
            elif probed_at is not None and a.heard < probed_at:
                lost.append(a.id)                     # answered, then silent when asked again
                self._lose(a, t + h, f"silent for {self.timeout:g} s after its answer")
        with self._cond:
            for a in joiners:
                if a in answered and not a.refused:
                    a.alive, a.wants_join, a.join_fails = True, False, 0
                    self.stats["agents_joined"].append({"id": a.id, "time": t + h, "wall": time.time()})
                elif not a.refused:
                    a.join_fails += 1
                    a.next_join = time.monotonic() + min(_JOIN_BACKOFF[0] * 2 ** (a.join_fails - 1),
                                                          _JOIN_BACKOFF[1])
        self._update_stats()
        if lost and not any(a.alive for a in self._agents):
            raise RunFault(f"every agent lost by t={t + h:.6g}")
        if lost and self.on_agent_loss == "stop":
            raise RunFault(f"agent{'s' if len(lost) > 1 else ''} {', '.join(map(str, lost))} lost at "
                           f"t={t + h:.6g} (transport.on_agent_loss: stop)")
        return StepResult(self._poses.copy(), np.array([a.alive for a in self._agents]), lost)

    def reports(self):
        """Decentralised runs: {row: Report}, every agent's last outer step as it reported it."""
        with self._cond:
            return dict(self._reports)

    def alive(self):
        """(n,) bool: the agents in the run now."""
        return np.array([a.alive for a in self._agents], dtype=bool)

    def _may_join(self, a, now):
        if a.alive or not a.present or a.refused_gen == a.token_gen:
            return False
        return (a.token_gen > a.lost_gen or a.wants_join) and now >= a.next_join

    def _init(self, agents, k, t, deadline):
        """Send INIT to the given agents and collect their READY for state index k."""
        agents = list(agents)
        with self._cond:
            self._expect(agents, k, P.READY, t)
        for a in agents:
            self._to[a.id].put(self.codec.init(k, a.id, t, a.identity))
        answered, _ = self._gather(agents, deadline, lambda a: self.codec.init(k, a.id, t, a.identity),
                                   retry=0.5)
        return answered

    def _gather(self, agents, deadline, resend, retry=None, probe=None, broadcast=None):
        """Wait until every agent answered (or refused, or vanished) or the deadline passed, asking the
        silent ones again every `retry` seconds; returns those that answered and a time `probed`.

        With `probe` (the step's live agents): at the first repeat the agents of `probe` that had
        answered are asked again too (is a link down behind them as well?), and at every repeat after
        it until they are heard again. If the step then fails
        (someone stays silent), the wait lasts until every probed agent had `timeout` seconds to
        answer again, and `probed` is the time of the probe: a probed agent not heard since is silent
        too. If nobody at all is heard after the probe, the bus is stalled, not the agents, and the
        wait goes on (up to _STALL_LIMIT). When the step succeeds, `probed` is None. With `broadcast`
        (repeats the step's STEP on the shared key), a repeat to more than _DIRECT_REPEATS agents
        awaiting a POSE is that one STEP instead of one STEP each on their own keys (a host of many
        agents answers it with one POSES)."""
        retry = retry or self.timeout / _RESENDS_PER_TIMEOUT
        answered, probed, probed_at, failed, limit = [], [], None, False, time.monotonic() + _STALL_LIMIT
        while True:
            answered += self._collect(min(deadline, time.monotonic() + retry))
            if self._faults:
                break
            now = time.monotonic()
            with self._cond:
                waiting = [a for a in agents if a.awaiting is not None and not a.answered]
            if not waiting:
                break
            if now >= deadline:
                if probed_at is not None and now < probed_at + self.timeout:
                    deadline = probed_at + self.timeout    # the probed agents get a full timeout too
                elif probed_at is not None and now < limit and \
                        not any(a.heard >= probed_at for a in self._agents):
                    deadline = now + self.timeout          # nobody answers anything: wait on
                    self.stats["stalls"] += 1
                else:
                    failed = True
                    break
            targets = list(waiting)
            if probe is not None and probed_at is None:
                probed_at = now
                done = set(answered)
                probed = [a for a in probe if a in done]
            if probed_at is not None:                  # asked again until heard: a repeat can be lost too
                targets += [a for a in probed if a.heard < probed_at]
            if broadcast is not None and sum(a.expect == P.POSE for a in targets) > _DIRECT_REPEATS:
                broadcast()                        # one STEP for all instead of one per agent
                self.stats["resent"] += 1
                targets = [a for a in targets if a.expect != P.POSE]
            for a in targets:
                self._to[a.id].put(resend(a))
                self.stats["resent"] += 1
        with self._cond:
            for a in agents:
                self._forget(a)
        return answered, (probed_at if failed else None)

    def _expect(self, agents, k, kind, t):
        for a in agents:
            if a.awaiting is None or a.answered:
                self._remaining += 1
            a.awaiting, a.answered, a.expect, a.when = k, False, kind, t
            if kind == P.READY:
                a.init_k, a.refused = k, ""

    def _forget(self, a):
        """Stop waiting for an agent."""
        if a.awaiting is not None and not a.answered:
            self._remaining -= 1
        a.awaiting, a.answered = None, False

    def _collect(self, deadline):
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
            return answered

    def _lose(self, a, t, why):
        a.alive = False
        a.lost_gen = a.token_gen
        self.stats["agents_lost"].append({"id": a.id, "time": t, "wall": time.time(), "why": why})
        proc = self._procs.get(a.id)
        if proc is not None and proc.poll() is None and \
                not any(self._by_id[i].alive for i, p in self._procs.items() if p is proc):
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
                self._drop("token", P.FOREIGN)
            return
        with self._cond:
            if sample.kind == zenoh.SampleKind.PUT:
                a.present = True
                a.token_gen += 1
                a.join_fails, a.next_join = 0, 0.0
            else:
                a.present = False
                self._forget(a)
            self._cond.notify_all()

    def _agent_message(self, sample, types, key):
        """The message in `sample` if it decodes, is one of `types` and was sent by an agent of this
        run on its own `key`; otherwise None, the drop counted."""
        try:
            msg = self.codec.decode(sample.payload.to_bytes())
            if msg.type not in types or msg.sender != msg.id or msg.id not in self._by_id \
                    or str(sample.key_expr) != self.keys[key].format(id=msg.id):
                raise P.ProtocolError(P.MALFORMED, f"not an agent's message on its {key} key", msg.type)
        except P.ProtocolError as exc:
            with self._cond:
                self._drop(P.type_name(exc.type), exc.reason)
            return None
        return msg

    def _replayed(self, msg):
        """True (the drop counted) if msg repeats or predates one already taken; call under the lock."""
        try:
            self.codec.check_replay(msg)
        except P.ProtocolError as exc:
            self._drop(msg.name, exc.reason)
            return True
        return False

    def _on_answer(self, sample):
        msg = self._agent_message(sample, _ANSWERS, "pose")
        if msg is None:
            return
        with self._cond:
            if self._replayed(msg):
                return
            a = self._by_id[msg.id]
            a.heard = time.monotonic()
            if msg.type == P.REPORT:
                if self.plan is None:
                    self._drop(msg.name, P.STALE)
                else:
                    self._reports[a.index] = Report.from_message(msg)
                return
            if msg.type == P.HELLO:
                if not a.alive and a.refused_gen != a.token_gen:
                    a.wants_join = True
                return
            if msg.type == P.REFUSE and msg.k == a.init_k and not a.refused and not a.alive:
                self._refuse(a, msg.text)              # (its token may have gone first)
                if a.awaiting == msg.k and not a.answered:
                    a.answered = True
                    self._remaining -= 1
                    self._cond.notify_all()
                return
            if a.awaiting != msg.k or a.answered:
                if (msg.type, msg.k) == a.last:
                    self.stats["duplicates"] += 1      # the answer to a repeated STEP or INIT
                else:
                    self._drop(msg.name, P.STALE)      # stale or unasked
                return
            if msg.type == P.FAULT:
                self._faults.append((msg.id, msg.text))
            elif msg.type == P.READY and msg.digest != a.digest:
                if a.expect != P.READY:
                    self._drop(msg.name, P.STALE)
                    return
                self._refuse(a, "its READY names another identity than the run's")
            elif msg.type != a.expect:
                self._drop(msg.name, P.STALE)
                return
            elif self._report_missing(a, msg.k):
                self.stats["reports_missing"] = self.stats.get("reports_missing", 0) + 1
                return                                 # asked again: REPORT and answer come again
            else:
                self._poses[a.index] = msg.pose
                a.dropped = msg.dropped
                a.last = (msg.type, msg.k)
            a.answered = True
            self._remaining -= 1
            if self._remaining == 0 or self._faults:
                self._cond.notify_all()

    def _on_poses(self, sample):
        """A host's POSES: each entry is handled as that agent's POSE of state msg.k."""
        payload = sample.payload.to_bytes()
        try:
            msg = self.codec.decode(payload)
            if msg.type != P.POSES or not msg.sender & P.HOST or msg.sender == P.MASTER \
                    or str(sample.key_expr) != self.keys["poses"].format(sender=msg.sender):
                raise P.ProtocolError(P.MALFORMED, "not a host's POSES on its key", msg.type)
        except P.ProtocolError as exc:
            with self._cond:
                self._drop(P.type_name(exc.type), exc.reason)
            return
        entries = msg.entries
        ids, dropped, poses = entries["id"].tolist(), entries["dropped"].tolist(), entries["pose"]
        k, key, now, rows, taken = msg.k, (P.POSE, msg.k), time.monotonic(), [], []
        with self._cond:
            if self._replayed(msg):
                return
            by_id = self._by_id
            for j, agent_id in enumerate(ids):
                a = by_id.get(agent_id)
                if a is None:
                    self._drop(msg.name, P.MALFORMED)
                    continue
                a.heard = now
                if a.awaiting != k or a.answered:
                    if a.last == key:
                        self.stats["duplicates"] += 1
                    else:
                        self._drop(msg.name, P.STALE)
                    continue
                if a.expect != P.POSE:
                    self._drop(msg.name, P.STALE)
                    continue
                a.dropped, a.last, a.answered = tuple(dropped[j]), key, True
                rows.append(a.index)
                taken.append(j)
            if rows:
                self._poses[rows] = poses[taken]
                self._remaining -= len(rows)
                if self._remaining == 0 or self._faults:
                    self._cond.notify_all()

    def _report_missing(self, a, k):
        """A decentralised agent's answer of an outer state without its REPORT (lost on the way)."""
        if self.plan is None or not (k % self.plan.outer_every == 0 or k == self.plan.n_steps):
            return False
        report = self._reports.get(a.index)
        return report is None or report.k != k

    def _refuse(self, a, text):
        a.refused = text
        a.refused_gen, a.wants_join = a.token_gen, False
        self.stats["agents_refused"].append({"id": a.id, "time": a.when, "wall": time.time(), "reason": text})

    def _drop(self, name, reason):
        self._drops[(name, reason)] = self._drops.get((name, reason), 0) + 1

    def _update_stats(self):
        with self._cond:
            by_type, by_reason = {}, {}
            for (name, reason), count in self._drops.items():
                by_type[name] = by_type.get(name, 0) + count
                by_reason[reason] = by_reason.get(reason, 0) + count
            reported = [sum(column) for column in zip(*[a.dropped for a in self._agents])]
            for name, count in zip(P.AGENT_DROP_TYPES, reported):
                if count:
                    by_type[name] = by_type.get(name, 0) + int(count)
            self.stats["dropped_by_type"] = dict(sorted(by_type.items()))
            self.stats["dropped_by_reason"] = dict(sorted(by_reason.items()))     # at the master
            self.stats["dropped_messages"] = int(sum(by_type.values()))

    # ---- close -------------------------------------------------------------------------------
    def close(self):
        if self._session is not None:
            try:
                if self.codec is not None:
                    self._bye_pub.put(self.codec.bye(self._k))
            except Exception:
                pass
            for entity in reversed(self._entities):
                try:
                    entity.undeclare()
                except Exception:
                    pass
            self._entities = []
        procs = list({id(p): p for p in self._procs.values()}.values())
        for proc in procs:
            try:
                proc.stdin.close()
            except OSError:
                pass
        deadline = time.monotonic() + 2.0
        for proc in procs:
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(1.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self._procs = {}
        if self._launcher is not None:
            self._launcher.close()
            self._launcher = None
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
        if self._own_key_file and self.key_path is not None:
            self.key_path.unlink(missing_ok=True)
            self._own_key_file = False
        self._update_stats()
