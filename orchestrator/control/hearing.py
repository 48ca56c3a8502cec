"""What every agent knows of the others: its own pose now, and the latest message it heard from each
other agent over links with delay, jitter, loss and a range (the `network` section).

Every agent sends one message a communication step (its pose, and in adaptive runs its estimate).
The message from j sent at step k reaches i at t_k + delay + jitter u, unless it is lost (u' < loss)
or i is farther than `range` from j when it is sent; u, u' are uniform draws of a counter-based
generator keyed by (seed, sender, receiver, step, stream), so any process that knows the key draws
the same numbers (`draws`). A receiver keeps the newest message of each sender (by send time; an
older one arriving late is ignored) and forgets a sender whose newest message is older than `max_age`.

`Perfect` is the network of the centralised master: everyone hears everyone at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_M1, _M2, _M3 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)


def _mix(x):
    """SplitMix64's finaliser (Steele, Lea and Flood 2014) on uint64 arrays."""
    x = x + _M1
    x = (x ^ (x >> np.uint64(30))) * _M2
    x = (x ^ (x >> np.uint64(27))) * _M3
    return x ^ (x >> np.uint64(31))


def draws(seed, sender, receiver, step, stream):
    """Uniform numbers in [0, 1), one per broadcast element of the integer keys."""
    parts = np.broadcast_arrays(*(np.asarray(v, dtype=np.int64) for v in (seed, sender, receiver, step,
                                                                           stream)))
    x = np.zeros(parts[0].shape, dtype=np.uint64)
    with np.errstate(over="ignore"):
        for p in parts:
            x = _mix(x ^ p.astype(np.uint64))
    return (x >> np.uint64(11)).astype(np.float64) * 2.0 ** -53


@dataclass
class Views:
    """Row i is what agent i knows at time t: known[i, j], the pose points[i, j] (x, y), the age
    t - send time of that pose, and the payload (estimate) it carried."""
    known: np.ndarray       # (n, n) bool; known[i, i] for every live agent
    points: np.ndarray      # (n, n, 2)
    age: np.ndarray         # (n, n), inf where unknown
    payload: np.ndarray | None = None   # (n, n, m)
    shared: bool = False    # every live agent's row is the same (a perfect network)


class Perfect:
    """Every live agent knows every live agent's pose and payload now."""

    def send(self, k, t, poses, alive, payload=None):
        self.poses, self.alive = np.asarray(poses, float), np.asarray(alive, bool)
        self.payload = None if payload is None else np.asarray(payload, float).copy()

    def views(self, t):
        n = len(self.alive)
        points = np.broadcast_to(self.poses[None, :, :2], (n, n, 2))
        if self.alive.all():        # read-only views of one row: no n x n arrays for large teams
            known, age = np.broadcast_to(True, (n, n)), np.broadcast_to(0.0, (n, n))
        else:
            known = self.alive[:, None] & self.alive[None, :]
            age = np.where(known, 0.0, np.inf)
        payload = None if self.payload is None else np.broadcast_to(self.payload[None],
                                                                    (n,) + self.payload.shape)
        return Views(known, points, age, payload, shared=True)


