"""One agent of a paced decentralised team (`timing.pace`; docs/decentralised.md): no barrier.

The agent steps its FMU on its own clock: state k is due at wall time t0 + k h / pace, t0 the start
the master publishes (START). At every state it publishes its pose with the wall-clock time it sent
it (TIMED), takes its outer step (agents.outer.LocalStep.decide) from the latest pose it holds of
every other agent, reports it to the master (REPORT) and steps its FMU. What it holds is decided by
its own copy of the network model on the real messages (`PacedHearing`): a message from j of state
k is lost when the loss draw of (seed, j, i, k) says so, out of range when j is farther than `range`
from i when it arrives, and otherwise usable delay + jitter u (simulated seconds) after it arrived;
its age is the real time since it was sent, in simulated seconds.

The team outlives its master: an agent ignores its stdin pipe and the master's token and runs to its
stop time, unless the plan says `master_loss` (`hetcov run --stop-on-master-loss`): then it stops
when it has not seen the master's token for that many seconds. It stops at once on the master's BYE
and on SIGINT/SIGTERM/SIGHUP.
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
import zenoh

from hetcov.agents import bus, protocol as P
from hetcov.agents.fmu_agent import open_agent
from hetcov.agents.outer import LocalStep
from hetcov.control.hearing import Views, draws
from hetcov.errors import HetcovError

_POLL = 0.02        # seconds between looks at the stop conditions while waiting for a state's time


class PacedHearing:
    """Agent i's network model on real messages (wall-clock times in seconds, ages in simulated
    seconds: wall seconds times `pace`)."""

    def __init__(self, n, i, section, pace):
        self.n, self.i, self.pace = int(n), int(i), float(pace)
        self.delay, self.jitter = float(section.delay), float(section.jitter)
        self.loss, self.seed = float(section.loss), int(section.seed)
        self.range = None if section.range is None else float(section.range)
        self.max_age = float(section.max_age)
        self.pending = []                       # (usable at, sender, sent, pose)
        self.held = {}                          # sender -> (sent, received, pose) newest by send time
        self.received = np.zeros(3, dtype=np.int64)     # sent to it, lost, out of range

    def receive(self, msg, now, own_xy):
        """A TIMED message of another agent arrived at wall time `now`."""
        j, k = int(msg.id), int(msg.k)
        self.received[0] += 1
        if self.loss > 0 and draws(self.seed, j, self.i, k, 0) < self.loss:
            self.received[1] += 1
            return
        pose = np.asarray(msg.pose, float)
        if self.range is not None and np.hypot(*(pose[:2] - own_xy)) > self.range:
            self.received[2] += 1
            return
        wait = self.delay + (self.jitter * float(draws(self.seed, j, self.i, k, 1)) if self.jitter else 0.0)
        self.pending.append((now + wait / self.pace, j, float(msg.sent), now, pose))

    def views(self, now, own_pose):
        """Views whose row i is what the agent holds at wall time `now` (the other rows are empty)."""
        keep = []
        for usable, j, sent, got, pose in self.pending:
            if usable > now:
                keep.append((usable, j, sent, got, pose))
            elif j not in self.held or sent > self.held[j][0]:
                self.held[j] = (sent, got, pose)
        self.pending = keep
        n, i = self.n, self.i
        known = np.zeros((n, n), bool)
        points = np.zeros((n, n, 2))
        age = np.full((n, n), np.inf)
        known[i, i], points[i, i], age[i, i] = True, own_pose[:2], 0.0
        for j, (sent, _, pose) in self.held.items():
            a = (now - sent) * self.pace
            if a <= self.max_age:
                known[i, j], points[i, j], age[i, j] = True, pose[:2], max(a, 0.0)
        return Views(known, points, age)


class PacedAgent:
    def __init__(self, plan, spec, session, prefix, run_id, key=None):
        self.plan, self.spec, self.id = plan, spec, int(spec.id)
        self.codec = P.Codec(run_id, self.id, key)
        self.local = LocalStep(plan, self.id)
        self.hearing = PacedHearing(plan.n, self.id, plan.network, plan.pace)
        self.agent = open_agent(spec, 0.0)
        self.pose = np.asarray(self.agent.initialize(), float)
        self.lock = threading.Lock()
        self.started = threading.Event()
        self.t0 = None
        self.over = threading.Event()           # the master's BYE
        self.master_seen = time.monotonic()     # the master's token was there (or the agent began)
        self.master_here = False
        self.drops = 0
        keys = P.keys(prefix)
        self._own = keys["state"].format(id=self.id)
        self._state_key = keys["state"]
        self._state_pub = bus.publisher(session, self._own, P.TIMED)
        self._answer_pub = bus.publisher(session, keys["pose"].format(id=self.id), P.REPORT)
        self._subs = [
            session.declare_subscriber(keys["state"].format(id="*"), bus.callback(self._on_state)),
            session.declare_subscriber(keys["step"], bus.callback(self._on_master)),
            session.liveliness().declare_subscriber(keys["master"], bus.callback(self._on_master_token),
                                                    history=True),
        ]
        self._token = session.liveliness().declare_token(keys["agent"].format(id=self.id))

    # ---- zenoh callbacks -----------------------------------------------------------------------
    def _decode(self, sample, kinds):
        try:
            msg = self.codec.decode(sample.payload.to_bytes())
            if msg.type not in kinds:
                raise P.ProtocolError(P.MALFORMED, "unexpected type", msg.type)
            self.codec.check_replay(msg)
            return msg
        except P.ProtocolError:
            self.drops += 1
            return None

    def _on_state(self, sample):
        now = time.time()
        if str(sample.key_expr) == self._own:
            return
        with self.lock:
            msg = self._decode(sample, (P.TIMED,))
            if msg is None:
                return
            if msg.sender != msg.id or str(sample.key_expr) != self._state_key.format(id=msg.id) \
                    or msg.id == self.id or not 0 <= msg.id < self.plan.n:
                self.drops += 1
                return
            self.hearing.receive(msg, now, self.pose[:2])

    def _on_master(self, sample):
        with self.lock:
            msg = self._decode(sample, (P.START, P.BYE))
            if msg is None or msg.sender != P.MASTER:
                return
            if msg.type == P.START and self.t0 is None:
                self.t0 = float(msg.t)
                self.started.set()
            elif msg.type == P.BYE:
                self.over.set()

    def _on_master_token(self, sample):
        with self.lock:
            self.master_here = sample.kind == zenoh.SampleKind.PUT
            self.master_seen = time.monotonic()

    # ---- the run -------------------------------------------------------------------------------
    def _stop_reason(self, stop_signal):
        if stop_signal.is_set():
            return "interrupted"
        if self.over.is_set():
            return "run over"
        limit = self.plan.master_loss
        with self.lock:
            gone_for = 0.0 if self.master_here else time.monotonic() - self.master_seen
        if limit is not None and gone_for > limit:
            return f"master gone for {limit:g} s (--stop-on-master-loss)"
        return None

    def run(self, stop_signal, wait):
        """Until the stop time (or a stop); returns the exit code."""
        deadline = time.monotonic() + wait
        while not self.started.wait(_POLL):
            reason = self._stop_reason(stop_signal)
            if reason is not None or time.monotonic() > deadline:
                return self._end(reason or f"no START of the master within {wait:g} s",
                                 0 if reason else 1)
        plan, i = self.plan, self.id
        h, pace = float(plan.comm_step), float(plan.pace)
        first = max(0, int(np.ceil((time.time() - self.t0) * pace / h - 1e-9)))
        if first > plan.n_steps:
            return self._end(f"the team's stop time {plan.n_steps * h:g} s has passed", 0)
        if first > 0:                           # joined late: its FMU starts from its start state there
            try:
                self.agent.close()
                self.agent = open_agent(self.spec, first * h)
                self.agent.time = first * h
                self.pose = np.asarray(self.agent.initialize(), float)
            except Exception as exc:
                return self._end(f"initialisation failed at t={first * h:.6g}: {exc}", 1)
        for k in range(first, plan.n_steps + 1):
            due = self.t0 + k * h / pace
            while True:
                reason = self._stop_reason(stop_signal)
                if reason is not None:
                    return self._end(reason, 0)
                left = due - time.time()
                if left <= 0:
                    break
                time.sleep(min(left, _POLL))
            t = k * h
            self._state_pub.put(self.codec.timed(k, i, t, time.time(), self.pose))
            if self.local.is_outer(k) or self.local.inputs is None:
                with self.lock:
                    views = self.hearing.views(time.time(), self.pose)
                    received = self.hearing.received.copy()
                poses = np.zeros((plan.n, 5))
                poses[i] = self.pose
                values, counts, estimate = self.local.decide(poses, views, received)
                self._answer_pub.put(self.codec.report(k, i, values, counts, estimate))
            if k == plan.n_steps:
                break
            try:
                self.pose = np.asarray(self.agent.step(t, h, *self.local.inputs), float)
            except Exception as exc:
                text = f"FMU failed at t={t:.6g}: {exc}"
                self._answer_pub.put(self.codec.fault(k, i, text))
                return self._end(text, 1)
        return self._end(f"reached its stop time {plan.n_steps * h:g} s", 0)

    def _end(self, reason, code):
        print(f"hetcov agent {self.id}: {reason}" + (f" (dropped {self.drops} messages)" if self.drops else ""),
              file=sys.stderr, flush=True)
        return code

    def close(self):
        for obj in [self._token, *self._subs, self._state_pub, self._answer_pub]:
            try:
                obj.undeclare()
            except Exception:
                pass
        try:
            self.agent.close()
        except Exception:
            pass


def run_paced(plan, spec, session, prefix, run_id, key, wait, stop_signal):
    """Host one agent of a paced team until its stop time; returns the process exit code."""
    try:
        agent = PacedAgent(plan, spec, session, prefix, run_id, key)
    except HetcovError:
        raise
    except Exception as exc:
        raise HetcovError(f"agent {spec.id}: cannot load its FMU: {exc}") from None
    try:
        return agent.run(stop_signal, wait)
    finally:
        agent.close()
