"""The command line: every command of COMMANDS registers, and a command that cannot be imported is
an error, not a command silently missing."""

import subprocess
import sys

import pytest

from hetcov import cli


@pytest.mark.parametrize("name", cli.COMMANDS)
def test_every_command_registers(name, capsys):
    with pytest.raises(SystemExit) as info:
        cli.build_parser().parse_args([name, "--help"])
    assert info.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: hetcov {name}")


def test_the_help_lists_every_command():
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "--help"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    section = proc.stdout.split("COMMAND\n", 1)[1].split("\n\n", 1)[0]
    listed = [line.split()[0] for line in section.splitlines() if line.startswith("    ")
              and not line.startswith("     ")]
    assert listed == cli.COMMANDS


def test_a_missing_command_module_is_not_swallowed(monkeypatch):
    monkeypatch.setattr(cli, "COMMANDS", [*cli.COMMANDS, "no_such_command"])
    with pytest.raises(ModuleNotFoundError) as info:
        cli.build_parser()
    assert info.value.name == "hetcov.commands.no_such_command"


def test_a_command_with_a_broken_import_is_not_swallowed(monkeypatch, tmp_path):
    import hetcov.commands

    (tmp_path / "broken_command.py").write_text("import no_such_dependency_xyz\n\n"
                                               "def register(sub):\n    sub.add_parser('broken')\n")
    monkeypatch.setattr(hetcov.commands, "__path__", [*hetcov.commands.__path__, str(tmp_path)])
    monkeypatch.setattr(cli, "COMMANDS", ["run", "broken_command"])
    monkeypatch.delitem(sys.modules, "hetcov.commands.broken_command", raising=False)
    with pytest.raises(ModuleNotFoundError) as info:
        cli.build_parser()
    assert info.value.name == "no_such_dependency_xyz"
