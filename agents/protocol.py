"""hetcov wire format on the zenoh bus (protocol version 2).

Every message is little-endian binary: a 36-byte header, a body, and (in an authenticated run) a
16-byte tag::

    offset size  field
    0      2     magic     b"hc"
    2      1     version   PROTOCOL_VERSION (2)
    3      1     type      INIT=1 STEP=2 POSE=3 BYE=4 FAULT=5 READY=6 REFUSE=7 HELLO=8 POSES=9
                           STATE=10 REPORT=11 (decentralised runs) TIMED=12 START=13 (paced teams)
    4      1     flags     bit 0: SIGNED (the message ends with a 16-byte tag)
    5      3     reserved  zero
    8      4     sender    u32: the agent's id, MASTER (0xFFFFFFFF) for the master, HOST | the
                           smallest id hosted for a process hosting several agents (POSES)
    12     8     run_id    u64, random per run
    20     8     k         i64, step or state index (meaning below)
    28     8     seq       u64, the sender's message counter: strictly increasing per sender
                           (it starts at the sender's clock in ns, so a restarted sender goes on above)
    ...          body
    end-16 16    tag       keyed BLAKE2b-128(run key, header + body) (SIGNED only)

Bodies (doubles are IEEE-754 float64, copied bit for bit; nothing is rounded or converted):

    INIT   master -> agent   <P>/to/<id>   u32 id, f64 t, u32 n, n bytes of JSON: the run's
                                           identity of this agent (agents/identity.py)
                                           initialise the FMU at t as state k, answer READY
    STEP   master -> agents  <P>/step      f64 t, f64 h, u32 count, then count entries
                                           (u32 id, f64 x_ref, f64 y_ref, f64 mass): step k, inputs
                                           held over [t, t + h]; only listed (live) agents step.
                                           Repeated on <P>/to/<id> to an agent that has not answered.
    POSE   agent -> master   <P>/pose/<id> u32 id, 4 x u32 dropped (STEP, INIT, BYE, other), f64 t,
                                           f64 x, y, heading, vx, vy: state k (k + 1 after STEP k)
    READY  agent -> master   <P>/pose/<id> the POSE body, then the 32-byte sha256 of the identity the
                                           agent runs: the answer to INIT (state k of the INIT)
    REFUSE agent -> master   <P>/pose/<id> u32 id, UTF-8 text: its identity is not the run's (what differs)
    HELLO  agent -> master   <P>/pose/<id> u32 id: not in the run (the master dropped it at step k:
                                           a STEP did not list it) and asking to join again; repeated
                                           every second until INIT
    FAULT  agent -> master   <P>/pose/<id> u32 id, UTF-8 text: the FMU failed at step k
    BYE    master -> agents  <P>/step      (empty): the run is over
    POSES  host -> master    <P>/poses/<sender>  u32 count, then count POSE bodies (u32 id, 4 x u32
                                           dropped, f64 t, 5 x f64 pose): the answers of the agents of
                                           one process to one STEP, state k, signed once; each entry
                                           counts as that agent's POSE (a repeated STEP on an agent's
                                           own key is answered by that agent's own POSE)
    STATE  agent -> agents   <P>/state/<id> u32 id, f64 t, f64 x, y, heading, vx, vy, u32 m, m x f64:
                                           what a decentralised agent tells the others at state k
                                           (its pose and, in adaptive runs, its estimate a_hat_i
                                           before its estimator's step at t; m = 0 otherwise)
    REPORT agent -> master   <P>/pose/<id> u32 id, f64 x_ref, y_ref, mass, centroid x, y, view
                                           centroid x, y, pose age, 4 x u64 messages (sent to it,
                                           lost, out of range, and the STATE messages it waited for
                                           in vain, so far), u32 m, m x f64 a_hat_i: the
                                           outer step a decentralised agent took at state k, sent
                                           just before its POSE or READY of state k (for the record)
    TIMED  agent -> all      <P>/state/<id> u32 id, f64 t, f64 sent, f64 x, y, heading, vx, vy: the
                                           STATE of a paced team (timing.pace): its pose at state k
                                           (time t) and the wall-clock time it was sent (Unix s);
                                           the master records the latest it heard of every agent
    START  master -> agents  <P>/step      f64 t0: a paced team's wall-clock start (Unix s); state
                                           k is due at t0 + k h / pace. Repeated until every agent
                                           is heard

<P> is `<key prefix>/<run id as 16 hex digits>` (default key prefix `hetcov`). Presence is zenoh
liveliness: the master holds the token <P>/master, each agent <P>/agent/<id>.

Receivers drop and count, never raise on: malformed messages (short, wrong length, unknown type,
a type that does not belong on its key), foreign ones (another magic, version or run), unsigned or
wrongly signed ones in an authenticated run (signed ones where the receiver has no key), replays (a counter not above the sender's last), and
stale ones (a k that is not the one being waited for, or an answer that came twice). Adding a
message type: a new number, its body, its QoS row below; old receivers drop it as unknown. A change
to an existing layout is a new PROTOCOL_VERSION.

Quality of service, one row per message type (QOS; applied by agents/bus.py):

    type    reliability  congestion  priority          express
    STEP    reliable     drop        interactive_high  yes    one message per step, fanned out by a
                                                              router to every agent: a stalled or dead
                                                              agent link must never hold back the
                                                              others (block would stall the router's
                                                              forwarding for everyone, up to 5 s); the
                                                              master repeats STEP to an agent that
                                                              has not answered after timeout / 4
    INIT    reliable     drop        interactive_high  no     on an agent's own key, as are the STEPs
                                                              repeated to it: the repeats of one step
                                                              to many agents go out together, and
                                                              batched they share a zenoh batch (one
                                                              express batch each overflowed the queue
                                                              under load, and the repeats were lost);
                                                              repeated until answered
    POSE    reliable     drop        interactive_high  no     N agents answer at once and a router
    READY                                                     queues them toward the master: batched,
    HELLO
                                                              they fit in one zenoh batch (express
                                                              takes one of only two queued batches per
                                                              message and drops the rest after 1 ms:
                                                              that lost agents through routers); a
                                                              lost answer is asked for again by the
                                                              repeated STEP; drop, because a slow
                                                              viewer of the poses must not stall them
    FAULT   reliable     block       interactive_high  yes    once, just before the agent exits
    REFUSE
    BYE     reliable     block       interactive_high  yes    once, at the end
    POSES   reliable     drop        interactive_high  no     as POSE: every host answers at once;
                                                              one message of up to 68 bytes an agent
                                                              (zenoh fragments one above its batch
                                                              size); a lost one is asked for again by
                                                              the STEP repeated to each of its agents
    STATE   reliable     drop        interactive_high  no     every agent at once, like POSE
    REPORT  reliable     drop        interactive_high  no     on the POSE publisher: in order before it
    TIMED   reliable     drop        interactive_high  no     the latest counts; a dropped one is replaced
    START   reliable     drop        interactive_high  yes    repeated until every agent is heard

One priority for every type keeps a sender's messages in order on each link (zenoh orders per
priority); interactive_high puts the lock-step ahead of default-priority traffic sharing the router.
"""

