"""Our small C libraries (the FMUs' batch stepper, the geometry kernels): compiled with the
system C compiler on first use and cached under a name that hashes everything that goes into them, so
a changed source or flag is compiled afresh and a cached library is never stale."""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .errors import HetcovError

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra"]
LIBRARY_SUFFIX = {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")


def cache_root() -> Path:
    """The root of hetcov's cache: $HETCOV_CACHE, default ~/.cache/hetcov."""
    return Path(os.environ.get("HETCOV_CACHE") or "~/.cache/hetcov").expanduser()


def find_compiler() -> list[str]:
    """The C compiler command: $CC if set, else the first of cc, gcc, clang on PATH."""
    if os.environ.get("CC"):
        cmd = shlex.split(os.environ["CC"])
        if cmd and shutil.which(cmd[0]):
            return cmd
        raise HetcovError(f"the C compiler CC={os.environ['CC']!r} was not found")
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return [name]
    raise HetcovError("no C compiler found (looked for $CC, cc, gcc, clang); install one, e.g. "
                      "`apt-get install gcc`, to build the agent FMUs")


def run_tool(cmd: list[str], cwd: Path, what: str) -> str:
    """Run a build command; its failure is one HetcovError naming `what` and the first lines it printed."""
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    except OSError as exc:
        raise HetcovError(f"{what}: cannot run {cmd[0]}: {exc.strerror}") from None
    if proc.returncode != 0:
        detail = (proc.stderr or proc.stdout).strip().splitlines()
        raise HetcovError(f"{what} failed: {' | '.join(detail[:5])}")
    return proc.stdout


def digest(files, flags=()) -> str:
    """sha256 of (name, content) of every file and of the flags."""
    h = hashlib.sha256()
    for name, path in files:
        try:
            data = Path(path).read_bytes()
        except OSError as exc:
            raise HetcovError(f"source missing: {path} ({exc.strerror})") from None
        h.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    h.update(" ".join([*CFLAGS, *flags]).encode())
    return h.hexdigest()


def shared_library(stem, source, inputs, directory, includes=(), flags=(), what=None) -> Path:
    """The shared library compiled from `source` (one C file) into `directory`, named by the digest of
    `inputs` ((name, path) of everything it depends on) and the flags; compiled first when missing
    (atomically: a temporary file renamed into place)."""
    directory = Path(directory)
    path = directory / f"{stem}-{digest(inputs, flags)[:16]}{LIBRARY_SUFFIX}"
    if path.is_file():
        return path
    cc = find_compiler()
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, partial = tempfile.mkstemp(prefix=f".{stem}-", suffix=LIBRARY_SUFFIX + ".part", dir=directory)
    except OSError as exc:
        raise HetcovError(f"cannot write to {directory}: {exc.strerror}") from None
    os.close(fd)
    try:
        args = [*CFLAGS, *flags, "-shared", "-fPIC"]
        for include in includes:
            args += ["-I", str(include)]
        run_tool(cc + args + ["-o", partial, str(source), "-lm"], directory, what or f"compiling {stem}")
        os.replace(partial, path)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise
    return path


def kernel_function(stem, source, symbol, argtypes, restype, what):
    """(the C function `symbol` of the one-file library `source`, compiled into hetcov's cache on first
    use, "") or (None, why) when it cannot be built or loaded: the geometry kernels, which numpy
    replaces where there is no C compiler."""
    try:
        path = shared_library(stem, source, [(Path(source).name, source)], cache_root() / "native", what=what)
        f = getattr(ctypes.CDLL(str(path)), symbol)
    except (HetcovError, OSError) as exc:
        return None, str(exc)
    f.argtypes, f.restype = argtypes, restype
    return f, ""
