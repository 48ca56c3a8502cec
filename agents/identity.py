"""What an agent runs, as the master and the agent can both compute and compare it.

The identity of an agent is its kind, its model (our FMU of that kind: the digest of the sources it
is built from, the same on every machine; a user's FMU: the sha256 of the file's bytes), its FMU
parameters, its variable mapping and its start state. The master sends the run's identity of each
agent in INIT; the agent compares it with its own and refuses to join on any difference, naming it;
its READY carries the digest of the identity it runs.
"""

import hashlib
import json

from hetcov.contracts import INITIAL, AgentSpec
from hetcov.fmus.build import source_digest
from hetcov.fmus.cache import file_digest

PARTS = ("kind", "model", "parameters", "mapping", "start")


def _number(value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return value
    return float(value)


def _canonical(value):
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return _number(value)


def identity(spec: AgentSpec) -> dict:
    """{part: value} of one agent; raises OSError when its FMU file cannot be read."""
    if spec.fmu is None:
        model = f"hetcov {spec.kind} model, sources {source_digest(spec.kind)[:16]}"
    else:
        model = f"FMU sha256 {file_digest(spec.fmu)}"
    params = {k: v for k, v in spec.parameters.items() if k not in INITIAL}
    return {"kind": spec.kind, "model": model, "parameters": _canonical(params),
            "mapping": _canonical(spec.mapping or {}),
            "start": [_number(spec.parameters.get(name, 0.0)) for name in INITIAL]}


def encode(ident: dict) -> bytes:
    return json.dumps(ident, sort_keys=True, separators=(",", ":")).encode()


def digest(ident: dict) -> bytes:
    return hashlib.sha256(encode(ident)).digest()


def decode(data: bytes) -> dict:
    """The identity in an INIT; ValueError if it is not one."""
    ident = json.loads(data.decode())
    if not isinstance(ident, dict) or set(ident) != set(PARTS):
        raise ValueError("not an agent identity")
    return ident


def _show(value):
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."


def differences(mine: dict, run: dict) -> list:
    """What differs between this agent's identity and the run's, one phrase each."""
    out = []
    for part in PARTS:
        a, b = mine.get(part), run.get(part)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            for key in sorted(set(a) | set(b)):
                if a.get(key) != b.get(key):
                    out.append(f"{part} {key}: {_show(a.get(key, '-'))} here, {_show(b.get(key, '-'))} in the run")
        elif part == "model":
            out.append(f"model: {a} here, {b} in the run")
        else:
            out.append(f"{part}: {_show(a)} here, {_show(b)} in the run")
    return out