import hashlib
import hmac
import struct
import time
from dataclasses import dataclass

import numpy as np

PROTOCOL_VERSION = 2
MAGIC = b"hc"
INIT, STEP, POSE, BYE, FAULT, READY, REFUSE, HELLO, POSES = 1, 2, 3, 4, 5, 6, 7, 8, 9
STATE, REPORT = 10, 11
TIMED, START = 12, 13
NAMES = {INIT: "INIT", STEP: "STEP", POSE: "POSE", BYE: "BYE", FAULT: "FAULT", READY: "READY",
         REFUSE: "REFUSE", HELLO: "HELLO", POSES: "POSES", STATE: "STATE", REPORT: "REPORT",
         TIMED: "TIMED", START: "START"}
MASTER = 0xFFFFFFFF
HOST = 0x80000000                      # sender bit of a process hosting several agents
SIGNED = 0x01
TAG_SIZE = 16
KEY_SIZE = 32

# drop reasons, as counted in the statistics
MALFORMED, FOREIGN, UNSIGNED, BAD_SIGNATURE, REPLAYED, STALE, NO_KEY = (
    "malformed", "foreign", "unsigned", "bad signature", "replayed", "stale", "signed, no key here")
# the agents report their drops in POSE by these types, in this order
AGENT_DROP_TYPES = ("STEP", "INIT", "BYE", "other")

