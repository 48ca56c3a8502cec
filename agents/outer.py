"""The outer step of one agent of a decentralised team on the zenoh bus (docs/decentralised.md).

`Plan` is what every agent of the team needs: the region, the known density, the network model, the
timing and (adaptive runs) the estimator's set-up; the master gives it to the agents it spawns.
`LocalStep` is agent i's own step, pure numerics: from its pose and the STATE messages of step k it
received, it applies the network model (control.hearing.Network: the same draws as in-process), runs
its estimator (adaptive runs) and, at outer steps, takes its own cell, mass, centroid and setpoint
with control.local.local_cells. `BusStep` is its lock-step on the bus, hooked into the agent's state
machine (agents/host.py): at every state k the agent publishes STATE k, waits for the STATE k of the
agents the master listed in its last STEP (those still on the bus; at most `Plan.wait` seconds), takes
its step, and answers the master with REPORT (what it decided, for the record) and then its POSE or
READY. It repeats its STATE every wait / 8 until the master's next STEP (every agent took the step):
a queue on the way may drop a message under load. The bus carries every message to everyone; the
network model decides which ones the agent may use, exactly as in-process.
"""

from __future__ import annotations

import sys
import threading
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import zenoh

from hetcov.contracts import step_count
from hetcov.control.adaptive import AdaptiveController
from hetcov.control.factory import hearing
from hetcov.control.hearing import Network
from hetcov.control.local import local_cells, view_ages

from . import bus, protocol as P

NETWORK_KEYS = ("delay", "jitter", "loss", "range", "max_age", "seed")
_REPEATS = 8            # an agent repeats its STATE every wait / 8 until the master's next STEP


@dataclass
class Plan:
    n: int
    region: object
    density: object                 # the density the agents know (adaptive: the basis, for its moments)
    network: object                 # delay, jitter, loss, range, max_age, seed
    comm_step: float
    outer_every: int                # an outer step every this many communication steps
    n_steps: int                    # and at the last state
    mass_input: str                 # "cell": the cell mass goes to the FMU's `mass` input, else 1
    radius: float | None            # limited-range cells' radius (None: unlimited)
    adaptive: object = None         # an AdaptiveController of the team (each agent uses its own row)
    wait: float = 0.4               # seconds an agent waits for the others' STATE of a step
    pace: float | None = None       # paced team (agents/paced.py): simulated seconds per wall second
    master_loss: float | None = None    # paced: stop after this many seconds without the master

    @classmethod
    def from_scenario(cls, scenario, wait):
        """The plan of a decentralised scenario (the loader allowed only decentralisable laws)."""
        timing, net = scenario.timing, scenario.network
        h = float(timing.comm_step)
        adaptive = None
        if scenario.adaptive is not None:
            adaptive = AdaptiveController.from_scenario(scenario, **hearing(scenario))
        return cls(n=len(scenario.agents), region=scenario.region, density=scenario.density,
                   network=SimpleNamespace(**{k: getattr(net, k) for k in NETWORK_KEYS}), comm_step=h,
                   outer_every=max(1, step_count(float(timing.outer_period), h)),
                   n_steps=step_count(float(timing.stop_time), h), mass_input=scenario.control.mass_input,
                   radius=None if net.range is None else 0.5 * float(net.range), adaptive=adaptive,
                   wait=float(wait), pace=None if timing.pace is None else float(timing.pace))


