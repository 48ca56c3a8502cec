"""zenoh session configuration for hetcov: loopback, no multicast scouting, explicit endpoints.

User/password authentication and TLS are zenoh's own: pass a zenoh configuration file (JSON5, e.g.
`transport/auth/usrpwd` with `user`/`password`, or `transport/link/tls` with `root_ca_certificate`
and a `tls/host:port` endpoint) and hetcov layers only the session mode and the endpoints it was
given on top of it. Multicast scouting is always off: every session names its peers explicitly.
"""

import json
import socket
import sys
import threading
import traceback
from pathlib import Path

import zenoh

from hetcov.errors import HetcovError

from . import protocol as P

_RELIABILITY = {"reliable": zenoh.Reliability.RELIABLE, "best_effort": zenoh.Reliability.BEST_EFFORT}
_CONGESTION = {"drop": zenoh.CongestionControl.DROP, "block": zenoh.CongestionControl.BLOCK}
_PRIORITY = {"interactive_high": zenoh.Priority.INTERACTIVE_HIGH, "data": zenoh.Priority.DATA}


def free_endpoint(host="127.0.0.1"):
    """A tcp endpoint on a port the OS reports free right now."""
    with socket.socket() as s:
        s.bind((host, 0))
        return f"tcp/{host}:{s.getsockname()[1]}"


def make_config(mode="peer", listen=(), connect=(), config_file=None, auth_file=None):
    """A zenoh.Config: the user's file (if any), then mode, scouting off and the given endpoints."""
    if config_file:
        path = Path(config_file)
        if not path.is_file():
            raise HetcovError(f"zenoh config file {path} not found")
        try:
            config = zenoh.Config.from_file(str(path))
        except Exception as exc:
            raise HetcovError(f"zenoh config file {path}: {_first_line(exc)}") from None
    else:
        config = zenoh.Config()
    _insert(config, "mode", mode)
    _insert(config, "scouting/multicast/enabled", False)
    if listen and mode != "client":
        _insert(config, "listen/endpoints", list(_as_list(listen)))
    elif mode == "client" or not config_file:
        _insert(config, "listen/endpoints", [])
    if connect:
        _insert(config, "connect/endpoints", list(_as_list(connect)))
    if auth_file:
        path = Path(auth_file)
        if not path.is_file():
            raise HetcovError(f"credentials file {path} not found")
        _insert(config, "transport/auth/usrpwd/dictionary_file", str(path.resolve()))
    return config


def callback(function):
    """A zenoh subscriber handler that runs `function` directly on zenoh's receiving thread. (zenoh's
    default runs Python callbacks on a helper thread of its own, which is not a daemon thread: a
    process whose session was not closed would then never exit.) Keep such functions short: while
    one runs, that link delivers nothing else. A callback may publish with congestion control
    `drop` (the put returns at once, at worst after 1 ms on a full queue); one that publishes
    with `block` waits for its queue and so holds up everything behind it on that link: only the
    one-off messages sent just before a process ends (FAULT, REFUSE) do that."""
    def run(sample):
        if threading.get_ident() not in _KEPT:
            _keep_thread_state()
        function(sample)

    return zenoh.handlers.Callback(run, indirect=False)


_KEPT = set()


def _keep_thread_state():
    """Keep the Python thread state of the zenoh thread this runs on. zenoh's threads are not
    Python's: each callback takes the interpreter with PyGILState_Ensure and gives it back with
    PyGILState_Release, which creates a thread state for the call and destroys it after (about 12 us
    of a 60 us echo answer). One Ensure never released keeps the state for the thread's life, and
    every later Release only lets the interpreter go."""
    _KEPT.add(threading.get_ident())
    if _PYTHONAPI is not None:
        _PYTHONAPI.PyGILState_Ensure()


def _python_api():
    try:
        import ctypes                                # CPython's own C API; absent elsewhere
        return ctypes.pythonapi
    except (ImportError, AttributeError):
        return None


_PYTHONAPI = _python_api()


def drained_subscriber(session, key, function, name, capacity=4096):
    """A subscriber whose samples zenoh queues in its own channel and one Python thread (`name`, a
    daemon) passes to `function` in order; it ends when the subscriber is undeclared. For a process
    that receives many messages at once (the master: every agent answers every step): zenoh's
    receiving threads then never take Python's lock, where with callbacks on them they queue for it
    (measured with 15 agent processes on 2 cores: a fifth less CPU in the master per step). A full
    channel holds up the link it came on, as a slow callback would."""
    subscriber = session.declare_subscriber(key, zenoh.handlers.FifoChannel(capacity))

    def drain():
        for sample in subscriber:
            try:
                function(sample)
            except Exception:                       # as zenoh does for a callback: report, go on
                traceback.print_exc(file=sys.stderr)

    threading.Thread(target=drain, name=name, daemon=True).start()
    return subscriber


def publisher(session, key, kind):
    """A publisher with the quality of service of message type `kind` (protocol.QOS)."""
    reliability, congestion, priority, express = P.QOS[kind]
    return session.declare_publisher(key, reliability=_RELIABILITY[reliability],
                                     congestion_control=_CONGESTION[congestion],
                                     priority=_PRIORITY[priority], express=express)


def open_session(config, what="zenoh session"):
    try:
        return zenoh.open(config)
    except Exception as exc:
        text = _first_line(exc)
        if text.startswith("Unable to connect"):
            text += " (nothing listening there, or its user/password or TLS check refused this session)"
        raise HetcovError(f"{what}: {text}") from None


def _insert(config, key, value):
    try:
        config.insert_json5(key, json.dumps(value))
    except Exception as exc:
        raise HetcovError(f"zenoh config {key}={value!r}: {_first_line(exc)}") from None


def _as_list(value):
    return [value] if isinstance(value, str) else value


def _first_line(exc):
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text.split(" at /")[0].strip()
