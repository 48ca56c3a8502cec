"""How runs end: SIGTERM and SIGHUP like Ctrl-C, and a summary that agrees with the events when
agents are lost, also in the step that ends the run."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from zenoh_support import command_line, gone

ROOT = Path(__file__).resolve().parents[1]
CH3 = ROOT / "configs" / "thesis" / "ch3_uniform_random.yaml"


def start(out, *args):
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "run", str(CH3), "--out", str(out),
                             "--set", "timing.stop_time=600", "--set", "timing.tolerance=0", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 90
    while not ((out / "agents.csv").exists() and (out / "agents.csv").stat().st_size > 2000):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)
    return proc


def events(out):
    return [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]


@pytest.mark.slow
@pytest.mark.parametrize("transport, signame, code", [("inprocess", "SIGTERM", 143), ("inprocess", "SIGHUP", 129),
                                                      ("zenoh", "SIGTERM", 143)])
def test_a_stop_signal_ends_the_run_like_ctrl_c(tmp_path, transport, signame, code):
    out = tmp_path / "run"
    proc = start(out, "--transport", transport)
    pids = []
    if transport == "zenoh":
        run_id = json.loads((out / "bus.json").read_text())["run_id"]
        pids = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit() and _is_agent(p, run_id)]
        assert len(pids) == 15
    proc.send_signal(getattr(signal, signame))
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == code, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["signal"] == signame
    assert signame in summary["reason"] and summary["steps"] > 0
    last = events(out)[-1]
    assert last["event"] == "stop" and last["status"] == "interrupted" and signame in last["reason"]
    assert f"interrupted (stopped by {signame}" in stdout
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and not all(gone(pid) for pid in pids):
        time.sleep(0.05)
    assert all(gone(pid) for pid in pids)                       # the agents were told to stop
    assert not (out / "bus.json").exists() and not (out / "run.key").exists()


def _is_agent(entry, run_id):
    argv = command_line(entry.name)
    return bool(argv) and "hetcov.agents.host" in argv and run_id in argv and not gone(int(entry.name))


@pytest.mark.slow
def test_losing_every_agent_at_once_is_in_the_summary_the_events_and_the_closing_lines(tmp_path):
    out = tmp_path / "run"
    proc = start(out, "--transport", "zenoh")
    run_id = json.loads((out / "bus.json").read_text())["run_id"]
    pids = [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit() and _is_agent(p, run_id)]
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "every agent lost" in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "fault"
    lost = {a["id"]: a["time"] for a in summary["agents_lost"]}
    assert sorted(lost) == list(range(15))
    assert not any(a["alive"] for a in summary["agents"])
    recorded = {e["id"]: e["t"] for e in events(out) if e["event"] == "agent_lost"}
    assert recorded == lost
    closing = next(line for line in stdout.splitlines() if line.strip().startswith("agents lost"))
    for i, t in lost.items():
        assert f"{i} at t={t:.6g}" in closing
    with open(out / "agents.csv") as f:
        rows = [r for r in csv.DictReader(f)]
    dead = [r for r in rows if r["alive"] == "0"]
    for row in dead:                                   # a lost agent's row: last seen position, no velocity
        assert math.isnan(float(row["vx"])) and math.isnan(float(row["vy"]))
    frozen = {}
    for row in dead:                                   # ... the same one in every row after the loss
        assert frozen.setdefault(row["id"], (row["x"], row["y"])) == (row["x"], row["y"])
