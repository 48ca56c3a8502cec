"""One process hosting several agents on the zenoh bus (wire format in agents/protocol.py).

Every hosted agent is its own state machine (agents/host.py: AgentHost) with its own liveliness
token, its own key for INIT and repeated STEPs, its own READY, REFUSE, HELLO and FAULT, so the
master loses, refuses and rejoins each agent by itself. What the agents share is the process: one
zenoh session, one lock (FMU calls never overlap), one subscription to the master's token and to
STEP (decoded and authenticated once for all), and one POSES message answering each STEP for every
agent that stepped, signed once. Consecutive agents whose FMUs can be stepped from native code
(agents/batch.py) are stepped in one call: the same FMI calls in the same order, so the poses are
the same to the bit as one agent per process.

    python -m hetcov.agents.host_process --connect tcp/127.0.0.1:7447 --run RUN --spawned
        (the run key, then the agents' specs as one JSON list, one line each on stdin)
"""

import argparse
import json
import os
import signal
import sys
import threading
import time

import numpy as np
import zenoh

from hetcov.agents import bus, protocol as P
from hetcov.agents.batch import NativeBatch, NativeFault
from hetcov.agents.host import (STOP_SIGNALS, AgentHost, _watch_parent, find_run, open_client_session,
                                read_spawned_key)
from hetcov.contracts import KEY_PREFIX, AgentSpec
from hetcov.errors import HetcovError


MAX_IDS = 100_000


def parse_ids(text):
    """Agent ids from `0-99`, `0,3,5-9`: sorted, each once; ValueError naming what is wrong."""
    ids = set()
    for part in text.split(","):
        part = part.strip()
        lo, dash, hi = part.partition("-")
        try:
            first, last = int(lo), int(hi) if dash else int(lo)
        except ValueError:
            raise ValueError(f"expected ids like 0-99 or 0,3,5-9, got {text!r}") from None
        if first < 0 or last < first:
            raise ValueError(f"expected ids like 0-99 or 0,3,5-9 (ranges low-high, ids from 0), got {text!r}")
        if last - first >= MAX_IDS or len(ids) > MAX_IDS:
            raise ValueError(f"at most {MAX_IDS} agents in one process, got {text!r}")
        ids.update(range(first, last + 1))
    return sorted(ids)