class Network:
    """Messages between n agents with the network section's delay, jitter, loss, range, max_age, seed."""

    def __init__(self, n, section):
        self.n = int(n)
        self.delay, self.jitter = float(section.delay), float(section.jitter)
        self.loss, self.seed = float(section.loss), int(section.seed)
        self.range = None if section.range is None else float(section.range)
        self.max_age = float(section.max_age)
        self.sent = np.full((self.n, self.n), -np.inf)        # send time of the newest message held
        self.points = np.zeros((self.n, self.n, 2))
        self.payload = None
        self.pending = []                                     # (t, arrival (n, n), poses, payload)
        self.messages = {"sent": 0, "lost": 0, "out_of_range": 0}
        self.received = np.zeros((self.n, 3), dtype=np.int64)  # per receiver: sent to it, lost, out of range

    def send(self, k, t, poses, alive, payload=None):
        """Every live agent's message of step k (time t); the receivers' draws decide its fate."""
        n = self.n
        alive = np.asarray(alive, bool)
        recv, send = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        arrival = t + self.delay + self.jitter * draws(self.seed, send, recv, k, 1)
        lost = draws(self.seed, send, recv, k, 0) < self.loss
        far = np.zeros((n, n), bool)
        if self.range is not None:
            p = np.asarray(poses, float)[:, :2]
            far = np.linalg.norm(p[:, None] - p[None], axis=-1) > self.range
        links = alive[:, None] & alive[None, :] & ~np.eye(n, dtype=bool)
        self.messages["sent"] += int(links.sum())
        self.messages["lost"] += int((links & lost).sum())
        self.messages["out_of_range"] += int((links & ~lost & far).sum())
        self.received += np.stack([links.sum(axis=1), (links & lost).sum(axis=1),
                                   (links & ~lost & far).sum(axis=1)], axis=1)
        arrival = np.where(links & ~lost & ~far, arrival, np.inf)
        arrival[np.diag_indices(n)] = np.where(alive, t, np.inf)   # an agent knows its own pose now
        if payload is not None and self.payload is None:
            self.payload = np.zeros((n, n) + np.shape(payload)[1:])
        self.pending.append((float(t), arrival, np.asarray(poses, float)[:, :2].copy(),
                             None if payload is None else np.asarray(payload, float).copy()))

    def views(self, t):
        slack = 1e-9 * max(1.0, abs(t))
        keep = []
        for sent_t, arrival, pts, payload in self.pending:
            here = (arrival <= t + slack) & (sent_t > self.sent)
            if here.any():
                self.sent[here] = sent_t
                self.points[here] = np.broadcast_to(pts[None], (self.n, self.n, 2))[here]
                if payload is not None:
                    self.payload[here] = np.broadcast_to(payload[None], self.payload.shape)[here]
            if np.any(np.isfinite(arrival) & (arrival > t + slack)):
                keep.append((sent_t, arrival, pts, payload))
        self.pending = keep
        age = t - self.sent
        known = age <= self.max_age + slack
        return Views(known, self.points.copy(), np.where(known, age, np.inf),
                     None if self.payload is None else self.payload.copy())


MASTER = -1     # the master's id in the draws of the links to and from it


class Links:
    """Messages on n one-way links, link i from senders[i] to receivers[i], with the network section's
    delay, jitter, loss and max_age (no range: the master has no position). The receiver of a link
    keeps the newest message by send time and forgets it after max_age. The draws are those of
    `Network` keyed by (seed, sender, receiver, step, stream), with MASTER for the master."""

    def __init__(self, senders, receivers, section):
        self.senders = np.asarray(senders, dtype=np.int64)
        self.receivers = np.asarray(receivers, dtype=np.int64)
        self.n = len(self.senders)
        self.delay, self.jitter = float(section.delay), float(section.jitter)
        self.loss, self.seed = float(section.loss), int(section.seed)
        self.max_age = float(section.max_age)
        self.sent = np.full(self.n, -np.inf)
        self.values = None
        self.pending = []                                     # (t, arrival (n,), values (n, m))
        self.messages = {"sent": 0, "lost": 0, "out_of_range": 0}     # the keys of Network's

    def send(self, k, t, values, active):
        """The messages of step k (time t) on the `active` links; the draws decide their fate."""
        values = np.asarray(values, float).reshape(self.n, -1)
        active = np.asarray(active, bool)
        if self.values is None:
            self.values = np.zeros_like(values)
        lost = draws(self.seed, self.senders, self.receivers, k, 0) < self.loss
        arrival = t + self.delay + self.jitter * draws(self.seed, self.senders, self.receivers, k, 1)
        self.messages["sent"] += int(active.sum())
        self.messages["lost"] += int((active & lost).sum())
        self.pending.append((float(t), np.where(active & ~lost, arrival, np.inf), values.copy()))

    def receive(self, t):
        """(known (n,), values (n, m), age (n,)): what the receivers hold at time t."""
        slack = 1e-9 * max(1.0, abs(t))
        keep = []
        for sent_t, arrival, values in self.pending:
            here = (arrival <= t + slack) & (sent_t > self.sent)
            self.sent[here] = sent_t
            self.values[here] = values[here]
            if np.any(np.isfinite(arrival) & (arrival > t + slack)):
                keep.append((sent_t, arrival, values))
        self.pending = keep
        age = t - self.sent
        known = age <= self.max_age + slack
        values = np.zeros((self.n, 0)) if self.values is None else self.values.copy()
        return known, values, np.where(known, age, np.inf)
