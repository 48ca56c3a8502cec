import hashlib
import math
import struct

import numpy as np
import pytest

from hetcov.agents import protocol as P

RUN = 0x1234_5678_9ABC_DEF0
KEY = bytes(range(32))
SPECIAL = [0.1, -0.0, 5e-324, 1.7976931348623157e308, math.inf, -math.inf, 1 / 3]


def bits(values):
    return struct.pack(f"<{len(values)}d", *values)


def master(key=None):
    return P.Codec(RUN, P.MASTER, key)


def agent(i=3, key=None):
    return P.Codec(RUN, i, key)


@pytest.mark.parametrize("key", [None, KEY])
def test_step_roundtrip_is_bit_exact(key):
    rng = np.random.default_rng(3)
    setpoints = rng.normal(size=(4, 2)) * 1e3
    setpoints[0] = SPECIAL[:2]
    masses = np.array([SPECIAL[2], SPECIAL[3], math.nan, 1 / 3])
    ids = np.array([0, 3, 7, 9])
    msg = agent(key=key).decode(master(key).step(42, 2.05, 0.05, ids, setpoints, masses))
    assert (msg.type, msg.k, msg.t, msg.h, msg.sender) == (P.STEP, 42, 2.05, 0.05, P.MASTER)
    assert msg.entries["id"].tolist() == ids.tolist()
    assert msg.entries["x_ref"].tobytes() == setpoints[:, 0].tobytes()
    assert msg.entries["y_ref"].tobytes() == setpoints[:, 1].tobytes()
    assert msg.entries["mass"].tobytes() == masses.tobytes()


def test_every_type_roundtrips():
    m, a = master(KEY), agent(3, KEY)
    pose = SPECIAL[:5]
    msg = m.decode(a.pose(7, 3, 0.35, pose, dropped=(2, 0, 1, 5)))
    assert (msg.type, msg.k, msg.id, msg.t, msg.dropped, msg.sender) == (P.POSE, 7, 3, 0.35, (2, 0, 1, 5), 3)
    assert bits(msg.pose) == bits(pose)
    digest = hashlib.sha256(b"x").digest()
    msg = m.decode(a.ready(0, 3, 0.0, pose, digest))
    assert (msg.type, msg.digest) == (P.READY, digest) and bits(msg.pose) == bits(pose)
    msg = a.decode(m.init(5, 11, 0.25, b'{"kind": "unicycle"}'))
    assert (msg.type, msg.k, msg.id, msg.t, msg.identity) == (P.INIT, 5, 11, 0.25, b'{"kind": "unicycle"}')
    assert a.decode(m.bye(9)).type == P.BYE
    msg = m.decode(a.fault(4, 3, "FMU failed: ü"))
    assert (msg.type, msg.id, msg.text) == (P.FAULT, 3, "FMU failed: ü")
    msg = m.decode(a.refuse(0, 3, "parameters k1: 4 here, 3 in the run"))
    assert (msg.type, msg.text) == (P.REFUSE, "parameters k1: 4 here, 3 in the run")


def test_header_layout_is_the_documented_one():
    codec = agent(1, KEY)
    buf = codec.pose(-1, 1, 0.0, [0.0] * 5)
    assert buf[:2] == b"hc" and buf[2] == P.PROTOCOL_VERSION == 2 and buf[3] == P.POSE and buf[4] == P.SIGNED
    sender, run, k, seq = struct.unpack_from("<IQqQ", buf, 8)
    assert (sender, run, k) == (1, RUN, -1) and seq == codec._seq
    assert len(buf) == 36 + 4 + 16 + 6 * 8 + 16
    assert buf[-16:] == hashlib.blake2b(buf[:-16], key=KEY, digest_size=16).digest()
    unsigned = master().step(0, 0.0, 0.05, [1, 2], np.zeros((2, 2)), np.ones(2))
    assert len(unsigned) == 36 + 20 + 2 * 28 and unsigned[4] == 0


def test_counters_increase_and_replays_are_refused():
    m, a = master(KEY), agent(3, KEY)
    first, second = m.step(0, 0.0, 0.05, [3], np.zeros((1, 2)), np.ones(1)), m.bye(0)
    for buf in (first, second):
        a.check_replay(a.decode(buf))
    for buf in (first, second):                          # the same bytes again: replays
        with pytest.raises(P.ProtocolError) as err:
            a.check_replay(a.decode(buf))
        assert err.value.reason == P.REPLAYED
    a.check_replay(a.decode(m.bye(0)))                  # a new message with the same content is fine
    unsigned_a = agent(3)
    unsigned_a.check_replay(unsigned_a.decode(master().bye(0)))
    unsigned_a.check_replay(unsigned_a.decode(master().bye(0)))   # no key: counters mean nothing


