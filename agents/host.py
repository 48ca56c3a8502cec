"""The agent process: one FMU behind the zenoh bus (wire format in agents/protocol.py).

It connects to the master (or a router), waits for the master's liveliness token, declares its own,
and on INIT checks that the run's identity of this agent (model, parameters, mapping, start state)
is its own: if not, it answers REFUSE naming what differs and exits with code 2. Otherwise it
initialises its FMU, answers READY, steps the FMU on every STEP that lists it and publishes the
pose; a STEP repeated by the master (its answer was lost) gets the same pose again.

An agent the master dropped (it was silent, its link was down) asks to join again with HELLO, every
second until the master initialises it afresh (INIT) at one of its next steps. It
exits on BYE, on SIGINT/SIGTERM/SIGHUP, and when the master's token has been gone for `linger`
seconds (an agent the master spawned: at once, or when its stdin pipe from the master closes).

    python -m hetcov.agents.host --spec '{"id": 0, "kind": ..., "parameters": {...}}' \\
        --connect tcp/127.0.0.1:7447 [--key-file run.key | --spawned]
"""

import argparse
import base64
import json
import os
import pickle
import signal
import sys
import threading
import time

import zenoh

from hetcov.agents import bus, identity, keys as K, protocol as P
from hetcov.agents.batch import NativeBatch, NativeFault
from hetcov.agents.fmu_agent import open_agent
from hetcov.contracts import KEY_PREFIX, AgentSpec
from hetcov.errors import HetcovError

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def spec_to_json(spec):
    return json.dumps(spec.to_dict())


def spec_from_json(text):
    return AgentSpec.from_dict(json.loads(text))


_FROM_MASTER = (P.INIT, P.BYE)


def _drop_index(kind):
    name = P.type_name(kind)
    return P.AGENT_DROP_TYPES.index(name) if name in P.AGENT_DROP_TYPES else len(P.AGENT_DROP_TYPES) - 1


