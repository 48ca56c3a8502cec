"""A study's tables: results (one row per run) and stats (one row per point and field).

Rows are plain dicts in the plan's order; `csv_text` writes them with every float in its
shortest exact form, so the same runs give the same results.csv byte for byte. Nothing here
reads wall-clock time.
"""

import csv
import io
import math

from hetcov.results.reader import read_outer

from .fields import result_fields
from .stats import STAT_COLUMNS, describe

FINISHED = ("completed", "converged")     # runs whose results enter the statistics


def result_rows(study, states, records):
    """One row per planned run: run id, the point's axis values, rep (and seed), status, reason and
    every scalar summary field (the study's `fields` first). `states`: run id -> (state, summary);
    `records`: run id -> the last runs.jsonl record."""
    fields = list(study.spec.fields)
    rows, extra = [], []
    for planned in study.runs:
        run = planned.run
        row = {"run": run.id, **dict(run.point), "rep": run.rep}
        if study.seeded:
            row["seed"] = run.seed
        state, summary = states.get(run.id, (None, None))
        record = records.get(run.id)
        values = {}
        if summary is not None and state in ("complete", "fault", "unfinished"):
            row["status"], row["reason"] = summary.get("status"), summary.get("reason")
            values = result_fields(summary, read_outer(planned.dir))
        elif record is not None and record.get("status") == "error":
            row["status"], row["reason"] = "error", record.get("reason")
        else:
            row["status"], row["reason"] = "pending", "not run yet"
        for key in values:
            if key not in fields and key not in extra and key not in ("status", "reason"):
                extra.append(key)
        row.update({k: v for k, v in values.items() if k not in ("status", "reason")})
        rows.append(row)
    columns = study.run_columns() + ["run", "status", "reason"] + fields + extra
    columns = list(dict.fromkeys(["run"] + columns))
    return columns, [{c: row.get(c) for c in columns} for row in rows]


def stats_rows(study, rows):
    """One row per point (in plan order) and field: the point's axis values, field, runs (finished
    runs of the point), failed (faults and errors), and describe()'s statistics."""
    axes = study.point_columns
    points = {}
    for row in rows:
        points.setdefault(tuple(row[a] for a in axes), []).append(row)
    columns = axes + ["field", "runs", "failed"] + list(STAT_COLUMNS)
    out = []
    for key, group in points.items():
        done = [r for r in group if r["status"] in FINISHED]
        failed = sum(r["status"] in ("fault", "error") for r in group)
        for field in study.spec.fields:
            stats = describe([r.get(field) for r in done])
            out.append({**dict(zip(axes, key)), "field": field, "runs": len(done), "failed": failed,
                        **stats})
    return columns, out


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def csv_text(columns, rows):
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row.get(c)) for c in columns])
    return buf.getvalue()


def parquet_bytes(columns, rows):
    """The table as Parquet, or None without pyarrow."""
    try:
        # optional: results.parquet is written only when pyarrow is installed
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    arrays = {}
    for c in columns:
        values = [row.get(c) for row in rows]
        values = [None if isinstance(v, float) and not math.isfinite(v) else v for v in values]
        try:
            arrays[c] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            arrays[c] = pa.array([None if v is None else _cell(v) for v in values], type=pa.string())
    buf = pa.BufferOutputStream()
    pq.write_table(pa.table(arrays), buf)
    return buf.getvalue().to_pybytes()
