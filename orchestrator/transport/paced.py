"""The master's side of a paced decentralised team on the bus (`timing.pace`; agents/paced.py).

No barrier: the master spawns the agents (each gets the team's plan on its stdin pipe), waits for
their liveliness tokens, publishes the wall-clock start t0 (START, repeated until every agent is
heard), and from then on only listens: `sample()` gives the latest pose it heard of every agent (TIMED
on <P>/state/<id>) with its send and receive stamps; `reports()` the agents' latest outer steps. An
agent whose token goes is lost, unless its last pose was of the final state (it finished). A master
started again on a running team (`attach`, `hetcov attach`) joins the run named by the run
directory's bus.json instead of starting one: same run id, keys and key, the t0 recorded there.
"""

import json
import secrets
import time
from pathlib import Path

import numpy as np

from hetcov.agents import bus, keys as K, protocol as P
from hetcov.contracts import BUS_FILE, KEY_FILE
from hetcov.control.reported import Report
from hetcov.errors import HetcovError, RunFault

from .zenoh import ZenohTransport, _Agent, write_bus_file

_START_MARGIN = 0.3         # seconds between START and t0: every agent hears it before its first state
_RECENT = 8                 # states kept per agent, for the master's sample of its own state
_START_AGAIN = 1.0           # seconds between STARTs during the run, for agents that join later
_ATTACH_WAIT = 10.0         # attach: seconds to wait for a first agent of the running team
_HEAR_ALL = 2.0             # attach: seconds to hear every agent on the bus once one was heard
_START_REPEAT = 0.1         # START again every this many seconds until every agent is heard