class AgentHost:
    """The agent's state machine. It runs in zenoh's callback threads, one message at a time under a
    lock (FMU calls never overlap); the main thread waits for the end, handles signals and repeats
    HELLO while the agent asks to join again. Stepping right in the callback saves a thread hop per message (about
    50 us of CPU per step); the callback publishes with congestion control `drop` only (see
    bus.callback), so it never waits for the network."""

    def __init__(self, spec, session, prefix, run_id, key=None, linger=0.0, host=None, outer=None):
        """`host`: the process hosting several agents this one belongs to (agents/host_process.py),
        which shares its lock, hears the master's token and STEP for all its agents and answers a
        STEP with one POSES; None: this agent is the process's only one. `outer(host, session,
        prefix)`: a decentralised agent's own step (agents.outer.BusStep)."""
        self.spec, self.session, self.run_id = spec, session, run_id
        self.host = host
        self.id = spec.id
        self.codec = P.Codec(run_id, spec.id, key)
        self.linger = linger
        self.exit_code = None
        self.reason = ""
        self.notes = []                 # lines for the agent's output (rejoins)
        self.k = None                   # index of the FMU's current state; None before INIT
        self.k_dropped = -1             # the step at which the master dropped this agent
        self.linger_after = 0.0         # seconds to stay on the bus after the end
        self._told_unsigned = False
        self.drops = [0] * len(P.AGENT_DROP_TYPES)
        self.drop_reasons = {}
        self.master_seen = threading.Event()
        self._master_gone_at = None
        self._lock = threading.Lock() if host is None else host.lock
        self.done = threading.Event()
        self._stepped = False
        self._last_pose = None
        self._hello_at = None           # when to say HELLO next (None: not asking to join)
        self._used = False              # the FMU was initialised: a new INIT opens it afresh
        self._native = None             # its FMU stepped from native code (the agent alone in its process)
        self.outer = None               # decentralised runs: agents.outer.BusStep, the agent's own step
        try:
            self.identity = identity.identity(spec)
        except OSError as exc:
            raise HetcovError(f"agent {spec.id}: cannot read {spec.fmu}: {exc.strerror}") from None
        self.digest = identity.digest(self.identity)
        try:
            self.agent = self._open(0.0)
        except HetcovError:
            raise
        except Exception as exc:
            where = spec.fmu if spec.fmu is not None else f"the {spec.kind} FMU"
            raise HetcovError(f"agent {spec.id}: cannot load {where}: {exc}") from None
        key_exprs = P.keys(prefix)
        self._token_key = key_exprs["agent"].format(id=self.id)
        pose_key = key_exprs["pose"].format(id=self.id)
        self._pub = bus.publisher(session, pose_key, P.POSE)
        self._final = bus.publisher(session, pose_key, P.FAULT)
        self._subs = [session.declare_subscriber(key_exprs["to"].format(id=self.id),
                                                 bus.callback(self._on_direct))]
        if host is None:
            self._subs += [
                session.liveliness().declare_subscriber(key_exprs["master"], bus.callback(self._on_master),
                                                        history=True),
                session.declare_subscriber(key_exprs["step"], bus.callback(self._on_message)),
            ]
        if outer is not None:
            self.outer = outer(self, session, prefix)
        self._token = self._declare_token()

    def _open(self, t0):
        return open_agent(self.spec, t0)

    def _declare_token(self):
        return self.session.liveliness().declare_token(self._token_key)

    # ---- zenoh callbacks -----------------------------------------------------------------------
    def _on_message(self, sample):
        with self._lock:
            if self.exit_code is None:
                self.handle(sample.payload.to_bytes())

    def _on_direct(self, sample):
        with self._lock:
            if self.exit_code is None:
                self.handle(sample.payload.to_bytes(), direct=True)

    def _on_master(self, sample):
        with self._lock:
            self.master_token(sample.kind == zenoh.SampleKind.PUT)

    def master_token(self, present):
        """The master's liveliness token appeared (`present`) or went. Under the lock."""
        if present:
            self.master_seen.set()
            self._master_gone_at = None
        elif self.linger <= 0:
            self.finish("master gone")
        else:
            self._master_gone_at = time.monotonic()

    def finish(self, reason, code=0):
        if self.exit_code is None:
            self.reason, self.exit_code = reason, code
            self.done.set()

    def serve(self, interrupted, wait):
        """Wait until the run ends; `interrupted()` is polled twenty times a second."""
        deadline = time.monotonic() + wait
        while not self.done.wait(0.05):
            with self._lock:
                self.tick(time.monotonic(), interrupted(), wait, deadline)
        return self.exit_code

    def tick(self, now, interrupted, wait, deadline):
        """The timed part of the state machine (under the lock): the end, and HELLO while asking to join."""
        if self.exit_code is not None:
            return
        if interrupted:
            self.finish("interrupted")
        elif not self.master_seen.is_set() and now > deadline:
            self.finish(f"no master within {wait:g} s", 1)
        elif self._master_gone_at is not None and now - self._master_gone_at > self.linger:
            self.finish(f"master gone for {self.linger:g} s")
        elif self._hello_at is not None and now >= self._hello_at and self._master_gone_at is None:
            self._hello_at = now + 1.0
            self._publish(self.codec.hello(self.k_dropped, self.id))

    # ---- messages ------------------------------------------------------------------------------
    def handle(self, payload, direct=False):
        try:
            msg = self.codec.decode(payload)
            # INIT comes on the agent's own key, BYE on the shared one, STEP on either (a repeat)
            kind = msg.type
            if msg.sender != P.MASTER or not (kind == P.STEP or (kind == P.INIT) == direct and kind in _FROM_MASTER):
                raise P.ProtocolError(P.MALFORMED, "not a message for an agent here", msg.type)
            self.codec.check_replay(msg)
        except P.ProtocolError as exc:
            self._check_key(exc, payload)
            self._drop(exc.type, exc.reason)
            return
        if msg.type == P.INIT:
            self._on_init(msg)
        elif msg.type == P.STEP:
            self._on_step(msg)
        else:
            self.finish("run over")

    def _check_key(self, exc, payload):
        if self.k is not None or exc.reason not in (P.UNSIGNED, P.NO_KEY):
            return
        if exc.reason == P.NO_KEY:
            self.finish("the run's messages are signed: give its key (--key-file FILE, or --bus "
                        "RUN/bus.json on the master's machine)", 2)
        elif self.codec.key is not None and not P.is_signed(payload) and exc.type == P.INIT \
                and not self._told_unsigned:        # a note only: anybody can send an unsigned INIT
            self._told_unsigned = True
            print(f"hetcov agent {self.id}: an unsigned INIT arrived (is the master's transport.auth "
                  f"false? then start the agent without a run key)", file=sys.stderr, flush=True)

    def _drop(self, kind, reason):
        self.drops[_drop_index(kind)] += 1
        name = P.type_name(kind)
        self.drop_reasons[(name, reason)] = self.drop_reasons.get((name, reason), 0) + 1

    def _on_init(self, msg):
        if msg.id != self.id:
            self._drop(P.INIT, P.MALFORMED)
            return
        if self.k is not None and msg.k == self.k and not self._stepped:
            self._answer(lambda: self.codec.ready(self.k, self.id, self.agent.time, self._last_pose,
                                                  self.digest, self.drops))   # a repeated INIT: answer again
            return
        if self.k is not None and msg.k <= self.k:
            self._drop(P.INIT, P.STALE)
            return
        try:
            run_identity = identity.decode(msg.identity)
        except ValueError:
            self._drop(P.INIT, P.MALFORMED)
            return
        diffs = identity.differences(self.identity, run_identity)
        if diffs:
            text = "refused: not the run's agent %d: %s" % (self.id, "; ".join(diffs))
            self._final.put(self.codec.refuse(msg.k, self.id, text))
            self.finish(text, 2)
            self.linger_after = 0.3             # let the REFUSE reach the master before the token goes
            return
        try:
            if self._used:                       # (re)join afresh at the master's time
                self.agent.close()
                self.agent = self._open(msg.t)
            self.agent.time = msg.t
            self._used = True
            pose = self.agent.initialize()
        except Exception as exc:
            self._fault(msg.k, f"initialisation failed: {exc}")
            return
        self.k, self._stepped, self._last_pose, self._hello_at = msg.k, False, pose, None
        if self.host is not None:
            self.host.reinitialised()
        else:
            self._native = self._native_batch()
        self._answer(lambda: self.codec.ready(self.k, self.id, self.agent.time, pose, self.digest, self.drops))

    def _native_batch(self):
        """The FMU in a native stepping loop of one (agents/batch.py: the calls `step` makes, without
        fmpy's three Python calls per step), or None where it cannot be."""
        handle = getattr(self.agent, "native_handle", lambda: None)()
        if handle is None:
            return None
        try:
            return NativeBatch([self.agent], [handle])
        except HetcovError:                      # no C compiler for the stepper: through fmpy
            return None

    def _on_step(self, msg):
        if self.outer is not None:
            self.outer.listed_in(msg)
        inputs = self.step_inputs(msg)
        if inputs is None:
            return
        if self.outer is not None:
            inputs = self.outer.inputs()         # its own outer step's, not the master's
        try:
            if self._native is not None:
                pose = self._native.step_one(msg.t, msg.h, *inputs)
            else:
                pose = self.agent.step(msg.t, msg.h, *inputs)
        except NativeFault as fault:
            self.step_failed(msg, fault.error)
            return
        except Exception as exc:
            self.step_failed(msg, exc)
            return
        self.stepped(msg, pose)
        self._answer(lambda: self.codec.pose(self.k, self.id, self.agent.time, pose, self.drops))

    def step_inputs(self, msg, direct=True):
        """The inputs (x_ref, y_ref, mass) this agent steps its FMU with for this STEP, or None when
        it does not step: not in the run, a repeat (answered here with the same pose), stale, or
        the master dropped it (it asks to join again)."""
        if self.k is None:
            return None                          # not in the run (yet): the STEP was for the others
        inputs = msg.entry(self.id)
        if msg.k == self.k - 1 and inputs is not None and self._stepped:
            if self.host is not None and not direct:
                self.host.repeated(self)         # answered in the host's POSES
            else:
                self._answer(lambda: self.codec.pose(self.k, self.id, self.agent.time, self._last_pose,
                                                     self.drops))
            return None                          # the master repeats a STEP whose answer it lacks
        if msg.k < self.k:
            if inputs is not None:
                self._drop(P.STEP, P.STALE)      # one not listing us was for the others
            return None
        if inputs is None or msg.k > self.k:
            self._dropped_out(msg.k)
            return None
        return inputs

    def stepped(self, msg, pose):
        """The FMU made STEP msg.k and is at `pose` (which nobody changes afterwards)."""
        self.k, self._stepped, self._last_pose = msg.k + 1, True, pose

    def step_failed(self, msg, exc):
        self._fault(msg.k, f"FMU failed at t={msg.t:.6g}: {exc}")

    def _dropped_out(self, k):
        """The master no longer counts this agent in (it was silent or cut off): ask to join again."""
        self.notes.append(f"dropped by the master at step {k}; asking to join again")
        print(f"hetcov agent {self.id}: {self.notes[-1]}", file=sys.stderr, flush=True)
        self.k, self._stepped, self.k_dropped = None, False, k
        self._hello_at = time.monotonic()

    def _publish(self, buf):
        self._pub.put(buf)

    def _answer(self, make):
        """The answer of state k (`make()` encodes it): at once, or (decentralised) once the agent
        took its own step."""
        if self.outer is None:
            self._publish(make())
        else:
            self.outer.answer(self.k, self.agent.time, self._last_pose, make)

    def _fault(self, k, text):
        self._final.put(self.codec.fault(k, self.id, text))
        self.finish(text, 1)
        if self.host is not None:                # it leaves the bus, as its own process would by exiting
            try:
                self._token.undeclare()
            except Exception:
                pass

    def drop_summary(self):
        """One line about the messages this agent dropped, or ''."""
        if not self.drop_reasons:
            return ""
        by_type = {}
        for (name, reason), count in sorted(self.drop_reasons.items()):
            by_type.setdefault(name, []).append(f"{reason} {count}")
        return "dropped " + "; ".join(f"{name}: {', '.join(parts)}" for name, parts in by_type.items())

    def close(self):
        with self._lock:
            self.finish("closed")
        time.sleep(self.linger_after)
        if self.outer is not None:
            self.outer.close()
        for obj in [self._token, *self._subs, self._pub, self._final]:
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

    sub = session.liveliness().declare_subscriber(f"{key_prefix}/*/master", bus.callback(on_token),
                                                  history=True)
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


