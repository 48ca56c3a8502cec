"""Run keys: the shared secret that authenticates a run's messages (a keyed BLAKE2b tag, agents/protocol.py).

A key file holds 64 hex digits (32 random bytes) and a newline. hetcov creates key files readable by
their owner only (0600) and refuses to read one that others may read or write. A master that is not
given a key file makes a fresh key for every run; its spawned agents get it on their stdin pipe,
never on a command line or in a file others can read.
"""

import os
import secrets
import stat
from pathlib import Path

from hetcov.errors import HetcovError

from .protocol import KEY_SIZE


def new_key() -> bytes:
    return secrets.token_bytes(KEY_SIZE)


def parse_key(text, where):
    text = text.strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != KEY_SIZE:
        raise HetcovError(f"{where}: expected a run key of {2 * KEY_SIZE} hex digits "
                          f"(make one with `hetcov key FILE`)")
    return key


def write_key_file(path, key=None) -> bytes:
    """Create a key file (0600) with `key` or a new one; never overwrites an existing file."""
    path = Path(path)
    key = new_key() if key is None else key
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise HetcovError(f"{path} exists; a key file is never overwritten") from None
    except OSError as exc:
        raise HetcovError(f"cannot create the key file {path}: {exc.strerror}") from None
    with os.fdopen(fd, "w") as f:
        f.write(key.hex() + "\n")
    return key


def read_key_file(path) -> bytes:
    path = Path(path)
    try:
        mode = path.stat().st_mode
        text = path.read_text()
    except OSError as exc:
        raise HetcovError(f"key file {path}: {exc.strerror}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise HetcovError(f"key file {path} is accessible to others (mode {stat.S_IMODE(mode):04o}); "
                          f"`chmod 600 {path}`")
    return parse_key(text, f"key file {path}")
