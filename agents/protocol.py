"""hetcov wire format on the zenoh bus (protocol version 1).

Every message is little-endian binary and starts with the same 20-byte header::

    offset size  field
    0      2     magic     b"hc"
    2      1     version   PROTOCOL_VERSION (1)
    3      1     type      INIT=1, STEP=2, POSE=3, BYE=4, FAULT=5
    4      8     run_id    u64, random per run
    12     8     k         i64, step index (meaning below)

Bodies (doubles are IEEE-754 float64, copied bit for bit; nothing is rounded or converted):

    INIT  master -> agent   <PREFIX>/init/<id>   u32 id, f64 t            initialise the FMU at t,
                                                                           answer POSE with the same k
    STEP  master -> agents  <PREFIX>/step        f64 t, f64 h, u32 count, then count entries
                                                 (u32 id, f64 x_ref, f64 y_ref, f64 mass)
                                                 step k: hold the inputs over [t, t + h]; only the
                                                 listed (live) agents step
    POSE  agent -> master   <PREFIX>/pose/<id>   u32 id, u32 dropped, f64 t, f64 x, y, heading, vx, vy
                                                 state index k (k = 0 right after INIT at t0,
                                                 k + 1 after STEP k); `dropped` counts the messages
                                                 the agent itself discarded
    BYE   master -> agents  <PREFIX>/step        (empty)                   the run is over
    FAULT agent -> master   <PREFIX>/pose/<id>   u32 id, then UTF-8 text   the FMU failed at step k

<PREFIX> is `<key prefix>/<run id as 16 hex digits>` (default key prefix `hetcov`). Presence is
liveliness: the master holds the token <PREFIX>/master, each agent <PREFIX>/agent/<id>.
A message with a wrong magic, version, run id, length or type for its key is *malformed/foreign*; one
whose k is not the step being waited for is *stale*. Both are dropped and counted, never raised.
"""

from dataclasses import dataclass
import struct

import numpy as np

PROTOCOL_VERSION = 1
MAGIC = b"hc"
INIT, STEP, POSE, BYE, FAULT = 1, 2, 3, 4, 5

HEADER = struct.Struct("<2sBBQq")
_INIT = struct.Struct("<Id")
_STEP = struct.Struct("<ddI")
_POSE = struct.Struct("<IIdddddd")
_FAULT = struct.Struct("<I")
_ENTRY = struct.Struct("<Iddd")
_ENTRY_ID = struct.Struct("<I")
STEP_ENTRY = np.dtype([("id", "<u4"), ("x_ref", "<f8"), ("y_ref", "<f8"), ("mass", "<f8")])


class ProtocolError(ValueError):
    """A message that is malformed or belongs to another run; the receiver drops and counts it."""


@dataclass
class Message:
    type: int
    k: int
    id: int = -1
    t: float = 0.0
    h: float = 0.0
    pose: tuple = ()                       # POSE: (x, y, heading, vx, vy)
    dropped: int = 0
    text: str = ""
    raw: bytes = b""                       # STEP: the packed entries
    count: int = 0

    @property
    def entries(self):
        """STEP entries as a structured STEP_ENTRY array."""
        return np.frombuffer(self.raw, dtype=STEP_ENTRY, count=self.count)

    def entry(self, agent_id):
        """(x_ref, y_ref, mass) of one agent in a STEP, or None if it is not listed."""
        raw, size = self.raw, _ENTRY.size
        for offset in range(0, self.count * size, size):
            if _ENTRY_ID.unpack_from(raw, offset)[0] == agent_id:
                return _ENTRY.unpack_from(raw, offset)[1:]
        return None


def _header(kind, run_id, k):
    return HEADER.pack(MAGIC, PROTOCOL_VERSION, kind, run_id, k)


def encode_init(run_id, k, agent_id, t):
    return _header(INIT, run_id, k) + _INIT.pack(agent_id, t)


def encode_step(run_id, k, t, h, ids, setpoints, masses):
    entries = np.empty(len(ids), dtype=STEP_ENTRY)
    entries["id"] = ids
    entries["x_ref"] = np.asarray(setpoints)[:, 0]
    entries["y_ref"] = np.asarray(setpoints)[:, 1]
    entries["mass"] = masses
    return _header(STEP, run_id, k) + _STEP.pack(t, h, len(ids)) + entries.tobytes()


def encode_pose(run_id, k, agent_id, t, pose, dropped=0):
    x, y, heading, vx, vy = (float(v) for v in pose)
    return _header(POSE, run_id, k) + _POSE.pack(agent_id, dropped & 0xFFFFFFFF, t, x, y, heading, vx, vy)


def encode_bye(run_id, k):
    return _header(BYE, run_id, k)


def encode_fault(run_id, k, agent_id, text):
    return _header(FAULT, run_id, k) + _FAULT.pack(agent_id) + text.encode("utf-8", "replace")[:4000]


def decode(buf, run_id):
    """Parse one message of run `run_id`; raise ProtocolError for anything else."""
    buf = bytes(buf)
    if len(buf) < HEADER.size:
        raise ProtocolError("short message")
    magic, version, kind, rid, k = HEADER.unpack_from(buf)
    if magic != MAGIC:
        raise ProtocolError("not a hetcov message")
    if version != PROTOCOL_VERSION:
        raise ProtocolError(f"protocol version {version}, expected {PROTOCOL_VERSION}")
    if rid != run_id:
        raise ProtocolError("message of another run")
    body = memoryview(buf)[HEADER.size:]
    if kind == INIT:
        _exact(body, _INIT.size)
        agent_id, t = _INIT.unpack(body)
        return Message(INIT, k, id=agent_id, t=t)
    if kind == STEP:
        if len(body) < _STEP.size:
            raise ProtocolError("short STEP")
        t, h, count = _STEP.unpack_from(body)
        _exact(body, _STEP.size + count * STEP_ENTRY.itemsize)
        return Message(STEP, k, t=t, h=h, raw=bytes(body[_STEP.size:]), count=count)
    if kind == POSE:
        _exact(body, _POSE.size)
        agent_id, dropped, t, *pose = _POSE.unpack(body)
        return Message(POSE, k, id=agent_id, t=t, pose=tuple(pose), dropped=dropped)
    if kind == BYE:
        _exact(body, 0)
        return Message(BYE, k)
    if kind == FAULT:
        if len(body) < _FAULT.size:
            raise ProtocolError("short FAULT")
        (agent_id,) = _FAULT.unpack_from(body)
        return Message(FAULT, k, id=agent_id, text=bytes(body[_FAULT.size:]).decode("utf-8", "replace"))
    raise ProtocolError(f"unknown message type {kind}")


def _exact(body, size):
    if len(body) != size:
        raise ProtocolError(f"body of {len(body)} bytes, expected {size}")


def run_prefix(key_prefix, run_id):
    return f"{key_prefix}/{run_id:016x}"


def keys(prefix):
    """The key expressions of one run, given its run prefix."""
    return {
        "master": f"{prefix}/master",
        "agent": f"{prefix}/agent/{{id}}",
        "init": f"{prefix}/init/{{id}}",
        "step": f"{prefix}/step",
        "pose": f"{prefix}/pose/{{id}}",
    }
