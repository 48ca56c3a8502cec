"""The agent process: one FMU behind the zenoh bus (wire format in agents/protocol.py).

It connects to the master (or a router), waits for the master's liveliness token, declares its own,
initialises its FMU on INIT, steps it on every STEP that lists it and publishes the pose. It exits by
itself when the master's token disappears, on BYE, on SIGINT/SIGTERM, or when the master drops it.

    python -m agents.host --spec '{"id": 0, "kind": ..., "parameters": {...}}' --connect tcp/127.0.0.1:7447
"""

import argparse
import json
import signal
import sys
import threading
import time

import zenoh

from hetcov.agents import bus, protocol as P
from hetcov.agents.fmu_agent import open_agent
from hetcov.contracts import KEY_PREFIX, AgentSpec
from hetcov.errors import HetcovError


def spec_to_json(spec):
    return json.dumps(spec.to_dict())


def spec_from_json(text):
    return AgentSpec.from_dict(json.loads(text))


class AgentHost:
    """The agent's state machine. It runs in zenoh's callback threads, one message at a time under a
    lock (FMU calls never overlap); the main thread only waits for the end and handles signals.
    Stepping right in the callback saves a thread hop per message (about 50 us of CPU per step)."""

    def __init__(self, spec, session, prefix, run_id):
        self.spec, self.session, self.run_id = spec, session, run_id
        self.id = spec.id
        self.exit_code = None
        self.reason = ""
        self.k = None                   # index of the FMU's current state; None before INIT
        self.dropped = 0
        self.master_seen = threading.Event()
        self._lock = threading.Lock()
        self.done = threading.Event()
        self._stepped = False
        try:
            self.agent = self._open(0.0)
        except HetcovError:
            raise
        except Exception as exc:
            where = spec.fmu if spec.fmu is not None else f"the {spec.kind} FMU"
            raise HetcovError(f"agent {spec.id}: cannot load {where}: {exc}") from None
        key = P.keys(prefix)
        self._pub = session.declare_publisher(key["pose"].format(id=self.id), express=True)
        self._subs = [
            session.liveliness().declare_subscriber(key["master"], self._on_master, history=True),
            session.declare_subscriber(key["init"].format(id=self.id), self._on_message),
            session.declare_subscriber(key["step"], self._on_message),
        ]
        self._token = session.liveliness().declare_token(key["agent"].format(id=self.id))

    def _open(self, t0):
        return open_agent(self.spec, t0)

    def _on_message(self, sample):
        with self._lock:
            if self.exit_code is None:
                self.handle(sample.payload.to_bytes())

    def _on_master(self, sample):
        if sample.kind == zenoh.SampleKind.PUT:
            self.master_seen.set()
        else:
            with self._lock:
                self.finish("master gone")

    def finish(self, reason, code=0):
        if self.exit_code is None:
            self.reason, self.exit_code = reason, code
            self.done.set()

    def serve(self, interrupted, wait):
        """Wait until the run ends; `interrupted()` is polled ten times a second."""
        deadline = time.monotonic() + wait
        while not self.done.wait(0.1):
            with self._lock:
                if interrupted():
                    self.finish("interrupted")
                elif not self.master_seen.is_set() and time.monotonic() > deadline:
                    self.finish(f"no master within {wait:g} s", 1)
        return self.exit_code

    def handle(self, payload):
        try:
            msg = P.decode(payload, self.run_id)
        except P.ProtocolError:
            self.dropped += 1
            return
        if msg.type == P.INIT and msg.id == self.id:
            self._on_init(msg)
        elif msg.type == P.STEP:
            self._on_step(msg)
        elif msg.type == P.BYE:
            self.finish("run over")
        else:
            self.dropped += 1

    def _on_init(self, msg):
        if self.k is not None and msg.k == self.k:
            pose = self.agent.outputs()          # a repeated INIT: answer again, state unchanged
        elif self.k is not None and self._stepped:
            self.dropped += 1
            return
        else:
            try:
                if self.k is not None:           # our answer came too late: join afresh at the new time
                    self.agent.close()
                    self.agent = self._open(msg.t)
                self.agent.time = msg.t
                pose = self.agent.initialize()
            except Exception as exc:
                self._fault(msg.k, f"initialisation failed: {exc}")
                return
            self.k = msg.k
        self._pub.put(P.encode_pose(self.run_id, self.k, self.id, self.agent.time, pose, self.dropped))

    def _on_step(self, msg):
        if self.k is None:
            return                               # not joined yet
        inputs = msg.entry(self.id)
        if msg.k < self.k:
            self.dropped += inputs is not None   # stale; one not listing us was for the others
            return
        if inputs is None:
            self.finish(f"dropped by the master at step {msg.k}", 1)
            return
        if msg.k > self.k:
            self.finish(f"out of step: at state {self.k}, master at step {msg.k}", 1)
            return
        try:
            pose = self.agent.step(msg.t, msg.h, *inputs)
        except Exception as exc:
            self._fault(msg.k, f"FMU failed at t={msg.t:.6g}: {exc}")
            return
        self.k = msg.k + 1
        self._stepped = True
        self._pub.put(P.encode_pose(self.run_id, self.k, self.id, self.agent.time, pose, self.dropped))

    def _fault(self, k, text):
        self._pub.put(P.encode_fault(self.run_id, k, self.id, text))
        self.finish(text, 1)

    def close(self):
        with self._lock:
            self.finish("closed")
        for obj in [self._token, *self._subs, self._pub]:
            try:
                obj.undeclare()
            except Exception:
                pass
        with self._lock:
            try:
                self.agent.close()
            except Exception:
                pass