class LocalStep:
    """Agent i's outer step and estimator; rows of the team arrays other than i are never used."""

    def __init__(self, plan, i):
        self.plan, self.i, self.n = plan, int(i), int(plan.n)
        self.adaptive = plan.adaptive
        self.hearing = self.adaptive.hearing if self.adaptive is not None else Network(self.n, plan.network)
        self.m = self.adaptive.m if self.adaptive is not None else 0
        self.me = np.zeros(self.n, bool)
        self.me[self.i] = True
        self.inputs = None              # (x_ref, y_ref, mass) of the last outer step

    def estimate(self):
        """What goes with the pose: a_hat_i now (before the estimator's step at this state)."""
        if self.adaptive is None:
            return np.zeros(0)
        return self.adaptive.est.a_hat[self.i].copy()

    def is_outer(self, k):
        return k % self.plan.outer_every == 0 or k == self.plan.n_steps

    def take(self, k, t, pose, heard, missed=0):
        """State k at time t: own `pose` (5,), `heard` {j: (pose (5,), estimate (m,))} the STATE k of
        the others (`missed`: how many it waited for in vain so far). Returns the REPORT fields (values,
        counts, estimate) at outer steps, else None."""
        n, i, ad = self.n, self.i, self.adaptive
        poses, alive = np.zeros((n, 5)), self.me.copy()
        poses[i] = pose
        payload = None if ad is None else np.zeros((n, self.m))
        for j, (p, e) in heard.items():
            poses[j], alive[j] = p, True
            if payload is not None:
                payload[j] = e
        if payload is not None:
            payload[i] = ad.est.a_hat[i]
        self.hearing.send(k, t, poses, alive, payload)
        views = self.hearing.views(t)
        if ad is not None and k > 0:
            ad.estimate_heard(t, self.plan.comm_step, poses, self.me, views)
        if not self.is_outer(k):
            return None
        return self.decide(poses, views, self.hearing.received[i], missed)

    def decide(self, poses, views, received, missed=0):
        """The outer step on row i of `views`: the REPORT fields (values, counts, estimate); sets
        `inputs`. `received`: the messages sent to agent i, lost and out of range so far."""
        i, ad = self.i, self.adaptive
        loc = local_cells(views, self.me, self.plan.region, self.plan.density, self.plan.radius)
        view_centroid = loc.centroid[i]
        if ad is None:
            centroid, mass = view_centroid, loc.mass[i]
        else:
            ad.take_cells(loc)
            mass_hat, centroids = ad.estimated_centroids(self.me)
            centroid, mass = centroids[i], mass_hat[i]
        setpoint = centroid if np.all(np.isfinite(centroid)) else poses[i, :2]
        self.inputs = (float(setpoint[0]), float(setpoint[1]),
                       float(mass) if self.plan.mass_input == "cell" else 1.0)
        age = view_ages(views, self.me)[i]
        values = (setpoint[0], setpoint[1], mass, centroid[0], centroid[1], view_centroid[0],
                  view_centroid[1], age)
        counts = tuple(int(c) for c in received) + (int(missed),)
        return tuple(float(v) for v in values), counts, self.estimate()


