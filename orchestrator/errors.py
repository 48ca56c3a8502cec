"""User-facing errors: one line, exit code 2, never a traceback."""

from contextlib import contextmanager


class HetcovError(Exception):
    """An error the user can fix (bad input, missing file). Printed as one line by the CLI."""

    exit_code = 2


class ScenarioError(HetcovError):
    """A bad scenario: names the file, the field and what was expected."""

    def __init__(self, file, field, message):
        self.file, self.field, self.message = str(file), field, message
        super().__init__(f"{self.file}: {field}: {message}" if field else f"{self.file}: {message}")


class RecordedFault(HetcovError):
    """A reading command on a run that a fault ended before it recorded anything to show: one line
    with the recorded reason, exit code 1 (the run's own exit code)."""

    exit_code = 1


class RunFault(Exception):
    """A fault in the middle of a run (agent lost, FMU error). The run directory records it."""


@contextmanager
def writing(where, hint=""):
    """Turn an OSError (read-only file system, no permission, disk full) while writing `where` into
    one HetcovError line naming the file."""
    try:
        yield
    except OSError as exc:
        name = exc.filename or where
        raise HetcovError(f"{name}: cannot write: {exc.strerror or exc}{hint}") from None
