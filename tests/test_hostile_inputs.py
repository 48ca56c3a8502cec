"""The hostile-input corpus: every file in tests/hostile/ is something a user could hand hetcov by
mistake (or on purpose), and each must end in exactly one line on stderr, `hetcov: error: ...`,
containing the expected fragment, with the expected exit code, nothing on stdout, and nothing
written.

Each file starts with comment lines that say what to expect:

    # exit: 2                         the exit code
    # error: FRAGMENT                 text the one line must contain
    # args: run {file} --out {tmp}/run   the command line (default: this one); {file} is the file
                                      itself, {here} the corpus folder, {tmp} a fresh folder
    # note: ...                       why the case is there (optional)

The cases run in-process through hetcov.cli.main (fast); a few run as real `hetcov` processes to
show that no traceback reaches the terminal either.
"""

import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from hetcov import cli

HERE = Path(__file__).resolve().parent / "hostile"
DEFAULT_ARGS = "run {file} --out {tmp}/run"
CASES = sorted(HERE.glob("*.yaml"))


def expectations(path):
    meta = {}
    for line in path.read_bytes().splitlines():
        if not line.startswith(b"# "):
            break
        key, _, value = line[2:].decode().partition(": ")
        meta[key] = value
    return int(meta["exit"]), meta["error"], meta.get("args", DEFAULT_ARGS)


def command(path, tmp):
    _, _, args = expectations(path)
    return [part.format(file=path, here=HERE, tmp=tmp) for part in shlex.split(args)]


def test_the_corpus_is_large_and_well_formed():
    assert len(CASES) >= 100
    for path in CASES:
        code, fragment, args = expectations(path)
        assert code in (1, 2) and fragment, path.name
        assert args.split()[0] in cli.COMMANDS or "unknown_command" in path.name, path.name


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_hostile_input_gives_one_line(path, tmp_path, monkeypatch, capsys):
    code, fragment, _ = expectations(path)
    monkeypatch.chdir(tmp_path)            # a case that wrongly ran would write runs/ here, not in the tree
    try:
        returned = cli.main(command(path, tmp_path))
    except SystemExit as exc:             # argparse's usage errors
        returned = exc.code
    out, err = capsys.readouterr()
    assert (returned, err.count("\n")) == (code, 1), err
    assert err.startswith("hetcov: error: ") and fragment in err, err
    assert "Traceback" not in err and out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "a refused input wrote files"


SUBPROCESS = ["yaml_alias_bomb", "yaml_deep_nesting", "placement_count_100000", "transport_key_prefix_wildcards",
              "set_negative_index", "out_is_a_file", "auth_empty_password", "bench_only_nosuch"]


@pytest.mark.parametrize("name", SUBPROCESS)
def test_hostile_input_through_a_real_process(name, tmp_path):
    (path,) = HERE.glob(f"*_{name}.yaml")
    code, fragment, _ = expectations(path)
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", *command(path, tmp_path)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == code and proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and fragment in proc.stderr, proc.stderr
