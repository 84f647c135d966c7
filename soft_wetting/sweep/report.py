"""Tables over a sweep's points: the expansion, the status of each point, the collected results."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from soft_wetting.sweep.spec import Sweep, flatten, format_value
from soft_wetting.sweep.state import point_state

SCALARS = (int, float, str, bool)


def summary_scalars(summary: dict[str, Any] | None) -> dict[str, Any]:
    """The scalar entries of a summary.json, nested tables flattened to dotted keys."""
    if not summary:
        return {}
    return {k: v for k, v in flatten(summary).items() if v is None or isinstance(v, SCALARS)}


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, str):
        return value
    return format_value(value)


def expansion_rows(sweep: Sweep) -> list[dict[str, Any]]:
    return [{"index": p.index, **p.parameters, "run_id": p.run_id} for p in sweep.points]


def status_rows(sweep: Sweep) -> list[dict[str, Any]]:
    """index, parameters, run_id, state, detail and the `[run] report` keys of summary.json."""
    rows = []
    for point in sweep.points:
        st = point_state(sweep, point)
        results = summary_scalars(st.summary)
        rows.append({"index": point.index, **point.parameters, "run_id": point.run_id,
                     "state": st.state, "detail": st.detail,
                     **{key: results.get(key) for key in sweep.run.report}})
    return rows


def collect_rows(sweep: Sweep) -> list[dict[str, Any]]:
    """One row per point: index, parameters, run_id, state, then every scalar of summary.json."""
    rows = []
    for point in sweep.points:
        st = point_state(sweep, point)
        record = st.record or {}
        row: dict[str, Any] = {"index": point.index, **point.parameters, "run_id": point.run_id,
                               "state": st.state, "run_directory": str(sweep.run_dir(point)),
                               "task_exit_code": record.get("exit_code"),
                               "task_wall_time_s": record.get("wall_time_s")}
        for key, value in summary_scalars(st.summary).items():
            row.setdefault(key, value)
        rows.append(row)
    return rows


def columns(rows: list[dict[str, Any]]) -> list[str]:
    """The union of the rows' keys, in order of first appearance."""
    out: dict[str, None] = {}
    for row in rows:
        for key in row:
            out.setdefault(key, None)
    return list(out)


def format_table(rows: list[dict[str, Any]], drop_empty: bool = False) -> str:
    """Aligned text columns; `drop_empty` leaves out columns with no value in any row."""
    if not rows:
        return "(no points)"
    cols = columns(rows)
    if drop_empty:
        cols = [c for c in cols if any(_cell(r.get(c)) for r in rows)]
    cells = [[_cell(r.get(c)) for c in cols] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True)).rstrip()]
    lines += ["  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)).rstrip()
              for row in cells]
    return "\n".join(lines)


def write_csv(rows: list[dict[str, Any]], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = columns(rows)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, cols)
        writer.writeheader()
        for row in rows:
            writer.writerow({c: "" if row.get(c) is None else
                             (repr(row[c]) if isinstance(row[c], float) else row[c])
                             for c in cols})
    return path
