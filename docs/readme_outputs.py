"""Rewrite the printed outputs in README.md from real runs (and check that they are current).

Every block of README.md between a line

    <!-- output: COMMAND && COMMAND ... -->

and the next line `<!-- end -->` is the output of those commands, run one after the other by bash in
a fresh folder that holds a copy of the repository's configs/. Each command is shown as
`$ COMMAND` followed by what it printed (stdout and stderr together); a command written `@COMMAND`
runs without being shown (set-up, e.g. building example FMUs). `hetcov` and `python` are the ones of
the Python that runs this script. Wall-clock times are masked (`wall … s`) and the scratch folder's
path removed, so the blocks only change when results change.

    .venv/bin/python docs/readme_outputs.py            # rewrite README.md in place
    .venv/bin/python docs/readme_outputs.py --check    # exit 1 naming the blocks that differ
    .venv/bin/python docs/readme_outputs.py --list     # the blocks' commands
"""

import argparse
import difflib
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BLOCK = re.compile(r"^(?P<indent> *)<!-- output: (?P<commands>.+?) -->\n(?P<body>.*?)^(?P=indent)<!-- end -->$",
                   re.M | re.S)
WALL = re.compile(r"\bwall [0-9][0-9.e+-]* s\b")
TIMEOUT = 900


def blocks(text):
    """[(commands, current body, match)] of every output block in `text`."""
    return [(m["commands"], m["body"], m) for m in BLOCK.finditer(text)]



def split(commands):
    return [c.strip() for c in commands.split(" && ") if c.strip()]


def mask(text, scratch):
    text = text.replace(f"{scratch}/", "").replace(str(scratch), ".")
    text = WALL.sub("wall … s", text)
    return "\n".join(line.rstrip() for line in text.splitlines())


def run_block(commands, indent=""):
    """The block body (Markdown: a code block indented by 4 more spaces than the marker, between
    blank lines) of `commands`."""
    env = dict(os.environ, PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]),
               COLUMNS="100", PYTHONWARNINGS="ignore")
    env.pop("PYTHONPATH", None)
    lines = []
    with tempfile.TemporaryDirectory(prefix="hetcov-readme-") as tmp:
        scratch = Path(tmp).resolve()
        shutil.copytree(ROOT / "configs", scratch / "configs",
                        ignore=shutil.ignore_patterns("*.fmu", "__pycache__"))
        for command in split(commands):
            shown = not command.startswith("@")
            command = command.lstrip("@").strip()
            proc = subprocess.run(["bash", "-c", command], cwd=scratch, env=env, text=True,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=TIMEOUT)
            if not shown:
                if proc.returncode != 0:
                    raise RuntimeError(f"set-up command failed ({proc.returncode}): {command}\n{proc.stdout}")
                continue
            lines.append(f"$ {command}")
            lines += [line for line in mask(proc.stdout, scratch).splitlines()]
    return "\n" + "".join(f"{indent}    {line}\n" if line else "\n" for line in lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 when a block differs")
    parser.add_argument("--list", action="store_true", help="print the blocks' commands")
    parser.add_argument("--only", metavar="TEXT", help="only blocks whose commands contain TEXT")
    args = parser.parse_args(argv)
    text = README.read_text()
    found = [b for b in blocks(text) if not args.only or args.only in b[0]]
    if args.list:
        for commands, _, _ in found:
            print(commands)
        return 0
    stale, out, end = [], [], 0
    for commands, body, match in found:
        print(f"readme_outputs: {commands}", file=sys.stderr, flush=True)
        new = run_block(commands, match["indent"])
        if new != body:
            stale.append(commands)
            if args.check:
                sys.stdout.writelines(difflib.unified_diff(body.splitlines(True), new.splitlines(True),
                                                           "README.md", "now", n=1))
        out += [text[end:match.start("body")], new]
        end = match.end("body")
    if args.check:
        for commands in stale:
            print(f"stale: {commands}")
        return 1 if stale else 0
    README.write_text("".join(out) + text[end:])
    print(f"readme_outputs: {len(stale)} of {len(found)} blocks rewritten", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