QOS = {
    STEP: ("reliable", "drop", "interactive_high", True),
    INIT: ("reliable", "drop", "interactive_high", False),
    POSE: ("reliable", "drop", "interactive_high", False),
    READY: ("reliable", "drop", "interactive_high", False),
    HELLO: ("reliable", "drop", "interactive_high", False),
    FAULT: ("reliable", "block", "interactive_high", True),
    REFUSE: ("reliable", "block", "interactive_high", True),
    BYE: ("reliable", "block", "interactive_high", True),
    POSES: ("reliable", "drop", "interactive_high", False),
    STATE: ("reliable", "drop", "interactive_high", False),
    REPORT: ("reliable", "drop", "interactive_high", False),
    TIMED: ("reliable", "drop", "interactive_high", False),
    START: ("reliable", "drop", "interactive_high", True),
}

HEADER = struct.Struct("<2sBBB3xIQqQ")
_INIT = struct.Struct("<IdI")
_STEP = struct.Struct("<ddI")
_POSE = struct.Struct("<I4Id5d")
_DIGEST = 32
_ID = struct.Struct("<I")
_ENTRY = struct.Struct("<Iddd")
_STATE = struct.Struct("<Id5dI")
_REPORT = struct.Struct("<I8d4QI")
_TIMED = struct.Struct("<Idd5d")
_START = struct.Struct("<d")
_F64 = np.dtype("<f8")
STEP_ENTRY = np.dtype([("id", "<u4"), ("x_ref", "<f8"), ("y_ref", "<f8"), ("mass", "<f8")])
POSE_ENTRY = np.dtype([("id", "<u4"), ("dropped", "<u4", (4,)), ("t", "<f8"), ("pose", "<f8", (5,))])
_COUNT = struct.Struct("<I")
_INDEXED = 16                          # a STEP of more entries is looked up through an index
MAX_TEXT = 4000


class ProtocolError(ValueError):
    """A message the receiver drops and counts: `reason` is one of the drop reasons, `type` the
    message type when the header could be read (else None)."""

    def __init__(self, reason, text="", type=None):
        super().__init__(f"{reason}: {text}" if text else reason)
        self.reason, self.type = reason, type


