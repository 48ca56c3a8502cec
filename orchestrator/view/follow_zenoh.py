"""Following a distributed run on its zenoh bus: a read-only subscriber of the run's keys.

It connects as a zenoh client to the endpoint in the run's bus.json and subscribes to
`<prefix>/pose/*` (each agent's state after every step) and `<prefix>/step` (the master's setpoints
for every live agent). STEP k is sent once every live agent's pose of state k is in, so with STEP k
the subscriber has the whole frame k: the poses of state k, the setpoints of step k and the live set
(the agents the STEP lists). Messages from different senders may arrive in either order: a frame
whose poses are not all in yet waits for them. The subscriber publishes nothing and declares no
liveliness token: the run does not know it is watched. The costs come from the run directory's outer.csv (sources.FileFollower).

Every payload goes through `message_decoder`: with the run's key (given, or the key file bus.json
names) it is authenticated and checked against replay like every other receiver's.
"""

import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from hetcov.agents import bus, keys as K, protocol as P
from hetcov.errors import HetcovError

from .sources import read_bus

_KEEP_STATES = 3          # poses kept per agent: states k-2..k (the STEP of k may trail the pose)


def message_decoder(run_id, key=None):
    """decode(payload) -> protocol.Message of this run; raises protocol.ProtocolError for anything
    else. With a run key every message is authenticated and its sender's counter checked, as the
    master and the agents check theirs. Safe to call from zenoh's threads."""
    codec, lock = P.Codec(run_id, P.MASTER, key), threading.Lock()

    def decode(payload):
        msg = codec.decode(payload)
        with lock:
            codec.check_replay(msg)
        return msg

    return decode


def run_key(info, bus_file, key=None):
    """The key to check the run's messages with: the one given, else the key file bus.json names
    (readable on the master's machine by its user); None for a run without authentication."""
    if key is not None or not info.get("auth"):
        return key
    if info.get("key_file"):
        try:
            return K.read_key_file(info["key_file"])
        except HetcovError as exc:
            raise HetcovError(f"{bus_file}: the run's messages are authenticated and its key file "
                              f"cannot be used ({exc}); give --key-file FILE") from None
    raise HetcovError(f"{bus_file}: the run's messages are authenticated; give --key-file FILE (the run key)")