def _watch_parent(stop, fd=0):
    """A spawned agent's stdin is a pipe from its master: it closes when the master ends or dies.
    (Read from the file descriptor, not sys.stdin: a daemon thread inside sys.stdin's buffer at
    exit aborts the interpreter.)"""
    def read():
        try:
            while os.read(fd, 1 << 12):
                pass
        except OSError:
            pass
        stop.set()
    threading.Thread(target=read, daemon=True, name="parent-pipe").start()


def open_client_session(connect, config_file, who, wait, stop_signal, parent_gone):
    """A client session to `connect`, tried every half second for up to `wait` seconds (the master or
    router may still be starting) unless a stop signal came or the master is gone."""
    config = bus.make_config(mode="client", connect=connect, config_file=config_file)
    where = connect if isinstance(connect, str) else ", ".join(connect or ["the bus"])
    deadline = time.monotonic() + wait
    while True:
        try:
            return bus.open_session(config, f"{who}: cannot reach {where} within {wait:g} s")
        except HetcovError:
            if time.monotonic() >= deadline or parent_gone.is_set() or stop_signal.wait(0.5):
                raise


def read_spawned_key(fd=0):
    """The first line a master writes to a spawned agent's stdin: the run key in hex, or empty."""
    line = b""
    while not line.endswith(b"\n"):
        chunk = os.read(fd, 1)
        if not chunk:
            raise HetcovError("spawned agent: no run key line on stdin")
        line += chunk
    text = line.decode("ascii", "replace")
    return K.parse_key(text, "stdin") if text.strip() else None