@dataclass
class Message:
    type: int
    k: int
    sender: int = MASTER
    seq: int = 0
    id: int = -1
    t: float = 0.0
    h: float = 0.0
    sent: float = 0.0                      # TIMED: the wall-clock time it was sent (Unix s)
    pose: tuple = ()                       # POSE, READY: (x, y, heading, vx, vy)
    dropped: tuple = (0, 0, 0, 0)          # POSE, READY: the agent's drops by AGENT_DROP_TYPES
    digest: bytes = b""                    # READY: sha256 of the identity the agent runs
    identity: bytes = b""                  # INIT: the run's identity of the agent (JSON)
    text: str = ""                         # FAULT, REFUSE
    raw: bytes = b""                       # STEP, POSES: the packed entries
    count: int = 0
    _index: dict | None = None
    values: tuple = ()                     # REPORT: x_ref, y_ref, mass, centroid, view centroid, pose age
    counts: tuple = ()                     # REPORT: messages sent to the agent, lost, out of range, missed
    estimate: np.ndarray | None = None     # STATE: a_hat_j sent; REPORT: a_hat_i after the step

    @property
    def name(self):
        return NAMES.get(self.type, str(self.type))

    @property
    def entries(self):
        """STEP entries as a structured STEP_ENTRY array, POSES entries as a POSE_ENTRY array."""
        return np.frombuffer(self.raw, dtype=POSE_ENTRY if self.type == POSES else STEP_ENTRY,
                             count=self.count)

    def entry(self, agent_id):
        """(x_ref, y_ref, mass) of one agent in a STEP, or None if it is not listed. (A byte search
        for the id at entry boundaries: the cheapest lookup for one agent, once per step; a process
        hosting many agents looks them up in an index built once per message.)"""
        if self.count > _INDEXED:
            if self._index is None:
                e = self.entries
                self._index = dict(zip(e["id"].tolist(),
                                       zip(e["x_ref"].tolist(), e["y_ref"].tolist(), e["mass"].tolist())))
            return self._index.get(agent_id)
        raw, needle, size = self.raw, _ID.pack(agent_id), _ENTRY.size
        at = raw.find(needle)
        while at >= 0:
            if at % size == 0:
                return _ENTRY.unpack_from(raw, at)[1:]
            at = raw.find(needle, at + 1)
        return None


def type_name(kind):
    return NAMES.get(kind, "other")