class ZenohFeed:
    """The latest complete frame of a distributed run, for sources.Pump (same interface as
    sources.MasterFeed: `latest`, `take_rows()`)."""

    def __init__(self, bus_file, scene, key=None, zenoh_config=None, wait=3.0):
        info = read_bus(bus_file)
        self.scene = scene
        self.run_id = int(info["run_id"], 16)
        self.prefix = info["key_prefix"]
        self.decode = message_decoder(self.run_id, run_key(info, bus_file, key))
        n = len(scene.ids)
        self.index = {int(i): j for j, i in enumerate(scene.ids)}
        self.poses = np.full((n, 5), np.nan)
        self.setpoints = np.full((n, 2), np.nan)
        self.recent = [dict() for _ in range(n)]
        self.reported = {}                 # row -> (x_ref, y_ref) a decentralised agent reported
        self.latest = None
        self.dropped = 0
        self.incomplete = 0               # frames given up because a pose never arrived
        self._waiting = None              # (k, t, alive, ids whose pose of state k is missing)
        self.ended = threading.Event()
        self._gen = None
        self._lock = threading.Lock()
        endpoints = info.get("endpoints") or [info["endpoint"]]
        config = bus.make_config("client", connect=endpoints, config_file=zenoh_config)
        where = ", ".join(endpoints)
        deadline = time.monotonic() + wait
        while True:
            try:
                self.session = bus.open_session(config, f"viewer: cannot reach the run's bus at {where}")
                break
            except HetcovError:
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.3)
        keys = P.keys(self.prefix)
        self._subs = [
            self.session.declare_subscriber(keys["pose"].format(id="*"), bus.callback(self._on_pose)),
            self.session.declare_subscriber(keys["poses"].format(sender="*"), bus.callback(self._on_poses)),
            self.session.declare_subscriber(keys["step"], bus.callback(self._on_step)),
            self.session.liveliness().declare_subscriber(keys["master"], bus.callback(self._on_master),
                                                         history=True),
        ]

    def take_rows(self):
        return []

    # zenoh's threads: short, no I/O
    def _on_pose(self, sample):
        try:
            msg = self.decode(sample.payload.to_bytes())
            i = self.index[msg.id]
        except (P.ProtocolError, KeyError):
            self.dropped += 1
            return
        if msg.type == P.REPORT:                # a decentralised agent's own setpoint of state k
            with self._lock:
                self.reported[i] = msg.values[:2]
            return
        if msg.type != P.POSE:
            return
        with self._lock:
            self._pose(i, msg.k, msg.pose)

    def _on_poses(self, sample):
        """The POSES of a process hosting several agents: each entry as that agent's POSE."""
        try:
            msg = self.decode(sample.payload.to_bytes())
        except P.ProtocolError:
            self.dropped += 1
            return
        if msg.type != P.POSES:
            return
        entries = msg.entries
        with self._lock:
            for agent_id, pose in zip(entries["id"].tolist(), entries["pose"].tolist()):
                i = self.index.get(agent_id)
                if i is None:
                    self.dropped += 1
                else:
                    self._pose(i, msg.k, tuple(pose))

    def _pose(self, i, k, pose):
        recent = self.recent[i]
        recent[k] = pose
        if len(recent) > _KEEP_STATES:
            del recent[min(recent)]
        waiting = self._waiting
        if waiting is not None and k == waiting[0] and i in waiting[3]:
            self.poses[i] = pose
            waiting[3].discard(i)
            if not waiting[3]:
                self._publish()

    def _on_step(self, sample):
        try:
            msg = self.decode(sample.payload.to_bytes())
        except P.ProtocolError:
            self.dropped += 1
            return
        if msg.type == P.BYE:
            self.ended.set()
            return
        if msg.type != P.STEP:
            return
        entries = msg.entries
        alive = np.zeros(len(self.index), bool)
        with self._lock:
            if self._waiting is not None:
                self.incomplete += 1           # a pose of the previous state never came
            missing = set()
            for agent_id, x_ref, y_ref in zip(entries["id"].tolist(), entries["x_ref"], entries["y_ref"]):
                i = self.index.get(agent_id)
                if i is None:
                    continue
                alive[i] = True
                if np.isnan(x_ref) and i in self.reported:     # the master sends none: the agent's
                    x_ref, y_ref = self.reported[i]
                self.setpoints[i] = (x_ref, y_ref)
                pose = self.recent[i].get(msg.k)
                if pose is None:
                    missing.add(i)             # its pose of state k is still on its way
                else:
                    self.poses[i] = pose
            for i in np.flatnonzero(~alive):   # not stepped: its last pose, as the master keeps it
                states = [state for state in self.recent[i] if state <= msg.k]
                if states:
                    self.poses[i] = self.recent[i][max(states)]
            self._waiting = (msg.k, msg.t, alive, missing)
            if not missing:
                self._publish()

    def _publish(self):
        """Frame k is complete: hand it to the pump (under the lock)."""
        k, t, alive, _ = self._waiting
        self._waiting = None
        poses = self.poses.copy()
        if self._gen is None or k % self.scene.outer_every == 0:
            self._gen = (k, poses[:, :2].copy(), alive.copy())
        self.latest = (k, t, poses, self.setpoints.copy(), alive, self._gen, None, time.time())

    def _on_master(self, sample):
        if sample.kind == zenoh.SampleKind.DELETE:
            self.ended.set()

    def close(self):
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:
                pass
        try:
            self.session.close()
        except Exception:
            pass