class HostProcess:
    """The agents of one process (AgentHost each, in id order) and what they share."""

    def __init__(self, specs, session, prefix, run_id, key=None, linger=0.0):
        self.lock = threading.Lock()
        self.session = session
        self.sender = P.host_sender([spec.id for spec in specs])
        self.codec = P.Codec(run_id, self.sender, key)
        self.done = threading.Event()
        self.agents = []
        self._plan_key, self._plan = None, []
        self._repeats = []
        try:
            for spec in specs:
                self.agents.append(AgentHost(spec, session, prefix, run_id, key=key, linger=linger, host=self))
                # one counter of the master's messages for all: its STEPs come here, its INITs to each
                self.agents[-1].codec._last = self.codec._last
            key_exprs = P.keys(prefix)
            self._pub = bus.publisher(session, key_exprs["poses"].format(sender=self.sender), P.POSES)
            self._subs = [
                session.liveliness().declare_subscriber(key_exprs["master"], bus.callback(self._on_master),
                                                        history=True),
                session.declare_subscriber(key_exprs["step"], bus.callback(self._on_message)),
            ]
        except BaseException:
            for agent in self.agents:
                agent.close()
            raise

    # ---- zenoh callbacks -----------------------------------------------------------------------
    def _on_master(self, sample):
        with self.lock:
            for agent in self.agents:
                agent.master_token(sample.kind == zenoh.SampleKind.PUT)
            self._check_done()

    def _on_message(self, sample):
        payload = sample.payload.to_bytes()
        with self.lock:
            live = [a for a in self.agents if a.exit_code is None]
            if not live:
                return
            try:
                msg = self.codec.decode(payload)
                if msg.sender != P.MASTER or msg.type not in (P.STEP, P.BYE):
                    raise P.ProtocolError(P.MALFORMED, "not a message for an agent here", msg.type)
                self.codec.check_replay(msg)
            except P.ProtocolError as exc:
                for agent in live:                 # every hosted agent drops it, as on its own
                    agent._check_key(exc, payload)
                    agent._drop(exc.type, exc.reason)
                self._check_done()
                return
            if msg.type == P.BYE:
                for agent in live:
                    agent.finish("run over")
            else:
                self.step(msg, live)
            self._check_done()

    # ---- stepping ------------------------------------------------------------------------------
    def step(self, msg, live):
        """Step every hosted agent that this STEP moves and answer for them with one POSES."""
        ready, inputs, self._repeats = [], [], []
        for agent in live:
            given = agent.step_inputs(msg, direct=False)
            if given is not None:
                ready.append(agent)
                inputs.append(given)
        repeats, self._repeats = self._repeats, []
        if not ready:
            if repeats:
                self._answer(msg, repeats, np.array([agent._last_pose for agent in repeats], dtype=float))
            return
        inputs = np.array(inputs, dtype=float).reshape(-1, 3)
        poses = np.empty((len(ready), 5))
        ok = np.ones(len(ready), dtype=bool)
        for a, b, batch in self._batches(ready):
            if batch is not None:
                try:
                    poses[a:b] = batch.step(msg.t, msg.h, inputs[a:b, :2], inputs[a:b, 2])
                    continue
                except NativeFault as fault:
                    j = a + fault.index
                    poses[a:j] = batch.poses[:fault.index]
                    ok[j] = False
                    ready[j].step_failed(msg, fault.error)
                    self._plan_key = None
                    a = j + 1                      # the rest one at a time, as without the batch
            for i in range(a, b):
                try:
                    poses[i] = ready[i].agent.step(msg.t, msg.h, *inputs[i])
                except Exception as exc:
                    ok[i] = False
                    ready[i].step_failed(msg, exc)
        stepped = [agent for agent, good in zip(ready, ok) if good]
        poses = poses[ok]
        for agent, pose in zip(stepped, poses):
            agent.stepped(msg, pose)
        if repeats:
            stepped += repeats
            poses = np.concatenate([poses, np.array([agent._last_pose for agent in repeats], dtype=float)])
        if stepped:
            self._answer(msg, stepped, poses)

    def repeated(self, agent):
        """`agent` answers a repeat of the STEP it made: its pose goes into this step's POSES."""
        self._repeats.append(agent)

    def _answer(self, msg, agents, poses):
        entries = np.empty(len(agents), dtype=P.POSE_ENTRY)
        entries["id"] = [agent.id for agent in agents]
        entries["dropped"] = [[min(d, 0xFFFFFFFF) for d in agent.drops] for agent in agents]
        entries["t"] = [agent.agent.time for agent in agents]
        entries["pose"] = poses.reshape(-1, 5)
        self._pub.put(self.codec.poses(msg.k + 1, entries))

    def _batches(self, ready):
        """(start, stop, NativeBatch or None) over `ready`: the runs of agents stepped in one native
        call, the others one at a time. Kept while the same agents step (a new INIT builds anew)."""
        key = tuple(agent.id for agent in ready)
        if key == self._plan_key:
            return self._plan
        handles = [getattr(agent.agent, "native_handle", lambda: None)() for agent in ready]
        plan, start = [], 0
        for i in range(1, len(ready) + 1):
            if i == len(ready) or (handles[i] is None) != (handles[start] is None):
                batch = None
                if handles[start] is not None:
                    try:
                        batch = NativeBatch([agent.agent for agent in ready[start:i]], handles[start:i])
                    except HetcovError:              # no C compiler for the stepper: one by one
                        batch = None
                if batch is None:
                    plan += [(j, j + 1, None) for j in range(start, i)]
                else:
                    plan.append((start, i, batch))
                start = i
        self._plan_key, self._plan = key, plan
        return plan

    def reinitialised(self):
        """An agent's FMU was initialised afresh (INIT): its native handle changed."""
        self._plan_key, self._plan = None, []

    # ---- life ----------------------------------------------------------------------------------
    def _check_done(self):
        if all(agent.exit_code is not None for agent in self.agents):
            self.done.set()

    def serve(self, interrupted, wait):
        """Wait until every hosted agent's part of the run ended; returns the process exit code
        (the highest of the agents': 2 refused, 1 failed, 0)."""
        deadline = time.monotonic() + wait
        while not self.done.wait(0.05):
            with self.lock:
                now, stop = time.monotonic(), interrupted()
                for agent in self.agents:
                    agent.tick(now, stop, wait, deadline)
                self._check_done()
        return max(agent.exit_code for agent in self.agents)

    def close(self):
        for obj in [*self._subs, self._pub]:
            try:
                obj.undeclare()
            except Exception:
                pass
        for agent in self.agents:
            agent.close()