class Codec:
    """Encodes the messages of one sender of one run (numbered, signed when a key is given) and
    checks the messages it receives: signature, counter, layout. Not thread-safe for encoding;
    `decode` keeps the per-sender counters under the caller's lock (see `check_replay`)."""

    def __init__(self, run_id, sender, key=None):
        self.run_id, self.sender = run_id, sender
        if key is not None and len(key) != KEY_SIZE:
            raise ValueError(f"run key of {len(key)} bytes, expected {KEY_SIZE}")
        self.key = key
        self._seq = time.time_ns()
        self._last = {}                # sender -> highest counter accepted

    @property
    def signed(self):
        return self.key is not None

    # ---- encoding ------------------------------------------------------------------------------
    def _wrap(self, kind, k, body):
        self._seq += 1
        flags = SIGNED if self.key is not None else 0
        buf = HEADER.pack(MAGIC, PROTOCOL_VERSION, kind, flags, self.sender, self.run_id, k, self._seq) + body
        if self.key is not None:
            buf += self._tag(buf)
        return buf

    def _tag(self, data):
        return hashlib.blake2b(data, key=self.key, digest_size=TAG_SIZE).digest()

    def init(self, k, agent_id, t, identity):
        return self._wrap(INIT, k, _INIT.pack(agent_id, t, len(identity)) + identity)

    def step(self, k, t, h, ids, setpoints, masses):
        return self.step_entries(k, t, h, step_entries(ids, setpoints, masses), len(ids))

    def step_entries(self, k, t, h, raw, count):
        """A STEP from packed entries (`step_entries`): a repeat is numbered and signed afresh."""
        return self._wrap(STEP, k, _STEP.pack(t, h, count) + raw)

    def pose(self, k, agent_id, t, pose, dropped=(0, 0, 0, 0)):
        return self._wrap(POSE, k, _POSE.pack(agent_id, *_u32s(dropped), t, *pose))

    def ready(self, k, agent_id, t, pose, digest, dropped=(0, 0, 0, 0)):
        if len(digest) != _DIGEST:
            raise ValueError("identity digest must be 32 bytes")
        return self._wrap(READY, k, _POSE.pack(agent_id, *_u32s(dropped), t, *pose) + digest)

    def poses(self, k, entries):
        """POSES: the answers of several agents (a POSE_ENTRY array) to STEP k - 1, as state k."""
        return self._wrap(POSES, k, _COUNT.pack(len(entries)) + entries.tobytes())

    def hello(self, k, agent_id):
        return self._wrap(HELLO, k, _ID.pack(agent_id))

    def state(self, k, agent_id, t, pose, estimate=()):
        est = np.asarray(estimate, dtype=_F64).ravel()
        return self._wrap(STATE, k, _STATE.pack(agent_id, t, *pose, est.size) + est.tobytes())

    def report(self, k, agent_id, values, counts, estimate=()):
        est = np.asarray(estimate, dtype=_F64).ravel()
        return self._wrap(REPORT, k, _REPORT.pack(agent_id, *values, *counts, est.size) + est.tobytes())

    def timed(self, k, agent_id, t, sent, pose):
        return self._wrap(TIMED, k, _TIMED.pack(agent_id, t, sent, *pose))

    def start(self, t0):
        return self._wrap(START, 0, _START.pack(t0))

    def bye(self, k):
        return self._wrap(BYE, k, b"")

    def fault(self, k, agent_id, text):
        return self._wrap(FAULT, k, _ID.pack(agent_id) + text.encode("utf-8", "replace")[:MAX_TEXT])

    def refuse(self, k, agent_id, text):
        return self._wrap(REFUSE, k, _ID.pack(agent_id) + text.encode("utf-8", "replace")[:MAX_TEXT])

    # ---- decoding ------------------------------------------------------------------------------
    def decode(self, buf):
        """Parse and authenticate one message of this run; raise ProtocolError for anything else.
        The sender's counter is checked (`check_replay`) in authenticated runs only: without a key
        anybody can write any counter, and a forged high one would shut the real sender out."""
        buf = bytes(buf)
        if len(buf) < HEADER.size:
            raise ProtocolError(MALFORMED, "short message")
        magic, version, kind, flags, sender, rid, k, seq = HEADER.unpack_from(buf)
        if magic != MAGIC:
            raise ProtocolError(FOREIGN, "not a hetcov message")
        if version != PROTOCOL_VERSION:
            raise ProtocolError(FOREIGN, f"protocol version {version}, expected {PROTOCOL_VERSION}", kind)
        if rid != self.run_id:
            raise ProtocolError(FOREIGN, "message of another run", kind)
        end = len(buf)
        if self.key is not None:
            if not flags & SIGNED:
                raise ProtocolError(UNSIGNED, "", kind)
            end -= TAG_SIZE
            if end < HEADER.size or not hmac.compare_digest(self._tag(buf[:end]), buf[end:]):
                raise ProtocolError(BAD_SIGNATURE, "", kind)
        elif flags & SIGNED:
            raise ProtocolError(NO_KEY, "", kind)
        msg = _body(kind, k, memoryview(buf)[HEADER.size:end])
        msg.sender, msg.seq = sender, seq
        return msg

    def check_replay(self, msg):
        """Accept the message's counter (raise ProtocolError REPLAYED if it is not above the last
        one of its sender). Call once a message passed every other check."""
        if self.key is None:
            return
        last = self._last.get(msg.sender)
        if last is not None and msg.seq <= last:
            raise ProtocolError(REPLAYED, "", msg.type)
        self._last[msg.sender] = msg.seq


def step_entries(ids, setpoints, masses):
    """The packed STEP entries (STEP_ENTRY) of the listed agents."""
    entries = np.empty(len(ids), dtype=STEP_ENTRY)
    entries["id"] = ids
    entries["x_ref"] = np.asarray(setpoints)[:, 0]
    entries["y_ref"] = np.asarray(setpoints)[:, 1]
    entries["mass"] = masses
    return entries.tobytes()


def is_signed(buf):
    """Whether a message of ours says it carries a tag (for telling the user a key is needed)."""
    return len(buf) >= HEADER.size and buf[:2] == MAGIC and bool(buf[4] & SIGNED)


def _u32s(values):
    return [min(int(v), 0xFFFFFFFF) for v in values]