def read_spawned_plan(fd=0):
    """The second line a master writes to a spawned agent's stdin: a decentralised team's plan
    (agents.outer.Plan, pickled, base64), or empty. The pipe is the master's own."""
    line = b""
    while not line.endswith(b"\n"):              # the master writes nothing after it
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            raise HetcovError("spawned agent: no plan line on stdin")
        line += chunk
    text = line.strip()
    return pickle.loads(base64.b64decode(text)) if text else None


def _bus_step(plan):
    from hetcov.agents.outer import BusStep     # the geometry and estimator: decentralised runs only
    return lambda host, session, prefix: BusStep(plan, host, session, prefix)


def run_agent(spec, connect, run, key_prefix, config_file=None, wait=30.0, key=None, spawned=False,
              linger=None, plan=None):
    """Host one agent until the run ends; returns the process exit code. `linger`: seconds to wait
    for a vanished master to come back (default: 0 when spawned, else `wait`). `plan`: a paced
    team's agents.outer.Plan for an agent started by hand (a spawned one reads it from stdin)."""
    stop_signal, parent_gone = threading.Event(), threading.Event()

    def on_signal(signum, _frame):
        stop_signal.set()

    # A spawned agent has a session of its own and no terminal: a SIGHUP reaching it is the
    # kernel's for a stopped process whose group was orphaned, and ends it at once (the default).
    for signum in STOP_SIGNALS:
        if not (spawned and signum == signal.SIGHUP):
            signal.signal(signum, on_signal)
    if spawned:
        key = read_spawned_key()
        plan = read_spawned_plan()
        if getattr(plan, "pace", None) is None:      # a paced team outlives its master
            _watch_parent(parent_gone)
    session = open_client_session(connect, config_file, f"agent {spec.id}", wait, stop_signal, parent_gone)
    host = None
    try:
        run_id = int(run, 16) if run else find_run(session, key_prefix, wait)
        refuse_duplicate(session, P.run_prefix(key_prefix, run_id), spec.id)
        if getattr(plan, "pace", None) is not None:
            from hetcov.agents.paced import run_paced    # paced decentralised teams only
            return run_paced(plan, spec, session, P.run_prefix(key_prefix, run_id), run_id, key, wait,
                             stop_signal)
        host = AgentHost(spec, session, P.run_prefix(key_prefix, run_id), run_id, key=key,
                         linger=(0.0 if spawned else wait) if linger is None else linger,
                         outer=None if plan is None else _bus_step(plan))
        host.serve(lambda: stop_signal.is_set() or parent_gone.is_set(), wait)
        if parent_gone.is_set() and host.reason == "interrupted":
            host.reason = "master gone"
        dropped = host.drop_summary()
        if dropped and host.exit_code != 2:      # exit 2 (refused, no key): the one line below
            print(f"hetcov agent {spec.id}: {dropped}", file=sys.stderr)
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
    parser.add_argument("--key-file", help="the run key (hex) in a file readable by its owner only")
    parser.add_argument("--spawned", action="store_true",
                        help="started by a master: the run key is the first line on stdin, and the "
                             "agent ends when stdin closes")
    args = parser.parse_args(argv)
    try:
        key = K.read_key_file(args.key_file) if args.key_file else None
        return run_agent(spec_from_json(args.spec), args.connect, args.run, args.key_prefix,
                         args.zenoh_config, args.wait, key=key, spawned=args.spawned)
    except HetcovError as exc:
        print(f"hetcov: error: {exc}", file=sys.stderr)
        return exc.exit_code


if __name__ == "__main__":
    sys.exit(main())
