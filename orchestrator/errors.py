"""User-facing errors: one line, exit code 2, never a traceback."""


class HetcovError(Exception):
    """An error the user can fix (bad input, missing file). Printed as one line by the CLI."""

    exit_code = 2


class ScenarioError(HetcovError):
    """A bad scenario: names the file, the field and what was expected."""

    def __init__(self, file, field, message):
        self.file, self.field, self.message = str(file), field, message
        super().__init__(f"{self.file}: {field}: {message}" if field else f"{self.file}: {message}")


class RunFault(Exception):
    """A fault in the middle of a run (agent lost, FMU error). The run directory records it."""