def _body(kind, k, body):
    if kind == INIT:
        if len(body) < _INIT.size:
            raise ProtocolError(MALFORMED, "short INIT", kind)
        agent_id, t, n = _INIT.unpack_from(body)
        _exact(body, _INIT.size + n, kind)
        return Message(INIT, k, id=agent_id, t=t, identity=bytes(body[_INIT.size:]))
    if kind == STEP:
        if len(body) < _STEP.size:
            raise ProtocolError(MALFORMED, "short STEP", kind)
        t, h, count = _STEP.unpack_from(body)
        _exact(body, _STEP.size + count * STEP_ENTRY.itemsize, kind)
        return Message(STEP, k, t=t, h=h, raw=bytes(body[_STEP.size:]), count=count)
    if kind in (POSE, READY):
        _exact(body, _POSE.size + (_DIGEST if kind == READY else 0), kind)
        agent_id, d0, d1, d2, d3, t, *pose = _POSE.unpack_from(body)
        return Message(kind, k, id=agent_id, t=t, pose=tuple(pose), dropped=(d0, d1, d2, d3),
                       digest=bytes(body[_POSE.size:]))
    if kind == POSES:
        if len(body) < _COUNT.size:
            raise ProtocolError(MALFORMED, "short POSES", kind)
        (count,) = _COUNT.unpack_from(body)
        _exact(body, _COUNT.size + count * POSE_ENTRY.itemsize, kind)
        return Message(POSES, k, raw=bytes(body[_COUNT.size:]), count=count)
    if kind == BYE:
        _exact(body, 0, kind)
        return Message(BYE, k)
    if kind == HELLO:
        _exact(body, _ID.size, kind)
        return Message(HELLO, k, id=_ID.unpack(body)[0])
    if kind in (FAULT, REFUSE):
        if len(body) < _ID.size:
            raise ProtocolError(MALFORMED, f"short {NAMES[kind]}", kind)
        (agent_id,) = _ID.unpack_from(body)
        return Message(kind, k, id=agent_id, text=bytes(body[_ID.size:]).decode("utf-8", "replace"))
    if kind in (STATE, REPORT):
        head = _STATE if kind == STATE else _REPORT
        if len(body) < head.size:
            raise ProtocolError(MALFORMED, f"short {NAMES[kind]}", kind)
        fields = head.unpack_from(body)
        m = fields[-1]
        _exact(body, head.size + 8 * m, kind)
        est = np.frombuffer(body, dtype=_F64, count=m, offset=head.size).copy()
        if kind == STATE:
            return Message(STATE, k, id=fields[0], t=fields[1], pose=tuple(fields[2:7]), estimate=est)
        return Message(REPORT, k, id=fields[0], values=tuple(fields[1:9]), counts=tuple(fields[9:13]),
                       estimate=est)
    if kind == TIMED:
        _exact(body, _TIMED.size, kind)
        agent_id, t, sent, *pose = _TIMED.unpack_from(body)
        return Message(TIMED, k, id=agent_id, t=t, sent=sent, pose=tuple(pose))
    if kind == START:
        _exact(body, _START.size, kind)
        return Message(START, k, t=_START.unpack_from(body)[0])
    raise ProtocolError(MALFORMED, f"unknown message type {kind}", kind)


def _exact(body, size, kind):
    if len(body) != size:
        raise ProtocolError(MALFORMED, f"body of {len(body)} bytes, expected {size}", kind)


def run_prefix(key_prefix, run_id):
    return f"{key_prefix}/{run_id:016x}"


def keys(prefix):
    """The key expressions of one run, given its run prefix."""
    return {
        "master": f"{prefix}/master",
        "agent": f"{prefix}/agent/{{id}}",
        "to": f"{prefix}/to/{{id}}",
        "step": f"{prefix}/step",
        "pose": f"{prefix}/pose/{{id}}",
        "poses": f"{prefix}/poses/{{sender}}",
        "state": f"{prefix}/state/{{id}}",
    }


def host_sender(ids):
    """The sender number of a process hosting the agents `ids` (in POSES)."""
    return HOST | min(ids)