@pytest.mark.parametrize("mutate, reason", [
    (lambda b: b[:10], P.MALFORMED),                                   # truncated header
    (lambda b: b[:-17] + b[-16:], P.BAD_SIGNATURE),                    # body cut, tag kept
    (lambda b: b[:40] + bytes([b[40] ^ 1]) + b[41:], P.BAD_SIGNATURE),   # one bit of the body
    (lambda b: b[:-1] + bytes([b[-1] ^ 1]), P.BAD_SIGNATURE),          # one bit of the tag
    (lambda b: b[:4] + b"\0" + b[5:-16], P.UNSIGNED),                  # tag stripped, flag cleared
    (lambda b: b"xx" + b[2:], P.FOREIGN),                              # not ours
    (lambda b: b[:2] + bytes([1]) + b[3:], P.FOREIGN),                 # protocol version 1
    (lambda b: b[:12] + struct.pack("<Q", RUN + 1) + b[20:], P.FOREIGN),   # another run
    (lambda b: b"", P.MALFORMED),
])
def test_malformed_foreign_and_forged_messages_are_refused(mutate, reason):
    good = agent(0, KEY).pose(1, 0, 0.05, [1.0] * 5)
    master(KEY).decode(good)
    with pytest.raises(P.ProtocolError) as err:
        master(KEY).decode(mutate(good))
    assert err.value.reason == reason


def test_a_message_signed_with_another_key_is_refused_and_typed():
    forged = P.Codec(RUN, P.MASTER, bytes(32)).step(0, 0.0, 0.05, [3], np.zeros((1, 2)), np.ones(1))
    with pytest.raises(P.ProtocolError) as err:
        agent(3, KEY).decode(forged)
    assert (err.value.reason, err.value.type) == (P.BAD_SIGNATURE, P.STEP)
    with pytest.raises(P.ProtocolError) as err:             # signed, and the receiver has no key
        agent(3).decode(forged)
    assert err.value.reason == P.NO_KEY and P.is_signed(forged)


def test_lengths_must_match_and_garbage_never_crashes():
    good = master().step(0, 0.0, 0.05, [0, 1], np.zeros((2, 2)), np.ones(2))
    lying = good[:36] + struct.pack("<ddI", 0.0, 0.05, 3) + good[56:]
    with pytest.raises(P.ProtocolError):
        agent().decode(lying)
    with pytest.raises(P.ProtocolError):
        agent().decode(good + b"\0")
    with pytest.raises(P.ProtocolError):
        agent().decode(good[:3] + bytes([99]) + good[4:])          # unknown type
    rng = np.random.default_rng(0)
    for key in (None, KEY):
        for _ in range(300):                                       # random garbage never crashes
            junk = rng.integers(0, 256, size=rng.integers(0, 160)).astype(np.uint8).tobytes()
            if rng.random() < 0.5:
                junk = good[:36] + junk
            try:
                agent(key=key).decode(junk)
            except P.ProtocolError:
                pass


def test_step_entry_lookup_matches_the_array_view():
    setpoints = np.array([[1 / 3, 2.0], [3.0, -0.0], [5e-324, 7.0]])
    msg = agent().decode(master().step(1, 0.0, 0.05, [2, 5, 9], setpoints, np.array([0.1, 0.2, 0.3])))
    assert bits(msg.entry(5)) == bits([3.0, -0.0, 0.2])
    assert bits(msg.entry(9)) == bits([5e-324, 7.0, 0.3])
    assert msg.entry(4) is None


def test_every_type_has_a_documented_quality_of_service():
    assert set(P.QOS) == set(P.NAMES)
    for kind, (reliability, congestion, priority, express) in P.QOS.items():
        assert reliability == "reliable" and priority == "interactive_high"
        assert P.NAMES[kind] in P.__doc__
    assert P.QOS[P.POSE][1:] == ("drop", "interactive_high", False)     # batched toward the master
    assert P.QOS[P.STEP][1] == "drop"                                   # a dead link holds nobody