def find_run(session, key_prefix, wait):
    """The run id of the only master on the bus (waits up to `wait` seconds for one)."""
    found, event = set(), threading.Event()

    def on_token(sample):
        if sample.kind == zenoh.SampleKind.PUT:
            parts = str(sample.key_expr).split("/")
            try:
                found.add(int(parts[-2], 16))
                event.set()
            except (ValueError, IndexError):
                pass

    sub = session.liveliness().declare_subscriber(f"{key_prefix}/*/master", on_token, history=True)
    try:
        if not event.wait(wait):
            raise HetcovError(f"no hetcov master on the bus under {key_prefix}/ within {wait:g} s")
        event.wait(0.2)
        if len(found) > 1:
            raise HetcovError("several runs on the bus; pick one with --run "
                              + " or ".join(f"{r:016x}" for r in sorted(found)))
        return found.pop()
    finally:
        sub.undeclare()


def refuse_duplicate(session, prefix, agent_id, timeout=2.0):
    """Raise when another process already holds agent `agent_id`'s liveliness token in the run."""
    key = P.keys(prefix)["agent"].format(id=agent_id)
    if any(reply.ok is not None for reply in session.liveliness().get(key, timeout=timeout)):
        raise HetcovError(f"agent {agent_id} is already in this run (another process holds "
                          f"{key}); stop that one first, or start a different --id")


def run_agent(spec, connect, run, key_prefix, config_file=None, wait=30.0):
    """Host one agent until the run ends; returns the process exit code."""
    stop_signal = threading.Event()

    def on_signal(signum, _frame):
        stop_signal.set()

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    config = bus.make_config(mode="client", connect=connect, config_file=config_file)
    where = connect if isinstance(connect, str) else ", ".join(connect or ["the bus"])
    deadline = time.monotonic() + wait
    while True:                          # the master or router may still be starting
        try:
            session = bus.open_session(config, f"agent {spec.id}: cannot reach {where} within {wait:g} s")
            break
        except HetcovError:
            if time.monotonic() >= deadline or stop_signal.wait(0.5):
                raise
    host = None
    try:
        run_id = int(run, 16) if run else find_run(session, key_prefix, wait)
        refuse_duplicate(session, P.run_prefix(key_prefix, run_id), spec.id)
        host = AgentHost(spec, session, P.run_prefix(key_prefix, run_id), run_id)
        host.serve(stop_signal.is_set, wait)
        if host.exit_code:
            print(f"hetcov agent {spec.id}: {host.reason}", file=sys.stderr)
        return host.exit_code
    finally:
        if host is not None:
            host.close()
        session.close()


def main(argv=None):
    parser = argparse.ArgumentParser(prog="hetcov.agents.host")
    parser.add_argument("--spec", required=True, help="AgentSpec as JSON")
    parser.add_argument("--connect", required=True, action="append")
    parser.add_argument("--run")
    parser.add_argument("--key-prefix", default=KEY_PREFIX)
    parser.add_argument("--zenoh-config")
    parser.add_argument("--wait", type=float, default=30.0)
    args = parser.parse_args(argv)
    try:
        return run_agent(spec_from_json(args.spec), args.connect, args.run, args.key_prefix,
                         args.zenoh_config, args.wait)
    except HetcovError as exc:
        print(f"hetcov: error: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":
    sys.exit(main())