class PacedTransport(ZenohTransport):
    def __init__(self, config, run_dir=None, plan=None, attach=None):
        """`attach`: the bus.json of the running team to join (None: start a team)."""
        super().__init__(config, run_dir, plan)
        self.attach = attach
        self.t0 = None
        self._latest = {}                 # row -> (k, t, sent, received, pose) of its newest state
        self._recent = {}                 # row -> its last few of those, oldest first
        self._lost_at = {}                # row -> its newest state when it was lost

    def start(self, agents, t0=0.0):
        self.specs = list(agents)
        self._agents = [_Agent(spec, i) for i, spec in enumerate(self.specs)]
        self._by_id = {a.id: a for a in self._agents}
        self._ids = np.array([spec.id for spec in self.specs], dtype=np.uint32)
        self._poses = np.array([s.start_pose() for s in self.specs], dtype=float).reshape(-1, 5)
        self._remaining, self._faults = 0, []
        try:
            if self.attach is not None:
                self._join()
            else:
                self._begin()
            with self._cond:
                for a in self._agents:
                    a.alive = a.index in self._latest
            self._update_stats()
            return self._poses.copy()
        except BaseException:
            self.close()
            raise

    def _begin(self):
        self.run_id = secrets.randbits(63)
        self.prefix = P.run_prefix(self.key_prefix, self.run_id)
        self.keys = P.keys(self.prefix)
        self._identities()
        key = self._run_key()
        self.codec = P.Codec(self.run_id, P.MASTER, key)
        self._open_bus()
        if self.spawn:
            self._spawn_agents(key)
        self._wait_for_agents()
        self.t0 = time.time() + _START_MARGIN
        deadline = time.monotonic() + self.start_timeout
        while True:
            self._step_pub.put(self.codec.start(self.t0))
            with self._cond:
                silent = [a.id for a in self._agents if a.present and a.index not in self._latest]
                if not silent:
                    break
                if time.monotonic() > deadline:
                    raise RunFault(f"agents {silent} sent no pose within {self.start_timeout:g} s of START")
                self._cond.wait(_START_REPEAT)
        self._started_at = time.monotonic()
        self._write_bus_file()

    def _join(self):
        info = self.attach
        self.run_id = int(info["run_id"], 16)
        self.prefix = info["key_prefix"]
        self.keys = P.keys(self.prefix)
        self.t0 = float(info["t0"])
        self._started_at = -float("inf")
        key = None
        if info.get("auth"):
            self.key_path = Path(info["key_file"])
            key = K.read_key_file(self.key_path)
        self.codec = P.Codec(self.run_id, P.MASTER, key)
        self._open_bus(write=False)
        wait = min(self.start_timeout, _ATTACH_WAIT)
        deadline = time.monotonic() + wait
        with self._cond:
            while not self._latest:
                if time.monotonic() > deadline:
                    raise HetcovError(f"no agent of run {info['run_id']} heard on {self.endpoint} "
                                      f"within {wait:g} s (has the team ended?)")
                self._cond.wait(0.1)
            rest = time.monotonic() + _HEAR_ALL     # the others on the bus are heard within a step or two
            while any(a.present and a.index not in self._latest for a in self._agents) \
                    and time.monotonic() < rest:
                self._cond.wait(0.05)
        if self.run_dir is not None:     # joined: at the end the run's bus file and key go, as they would have
            self.bus_file = self.run_dir / BUS_FILE
            self._own_key_file = self.key_path is not None and \
                self.key_path.resolve() == (self.run_dir / KEY_FILE).resolve()

    def _open_bus(self, write=True):
        if not write:
            run_dir, self.run_dir = self.run_dir, None    # bus.json stays as the first master wrote it
            try:
                super()._open_bus()
            finally:
                self.run_dir = run_dir
        else:
            super()._open_bus()
        self._entities.append(self._session.declare_subscriber(self.keys["state"].format(id="*"),
                                                               bus.callback(self._on_timed)))

    def _write_bus_file(self):
        """bus.json with the team's t0, for `hetcov attach`."""
        if self.bus_file is not None:
            info = json.loads(self.bus_file.read_text())
            info.update(t0=self.t0, pace=self.plan.pace, paced=True)
            write_bus_file(self.bus_file, info)

    # ---- callbacks (zenoh threads) -----------------------------------------------------------
    def _on_timed(self, sample):
        received = time.time()
        msg = self._agent_message(sample, (P.TIMED,), "state")
        if msg is None:
            return
        with self._cond:
            if self._replayed(msg):
                return
            a = self._by_id[msg.id]
            a.heard = time.monotonic()
            old = self._latest.get(a.index)
            if old is None or msg.k > old[0]:
                entry = (msg.k, msg.t, msg.sent, received, np.asarray(msg.pose, float))
                self._latest[a.index] = entry
                recent = self._recent.setdefault(a.index, [])
                recent.append(entry)
                del recent[:-_RECENT]
            self._cond.notify_all()

    def _on_answer(self, sample):
        msg = self._agent_message(sample, (P.REPORT, P.FAULT), "pose")
        if msg is None:
            return
        with self._cond:
            if self._replayed(msg):
                return
            a = self._by_id[msg.id]
            if msg.type == P.FAULT:
                self._faults.append((msg.id, msg.text))
                return
            old = self._reports.get(a.index)
            if old is None or msg.k > old.k:
                self._reports[a.index] = Report.from_message(msg)

    # ---- the master's clock --------------------------------------------------------------------
    def sample(self, k, t):
        """(poses (n, 5), alive (n,), stamps (n, 4) of k, t, sent, received of each pose (NaN: none
        heard), lost ids, joined ids) at the master's state k (time t): the newest pose of every agent of a
        state up to k (one ahead of the master's clock waits for the next sample). Never waits."""
        lost, joined, now = [], [], time.monotonic()
        if now - self._started_at >= _START_AGAIN:        # for agents that join later
            self._started_at = now
            self._step_pub.put(self.codec.start(self.t0))
        with self._cond:
            faults, self._faults = self._faults, []
            failed = {agent_id: text for agent_id, text in faults}
            for a in self._agents:
                # at the last state an agent that reached it leaves the bus (maybe before its pose arrives)
                done = max(k, self._latest.get(a.index, (-1,))[0]) >= self.plan.n_steps
                if a.alive and (a.id in failed or (not a.present and not done)):
                    lost.append(a.id)
                    self._lose(a, t, failed.get(a.id, "left the bus"))
                    self._lost_at[a.index] = self._latest.get(a.index, (-1,))[0]
                elif not a.alive and a.present and a.id not in failed and \
                        self._latest.get(a.index, (-1,))[0] > self._lost_at.get(a.index, -1):
                    a.alive = True            # (back) on the bus and heard since: it joined
                    joined.append(a.id)
                    self.stats["agents_joined"].append({"id": a.id, "time": t, "wall": time.time()})
            stamps = np.full((len(self._agents), 4), np.nan)
            for row, recent in self._recent.items():
                entry = next((e for e in reversed(recent) if e[0] <= k), None)
                if entry is not None:
                    stamps[row] = entry[:4]
                    self._poses[row] = entry[4]
            poses = self._poses.copy()
            alive = np.array([a.alive for a in self._agents])
        return poses, alive, stamps, lost, joined

    def wait_for_state(self, k, timeout):
        """Wait up to `timeout` seconds until every agent still alive has been heard at state k (the
        master's last record: the agents' last poses may still be on their way). True if all were."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while any(a.alive and self._latest.get(a.index, (-1,))[0] < k for a in self._agents):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def step(self, k, t, h, setpoints, masses):
        raise RuntimeError("a paced team is not stepped: the master samples it (PacedTransport.sample)")
