import math
import struct

import numpy as np
import pytest

from hetcov.agents import protocol as P

RUN = 0x1234_5678_9ABC_DEF0
SPECIAL = [0.1, -0.0, 5e-324, 1.7976931348623157e308, math.inf, -math.inf, 1 / 3]


def bits(values):
    return struct.pack(f"<{len(values)}d", *values)


def test_step_roundtrip_is_bit_exact():
    rng = np.random.default_rng(3)
    setpoints = rng.normal(size=(4, 2)) * 1e3
    setpoints[0] = SPECIAL[:2]
    masses = np.array([SPECIAL[2], SPECIAL[3], math.nan, 1 / 3])
    ids = np.array([0, 3, 7, 9])
    msg = P.decode(P.encode_step(RUN, 42, 2.05, 0.05, ids, setpoints, masses), RUN)
    assert (msg.type, msg.k, msg.t, msg.h) == (P.STEP, 42, 2.05, 0.05)
    assert msg.entries["id"].tolist() == ids.tolist()
    assert msg.entries["x_ref"].tobytes() == setpoints[:, 0].tobytes()
    assert msg.entries["y_ref"].tobytes() == setpoints[:, 1].tobytes()
    assert msg.entries["mass"].tobytes() == masses.tobytes()


def test_pose_init_bye_fault_roundtrip():
    pose = SPECIAL[:5]
    msg = P.decode(P.encode_pose(RUN, 7, 3, 0.35, pose, dropped=2), RUN)
    assert (msg.type, msg.k, msg.id, msg.t, msg.dropped) == (P.POSE, 7, 3, 0.35, 2)
    assert bits(msg.pose) == bits(pose)
    msg = P.decode(P.encode_init(RUN, 5, 11, 0.25), RUN)
    assert (msg.type, msg.k, msg.id, msg.t) == (P.INIT, 5, 11, 0.25)
    assert P.decode(P.encode_bye(RUN, 9), RUN).type == P.BYE
    msg = P.decode(P.encode_fault(RUN, 4, 2, "FMU failed: ü"), RUN)
    assert (msg.type, msg.id, msg.text) == (P.FAULT, 2, "FMU failed: ü")


def test_header_layout_is_documented_one():
    buf = P.encode_pose(RUN, -1, 1, 0.0, [0.0] * 5)
    assert buf[:2] == b"hc" and buf[2] == P.PROTOCOL_VERSION and buf[3] == P.POSE
    assert struct.unpack_from("<Qq", buf, 4) == (RUN, -1)
    assert len(buf) == 20 + 4 + 4 + 6 * 8
    assert len(P.encode_step(RUN, 0, 0.0, 0.05, [1, 2], np.zeros((2, 2)), np.ones(2))) == 20 + 20 + 2 * 28


@pytest.mark.parametrize("mutate", [
    lambda b: b[:10],                                   # truncated header
    lambda b: b[:-1],                                   # truncated body
    lambda b: b + b"\0",                                # trailing bytes
    lambda b: b"xx" + b[2:],                            # not ours
    lambda b: b[:2] + bytes([2]) + b[3:],               # other protocol version
    lambda b: b[:3] + bytes([99]) + b[4:],              # unknown type
    lambda b: b[:4] + struct.pack("<Q", RUN + 1) + b[12:],   # another run
    lambda b: b"",
])
def test_malformed_and_foreign_messages_raise_protocol_error(mutate):
    good = P.encode_pose(RUN, 1, 0, 0.05, [1.0] * 5)
    with pytest.raises(P.ProtocolError):
        P.decode(mutate(good), RUN)


def test_step_count_must_match_body():
    good = P.encode_step(RUN, 0, 0.0, 0.05, [0, 1], np.zeros((2, 2)), np.ones(2))
    lying = good[:20] + struct.pack("<ddI", 0.0, 0.05, 3) + good[40:]
    with pytest.raises(P.ProtocolError):
        P.decode(lying, RUN)
    rng = np.random.default_rng(0)
    for _ in range(300):                                # random garbage never crashes the decoder
        junk = rng.integers(0, 256, size=rng.integers(0, 120)).astype(np.uint8).tobytes()
        try:
            P.decode(junk, RUN)
        except P.ProtocolError:
            pass


def test_step_entry_lookup_matches_the_array_view():
    setpoints = np.array([[1 / 3, 2.0], [3.0, -0.0], [5e-324, 7.0]])
    msg = P.decode(P.encode_step(RUN, 1, 0.0, 0.05, [2, 5, 9], setpoints, np.array([0.1, 0.2, 0.3])), RUN)
    assert bits(msg.entry(5)) == bits([3.0, -0.0, 0.2])
    assert bits(msg.entry(9)) == bits([5e-324, 7.0, 0.3])
    assert msg.entry(4) is None