def refuse_duplicates(session, prefix, ids, timeout=2.0):
    """Raise when another process already holds the liveliness token of one of the agents `ids`."""
    key_exprs = P.keys(prefix)
    held = set()
    for reply in session.liveliness().get(key_exprs["agent"].format(id="*"), timeout=timeout):
        if reply.ok is not None:
            try:
                held.add(int(str(reply.ok.key_expr).rsplit("/", 1)[1]))
            except ValueError:
                pass
    taken = sorted(held & set(ids))
    if taken:
        raise HetcovError(f"agent{'s' if len(taken) > 1 else ''} {', '.join(map(str, taken))} already in "
                          f"this run (another process holds {key_exprs['agent'].format(id=taken[0])}); "
                          f"stop that one first, or start different --ids")


def run_host(specs, connect, run, key_prefix, config_file=None, wait=30.0, key=None, spawned=False,
             linger=None):
    """Host several agents until the run ends; returns the process exit code. With `spawned`, the
    run key and (when `specs` is None) the specs come on stdin."""
    stop_signal, parent_gone = threading.Event(), threading.Event()

    def on_signal(signum, _frame):
        stop_signal.set()

    for signum in STOP_SIGNALS:          # (a spawned host ignores SIGHUP's default: see host.run_agent)
        if not (spawned and signum == signal.SIGHUP):
            signal.signal(signum, on_signal)
    if spawned:
        key = read_spawned_key()
        if specs is None:
            specs = [AgentSpec.from_dict(d) for d in json.loads(_read_line())]
        _watch_parent(parent_gone)
    ids = ", ".join(str(spec.id) for spec in specs) if len(specs) < 6 else f"{specs[0].id}..{specs[-1].id}"
    session = open_client_session(connect, config_file, f"agents {ids}", wait, stop_signal, parent_gone)
    host = None
    try:
        run_id = int(run, 16) if run else find_run(session, key_prefix, wait)
        prefix = P.run_prefix(key_prefix, run_id)
        refuse_duplicates(session, prefix, [spec.id for spec in specs])
        host = HostProcess(specs, session, prefix, run_id, key=key,
                           linger=(0.0 if spawned else wait) if linger is None else linger)
        code = host.serve(lambda: stop_signal.is_set() or parent_gone.is_set(), wait)
        for agent in host.agents:
            if parent_gone.is_set() and agent.reason == "interrupted":
                agent.reason = "master gone"
            dropped = agent.drop_summary()
            if dropped and agent.exit_code != 2:
                print(f"hetcov agent {agent.id}: {dropped}", file=sys.stderr)
            if agent.exit_code:
                print(f"hetcov agent {agent.id}: {agent.reason}", file=sys.stderr)
        return code
    finally:
        if host is not None:
            host.close()
        session.close()


def _read_line(fd=0):
    chunks = []
    while True:
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            raise HetcovError("spawned host: no line of agent specs on stdin")
        chunks.append(chunk)
        if b"\n" in chunk:
            head, _, rest = b"".join(chunks).partition(b"\n")
            if rest:
                raise HetcovError("spawned host: more than the line of agent specs on stdin")
            return head.decode()


def main(argv=None):
    parser = argparse.ArgumentParser(prog="hetcov.agents.host_process")
    parser.add_argument("--connect", required=True, action="append")
    parser.add_argument("--run")
    parser.add_argument("--key-prefix", default=KEY_PREFIX)
    parser.add_argument("--zenoh-config")
    parser.add_argument("--wait", type=float, default=30.0)
    parser.add_argument("--spawned", action="store_true", required=True,
                        help="started by a master: the run key and the specs come on stdin")
    args = parser.parse_args(argv)
    try:
        return run_host(None, args.connect, args.run, args.key_prefix, args.zenoh_config, args.wait,
                        spawned=True)
    except HetcovError as exc:
        print(f"hetcov: error: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":
    sys.exit(main())
