"""Rewrite the README's study block from a real run of a shipped study on two worker processes.

The block of README.md between a line

    <!-- study: NAME -->

and the next `<!-- end -->` shows the timing, the statistics table and the figure of
`configs/studies/NAME.yaml`, run by `hetcov study --workers 2` in a fresh folder holding a copy of
the repository's configs/. The figure is copied to docs/figures/study_NAME.png. Unlike the
`<!-- output: ... -->` blocks (docs/readme_outputs.py) the times are shown, not masked: they are
what the block is for, so run this on an idle machine.

    .venv/bin/python docs/study_outputs.py                          # run, rewrite the block and the figure
    .venv/bin/python docs/study_outputs.py --study polar_vs_projection
"""

import argparse
import csv
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
FIGURES = ROOT / "docs" / "figures"
BLOCK = re.compile(r"^<!-- study: (?P<name>[\w.+-]+) -->\n(?P<body>.*?)^<!-- end -->$", re.M | re.S)
FIGURE = "by_{axis}.png"
LABELS = {"cost_centroid_final": "final H_centroid", "time_to_converge": "time to converge [s]",
          "settling_time": "settling time [s]", "time_outside": "time outside [s]"}
WORKERS = 2


def fmt(value):
    return f"{float(value):.4g}"


def cell(stat):
    """mean [95 % CI] (and how many runs have the field when not all do)."""
    runs, count = int(stat["runs"]), int(stat["count"])
    if not count:
        return f"none of {runs}"
    text = fmt(stat["mean"]) if count == 1 else \
        f"{fmt(stat['mean'])} [{fmt(stat['ci95_low'])}, {fmt(stat['ci95_high'])}]"
    return text + (f" ({count} of {runs})" if count != runs else "")


def table(stats_csv, axes):
    """The Markdown table: one row per point, one column per field."""
    with open(stats_csv) as f:
        rows = list(csv.DictReader(f))
    fields = list(dict.fromkeys(r["field"] for r in rows))
    points = {}
    for r in rows:
        points.setdefault(tuple(r[a] for a in axes), {})[r["field"]] = r
    lines = ["| " + " | ".join(axes + ["runs"] + [LABELS.get(f, f) for f in fields]) + " |",
             "|" + "---|" * (len(axes) + 1 + len(fields))]
    for key, stats in points.items():
        lines.append("| " + " | ".join(list(key) + [stats[fields[0]]["runs"]] + [cell(stats[f]) for f in fields])
                     + " |")
    return "\n".join(lines)


def machine():
    cpu = platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores"


def duration(seconds):
    minutes, sec = divmod(int(round(seconds)), 60)
    return f"{minutes} min {sec} s" if minutes else f"{seconds:.1f} s"


def run_study(name):
    """Run the study in a scratch folder; returns (body of the block, figure bytes)."""
    env = dict(os.environ, PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]),
               COLUMNS="100", PYTHONWARNINGS="ignore")
    env.pop("PYTHONPATH", None)
    with tempfile.TemporaryDirectory(prefix="hetcov-study-") as tmp:
        scratch = Path(tmp)
        shutil.copytree(ROOT / "configs", scratch / "configs", ignore=shutil.ignore_patterns("*.fmu", "__pycache__"))
        command = ["hetcov", "study", f"configs/studies/{name}.yaml", "--workers", str(WORKERS), "--out", "study",
                   "--quiet"]
        load = os.getloadavg()[0]
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "hetcov.cli", *command[1:]], cwd=scratch, env=env,
                              capture_output=True, text=True)
        whole = time.perf_counter() - start
        if proc.returncode != 0:
            raise SystemExit(f"study_outputs: {' '.join(command)} failed ({proc.returncode}):\n{proc.stderr}")
        out = scratch / "study"
        session = json.loads((out / "sessions.jsonl").read_text().splitlines()[-1])
        study = yaml.safe_load((out / "study.yaml").read_text())
        reps = study["repetitions"]["count"]
        axes = [a["name"] for a in study["axes"]]
        figure = (out / "figures" / FIGURE.format(axis=axes[0])).read_bytes()
        rate = 60 * session["ran"] / session["wall_time_s"]
        prose = (f"{session['ran']} runs in {duration(session['wall_time_s'])} on {WORKERS} worker processes "
                f"({rate:.3g} runs per minute; the whole command, checking and figures included, "
                f"{duration(whole)}), on {machine()} with a load average of {load:.2g} at the start, "
                f"{time.strftime('%Y-%m-%d')}. Mean [95 % confidence interval] over the {reps} runs of each "
                f"point:")
        body = (f"\n    $ {' '.join(command[:-3])}\n\n" + textwrap.fill(prose, 100) + "\n\n"
                f"{table(out / 'stats.csv', axes)}\n\n"
                f"![{name}: the fields by {axes[0]}](docs/figures/study_{name}.png)\n\n")
    return body, figure


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", help="only the block of this study")
    args = parser.parse_args(argv)
    text = README.read_text()
    found = [m for m in BLOCK.finditer(text) if not args.study or m["name"] == args.study]
    if not found:
        raise SystemExit("study_outputs: README.md has no <!-- study: NAME --> block" +
                         (f" for {args.study}" if args.study else ""))
    out, end = [], 0
    for match in found:
        print(f"study_outputs: running {match['name']} on {WORKERS} workers ...", file=sys.stderr, flush=True)
        body, figure = run_study(match["name"])
        (FIGURES / f"study_{match['name']}.png").write_bytes(figure)
        out += [text[end:match.start("body")], body]
        end = match.end("body")
    README.write_text("".join(out) + text[end:])
    print(f"study_outputs: {len(found)} block(s) rewritten", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