class BusStep:
    """The agent's side of the decentralised lock-step. Its methods run under the host's lock (the
    host's callbacks call `listed` and `answer`; its own callbacks take the lock)."""

    def __init__(self, plan, host, session, prefix):
        self.local, self.host = LocalStep(plan, host.id), host
        self.team = set(range(plan.n))
        self.wait = float(plan.wait)
        keys = P.keys(prefix)
        self._state_key = keys["state"]
        self._own_key = keys["state"].format(id=host.id)
        self._pub = bus.publisher(session, self._own_key, P.STATE)
        self.listed = {}                # k -> ids in STEP k - 1 (they answer with state k)
        self.inbox = {}                 # k -> {sender: (pose, estimate)}
        self.gone = set()               # agents whose liveliness token went
        self.pending = None             # (k, t, pose, the answer to send when done)
        self.done = (None, None)        # (k, REPORT fields or None) of the last step taken
        self.missing = 0                # STATE messages waited for in vain
        self.repeated = 0               # own STATE messages sent again
        self._state = None              # (k, t, pose, estimate) of the STATE being repeated
        self._expired = False
        self._timer = None
        self._subs = [
            session.declare_subscriber(keys["state"].format(id="*"), bus.callback(self._on_state)),
            session.liveliness().declare_subscriber(keys["agent"].format(id="*"),
                                                    bus.callback(self._on_token), history=True),
        ]

    # ---- hooks of the host (under its lock) ----------------------------------------------------
    def listed_in(self, msg):
        """A STEP k of the master: its agents answer with state k + 1."""
        self.listed[msg.k + 1] = set(int(j) for j in msg.entries["id"])
        if self._state is not None and self._state[0] <= msg.k:
            self._state = None                       # every agent took that step: no more repeats
        for old in [k for k in self.listed if k < msg.k]:
            del self.listed[old]

    def inputs(self):
        return self.local.inputs

    def answer(self, k, t, pose, make):
        """The host's answer of state k (POSE or READY; `make()` encodes it, numbered after the
        REPORT): sent once the step at k is taken."""
        if self.done[0] == k:                        # a repeated STEP or INIT: the same answer again
            self._send(k, self.done[1], make)
            return
        if self.pending is None or self.pending[0] != k:
            self._state = (k, t, pose, self.local.estimate())
            self._put_state()
            if self._timer is not None:
                self._timer.cancel()
            self._timer = self._after(self.wait, self._expire, k)
            self._after(self.wait / _REPEATS, self._repeat, k)
        self.pending = (k, t, pose, make)
        self._try()

    def _put_state(self):
        k, t, pose, estimate = self._state
        self._pub.put(self.host.codec.state(k, self.host.id, t, pose, estimate))

    @staticmethod
    def _after(seconds, function, k):
        timer = threading.Timer(seconds, function, args=(k,))
        timer.daemon = True
        timer.start()
        return timer

    # ---- zenoh callbacks -------------------------------------------------------------------------
    def _on_state(self, sample):
        host = self.host
        if str(sample.key_expr) == self._own_key:
            return                  # its own, delivered during its put (under the host's lock)
        with host._lock:
            if host.exit_code is not None:
                return
            try:
                msg = host.codec.decode(sample.payload.to_bytes())
                if msg.type != P.STATE or msg.sender != msg.id or \
                        str(sample.key_expr) != self._state_key.format(id=msg.id):
                    raise P.ProtocolError(P.MALFORMED, "not a STATE of this agent on its key", msg.type)
                host.codec.check_replay(msg)
            except P.ProtocolError as exc:
                host._drop(exc.type, exc.reason)
                return
            if msg.id == host.id or msg.id not in self.team or msg.estimate.size != self.local.m:
                return
            if self.done[0] is not None and msg.k <= self.done[0]:
                return                               # too late: that step was taken without it
            self.inbox.setdefault(msg.k, {})[msg.id] = (np.asarray(msg.pose), msg.estimate)
            self._try()

    def _on_token(self, sample):
        try:
            agent_id = int(str(sample.key_expr).rsplit("/", 1)[1])
        except ValueError:
            return
        with self.host._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.gone.discard(agent_id)
            else:
                self.gone.add(agent_id)
                self._try()

    def _repeat(self, k):
        """STATE k again until the master's STEP k shows every agent took step k (a queue on the way
        may drop a message under load; the receivers keep one copy)."""
        with self.host._lock:
            if self._state is None or self._state[0] != k or self.host.exit_code is not None:
                return
            self._put_state()
            self.repeated += 1
        self._after(self.wait / _REPEATS, self._repeat, k)

    def _expire(self, k):
        with self.host._lock:
            if self.pending is not None and self.pending[0] == k and self.host.exit_code is None:
                self._expired = True
                self._try()
                self._expired = False

    # ---- the step ------------------------------------------------------------------------------
    def _expected(self, k):
        ids = self.listed.get(k)
        if ids is None:
            ids = self.listed[max(self.listed)] if self.listed else self.team
        return set(ids) - self.gone - {self.host.id}

    def _try(self):
        if self.pending is None:
            return
        k, t, pose, make = self.pending
        got = self.inbox.get(k, {})
        expected = self._expected(k)
        if not expected <= got.keys() and not self._expired:
            return
        missed = sorted(expected - got.keys())
        if missed:
            self.missing += len(missed)
            print(f"hetcov agent {self.host.id}: no STATE of agents {missed} within {self.wait:g} s at "
                  f"state {k}: took the step without them", file=sys.stderr, flush=True)
        heard = {j: got[j] for j in sorted(expected) if j in got}
        self.pending = None
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        for old in [j for j in self.inbox if j <= k]:
            del self.inbox[old]
        try:
            fields = self.local.take(k, t, np.asarray(pose, float), heard, self.missing)
        except Exception as exc:
            self.host._fault(k, f"outer step failed at t={t:.6g}: {type(exc).__name__}: {exc}")
            return
        self.done = (k, fields)
        self._send(k, fields, make)

    def _send(self, k, fields, make):
        host = self.host
        if fields is not None:
            host._publish(host.codec.report(k, host.id, *fields))
        host._publish(make())

    def close(self):
        if self._timer is not None:
            self._timer.cancel()
        for obj in [*self._subs, self._pub]:
            try:
                obj.undeclare()
            except Exception:
                pass
