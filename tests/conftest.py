"""Session set-up: matplotlib without a display, and a check that the tests leave no temporary files.

Before anything runs, TMPDIR (inherited by every subprocess: `hetcov run`, agent processes, FMU
builders) and Python's tempfile.tempdir point at a fresh folder of this session, `hetcov-tests-*` in
the system temp folder. pytest's own tmp_path folders go to its `basetemp` subfolder (unless
--basetemp is given). When the session ends, anything else left in that folder is a leak: the names
are printed and the session fails. A clean, passing session removes the folder; otherwise it is kept
for inspection and its path printed.

A session started in the background by a shell (`make test &`) inherits SIGINT ignored, and so would
every process it starts: the Ctrl-C tests' runs would never see their SIGINT. The session therefore
gives SIGINT its default handler back first (exec resets a handler, not an ignore, for children).
"""

import os
import shutil
import signal
import tempfile
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

SESSION_TMP = Path(tempfile.mkdtemp(prefix="hetcov-tests-"))
BASETEMP = "basetemp"
os.environ["TMPDIR"] = str(SESSION_TMP)
tempfile.tempdir = str(SESSION_TMP)


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config):
    if config.option.basetemp is None:
        config.option.basetemp = str(SESSION_TMP / BASETEMP)


def leftovers(folder=SESSION_TMP):
    """What the session left in its temp folder, pytest's basetemp aside."""
    return sorted(p.name for p in Path(folder).iterdir() if p.name != BASETEMP)


def _say(session, line):
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if reporter is not None:
        reporter.write_line(line, red=True, bold=True)
    else:
        print(line)


def pytest_sessionfinish(session, exitstatus):
    left = leftovers()
    if left:
        shown = ", ".join(left[:20]) + (f", ... ({len(left)} in all)" if len(left) > 20 else "")
        _say(session, f"\nFAILED: the tests left temporary files behind in {SESSION_TMP}: {shown}")
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
    if not left and exitstatus in (pytest.ExitCode.OK, pytest.ExitCode.NO_TESTS_COLLECTED):
        shutil.rmtree(SESSION_TMP, ignore_errors=True)
    else:
        _say(session, f"this session's temporary folder is kept for inspection: {SESSION_TMP}")
