"""Rewrite the generated tables of docs/benchmarks.md from docs/benchmarks.json (the rows that
`hetcov bench --json docs/benchmarks.json` wrote): the floors and every row.

    .venv/bin/hetcov bench --json docs/benchmarks.json && .venv/bin/python docs/bench_tables.py
"""
import json
import re
from pathlib import Path

DOCS = Path(__file__).resolve().parent


def _num(x):
    return "" if x is None else f"{x:.4g}"


def floors(rows):
    lines = ["| benchmark | n | method | measured ms | floor ms | holds | error |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("floor_ms") is None:
            continue
        err = "" if r.get("error") is None else f"{r['error']:.1e}"
        lines.append(f"| {r['benchmark']} | {r['n']} | {r['method']} | {_num(r['median_ms'])} | "
                     f"{r['floor_ms']:g} | {'yes' if r['within_floor'] else 'no'} | {err} |")
    return "\n".join(lines)


def every_row(rows):
    lines = ["| benchmark | n | method | median ms | error | detail |", "|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("skipped"):
            lines.append(f"| {r['benchmark']} | {r['n']} | {r['method']} | skipped: {r['skipped']} | | |")
            continue
        err = "" if r.get("error") is None else f"{r['error']:.1e}"
        detail = ", ".join(f"{k} {_num(r[k]) if isinstance(r[k], float) else r[k]}"
                           for k in ("p99_ms", "agents_lost", "dropped_messages", "resent", "step_bytes",
                                     "pose_bytes", "state_bytes", "state_delivered_bytes", "reference_error") if k in r)
        lines.append(f"| {r['benchmark']} | {r['n']} | {r['method']} | {_num(r['median_ms'])} | {err} | {detail} |")
    return "\n".join(lines)


def main():
    rows = json.loads((DOCS / "benchmarks.json").read_text())
    page = (DOCS / "benchmarks.md").read_text()
    for name, table in (("floors", floors(rows)), ("rows", every_row(rows))):
        pattern = re.compile(rf"(<!-- {name} -->\n).*?(<!-- end {name} -->)", re.S)
        if not pattern.search(page):
            raise SystemExit(f"docs/benchmarks.md has no <!-- {name} --> ... <!-- end {name} --> block")
        page = pattern.sub(lambda m: m.group(1) + table + "\n" + m.group(2), page)
    (DOCS / "benchmarks.md").write_text(page)


if __name__ == "__main__":
    main()
