"""A forger on the bus of a run (a process of its own, without the run key).

    python forger.py ENDPOINT READY_FILE BUS_JSON TRIGGER_FILE DONE_FILE

It joins the bus (writing READY_FILE when it listens), records every run's genuine messages, and
when TRIGGER_FILE appears reads the run from BUS_JSON and sends, for
the step the run is at: unsigned and wrongly signed STEP (setpoints moved by 9), INIT (for agent 1),
BYE and POSE (agent 0, moved by 9), and replays a genuine STEP, INIT, POSE and READY it recorded.
It writes what it sent as JSON to DONE_FILE and exits.
"""

import json
import sys
import time
from pathlib import Path

import numpy as np
import zenoh

from hetcov.agents import bus, protocol as P


def main(endpoint, ready, bus_json, trigger, done):
    session = bus.open_session(bus.make_config("client", connect=endpoint))
    seen = {"step": [], "init1": [], "pose2": [], "ready1": []}
    messages = []

    def record(sample):
        messages.append((str(sample.key_expr), sample.payload.to_bytes()))

    sub = session.declare_subscriber("hetcov/**", bus.callback(record))
    Path(ready).touch()
    while not Path(trigger).exists():
        time.sleep(0.01)
    time.sleep(0.2)
    info = json.loads(Path(bus_json).read_text())
    prefix, run_id = info["key_prefix"], int(info["run_id"], 16)
    for key, buf in list(messages):
        if len(buf) < P.HEADER.size:
            continue
        kind, k = buf[3], P.HEADER.unpack_from(buf)[6]
        if key == f"{prefix}/step" and kind == P.STEP:
            seen["step"].append((k, buf))
        elif key == f"{prefix}/to/1" and kind == P.INIT:
            seen["init1"].append((k, buf))
        elif key == f"{prefix}/pose/2" and kind == P.POSE:
            seen["pose2"].append((k, buf))
        elif key == f"{prefix}/pose/1" and kind == P.READY:
            seen["ready1"].append((k, buf))
    k = seen["step"][-1][0]                          # the step the run is at
    unsigned = P.Codec(run_id, P.MASTER)
    wrong = P.Codec(run_id, P.MASTER, bytes(range(32)))
    moved = np.full((3, 2), 9.0)
    sent = []

    def put(key, buf, what):
        session.put(f"{prefix}/{key}", buf)
        sent.append(what)
        time.sleep(0.02)

    for name, codec in (("unsigned", unsigned), ("wrongly signed", wrong)):
        put("step", codec.step(k + 1, 0.0, 0.05, [0, 1, 2], moved, np.ones(3)), f"{name} STEP")
        put("to/1", codec.init(k + 2, 1, 0.0, b"{}"), f"{name} INIT")
        put("step", codec.bye(k + 1), f"{name} BYE")
        agent = P.Codec(run_id, 0, codec.key)
        put("pose/0", agent.pose(k + 2, 0, 0.0, [9.0] * 5), f"{name} POSE")
    put("step", seen["step"][-3][1], "replayed STEP")
    put("to/1", seen["init1"][0][1], "replayed INIT")
    put("pose/2", seen["pose2"][-3][1], "replayed POSE")
    put("pose/1", seen["ready1"][0][1], "replayed READY")
    sub.undeclare()
    session.close()
    Path(done).write_text(json.dumps(sent))


if __name__ == "__main__":
    zenoh.init_log_from_env_or("error")
    main(*sys.argv[1:])
