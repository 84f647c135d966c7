"""Tables over a sweep's points: the expansion, the status of each point, the collected results."""

from __future__ import annotations

import csv
import statistics
from pathlib import Path
from typing import Any

from soft_wetting.errors import SceneError
from soft_wetting.reporting import LOG
from soft_wetting.sweep import plan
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


# the regime columns of `collect` (summary.json["regime"] of a coupled run, analysis/regime.py):
# the regime and its period, φ min/mean/max of each rotation measure, the contact-line speed
REGIME_KEYS = ("regime", "reason", "period_over_tau", "cycles", "transient_end_over_tau",
               "slip_fraction")
REGIME_SIGNALS = ("phi_iso_deg", "phi_force_deg", "phi_ridge_tip_deg", "v_cl")


def regime_columns(summary: dict[str, Any] | None,
                   run_dir: Path | None = None) -> dict[str, Any]:
    """regime, period, φ_min/mean/max per measure and the cost (steps, wall time) of a run.

    The regime is judged again from the run's metrics.csv by the current rule when `run_dir`
    holds it (`analysis.regime.analyse_run`, as the paper figures do), so that a collect CSV
    and the figures drawn from the same runs agree; summary.json's verdict, written by the rule
    of the day the run ended, is the fallback.
    """
    summary = summary or {}
    reg = summary.get("regime") if isinstance(summary.get("regime"), dict) else {}
    if reg and run_dir is not None and (run_dir / "metrics.csv").is_file() \
            and (run_dir / "scene.toml").is_file():
        from soft_wetting.analysis.regime import analyse_run

        try:
            reg = analyse_run(run_dir)
        except Exception as exc:  # noqa: BLE001 - one odd run keeps its summary's verdict
            LOG.warning("%s: regime not recomputed (%s); summary.json's is used", run_dir, exc)
    out: dict[str, Any] = {key: reg.get(key) for key in REGIME_KEYS}
    for sig in REGIME_SIGNALS:
        for stat in ("min", "mean", "max"):
            out[f"{sig}_{stat}"] = reg.get(f"{sig}_{stat}")
    out["steps"] = summary.get("steps")
    out["t_over_tau"] = summary.get("t_over_tau")
    out["wall_time_s"] = summary.get("wall_time_s")
    return out


def kept_rows(path: str | Path) -> dict[str, dict[str, str]]:
    """The done rows of an earlier `collect` CSV, by run_id (`collect_rows`'s ``keep``)."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"--keep {path}: no such file (an earlier `sweep collect` CSV)")
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    if rows and not {"run_id", "state"} <= set(rows[0]):
        raise SceneError(f"--keep {path}: not a `sweep collect` CSV (no run_id and state "
                         "columns)")
    return {r["run_id"]: r for r in rows if r.get("state") == "done"}


def collect_rows(sweep: Sweep, keep: str | Path | None = None) -> list[dict[str, Any]]:
    """One row per point: index, parameters, run_id, state, the regime columns
    (`regime_columns`), then every other scalar of summary.json.

    ``keep``: an earlier collect CSV. A point that has no run directory here (state pending: the
    scratch space was purged, or the runs were made on another machine) takes that CSV's row when
    the row is done and has the same run_id, i.e. the same resolved scene. Its ``source`` column
    names the file; the rows read from run directories say ``run``.
    """
    kept = kept_rows(keep) if keep is not None else {}
    rows = []
    for point in sweep.points:
        st = point_state(sweep, point)
        head = {"index": point.index, **point.parameters, "run_id": point.run_id}
        earlier = kept.get(point.run_id) if st.state == "pending" else None
        if earlier is not None:
            rows.append({**earlier, **head, "source": str(keep)})
            continue
        record = st.record or {}
        row: dict[str, Any] = {**head, "state": st.state, "source": "run",
                               "run_directory": str(sweep.run_dir(point)),
                               "task_exit_code": record.get("exit_code"),
                               "task_wall_time_s": record.get("wall_time_s"),
                               **regime_columns(st.summary, sweep.run_dir(point))}
        for key, value in summary_scalars(st.summary).items():
            row.setdefault(key, value)
        rows.append(row)
    return rows


def plan_rows(sweep: Sweep, memory_per_node: float, cores_per_node: int) -> list[dict[str, Any]]:
    """`sweep plan`: one row per point (cost on the sweep's `[run] ranks`)."""
    site = plan.slurm_seconds(sweep.slurm.time) if sweep.slurm.time else None
    rows = []
    for point, pp in zip(sweep.points, plan.plan_sweep(sweep), strict=True):
        row: dict[str, Any] = {"index": point.index, **point.parameters}
        if pp is None:
            row["note"] = "no estimate (plan_cost needs a gmsh tube scene)"
        else:
            row.update(fluid_dofs=round(pp.fluid_dofs), solid_dofs=round(pp.solid_dofs),
                       memory_gb=round(pp.memory_bytes / 1e9, 2), ranks=pp.ranks,
                       ranks_recommended=plan.recommended_ranks(point.scene, memory_per_node,
                                                                cores_per_node),
                       regime_expected=pp.regime, steps=round(pp.steps),
                       steps_max=round(pp.steps_max), s_per_step=round(pp.seconds_per_step, 3),
                       wall_h=round(pp.wall_s / 3600, 2), core_h=round(pp.core_hours, 2),
                       slurm_time=plan.slurm_time(plan.task_limit_s(pp, point.scene, site)))
        rows.append(row)
    return rows


def plan_summary(sweep: Sweep, nodes: int, cores_per_node: int,
                 memory_per_node: float) -> list[str]:
    """The sums under `sweep plan`'s table: core-hours, the wall time on `nodes` nodes."""
    plans = [p for p in plan.plan_sweep(sweep) if p is not None]
    if not plans:
        return [f"sweep '{sweep.name}': no point has an estimate"]
    total = sum(p.core_hours for p in plans)
    wall = plan.sweep_wall_s(plans, nodes, cores_per_node, sweep.slurm.max_concurrent)
    ranks = max(plan.recommended_ranks(p.scene, memory_per_node, cores_per_node)
                for p in sweep.points)
    lines = []
    mem = plan.slurm_megabytes(sweep.slurm.mem) if sweep.slurm.mem else None
    big = [p.index for p in plans if mem is not None and p.memory_bytes > mem * 1e6]
    if big:
        lines.append(f"warning: points {','.join(map(str, big))} need more than [slurm] mem = "
                     f"{sweep.slurm.mem} (up to {max(p.memory_bytes for p in plans) / 1e9:.3g} "
                     "GB): raise it or run them on more ranks")
    return lines + [
        f"sweep '{sweep.name}': {len(plans)} of {len(sweep.points)} points planned, "
        f"{sum(p.steps for p in plans):,.0f} steps, {total:,.1f} core-hours on "
        f"{sweep.run.ranks} rank(s) per point (steps of the expected regime; at most "
        f"{sum(max(p.steps_max, p.steps) for p in plans):,.0f}: steps_max, the Slurm limits' "
        "base)",
        f"wall time on {nodes} node(s) × {cores_per_node} cores: {wall / 3600:,.1f} h "
        f"(longest point {max(p.wall_s for p in plans) / 3600:,.1f} h)",
        f"ranks per point recommended: {ranks} (1 unless a point's memory exceeds "
        f"{plan.plan_cost.MEMORY_HEADROOM:.0%} of a core's share of "
        f"{memory_per_node / 1e9:.3g} GB per node)",
        _ranks_line(plans),
        f"model: steps ≈ {plan.STEPS_PER_DT_MAX:g}·end/dt_max (adaptive) × "
        f"{plan.STEADY_STEPS_FACTOR:g} (steady) or × {plan.SLIP_STEPS_FACTOR:g} (stick-slip: "
        f"{plan.SLIP_ONSET_OVER_ANALYTIC:g} × the analytical onset < V̄ ≤ {plan.SLIP_RETURN:g}) "
        "with stop_rule = settled, s per step ≈ "
        f"plan_cost's (translating frame) or {plan.STEP_TIME_FACTOR:g} × plan_cost's (lab "
        "frame) (docs/sweeps.md \"Cost model\")",
    ]


def _ranks_line(plans: list[plan.PointPlan]) -> str:
    """Why many 1-rank points beat fewer wide ones: the measured 2-rank speed-up at the sweep's
    median point."""
    dofs = statistics.median(p.fluid_dofs for p in plans)
    gain = plan.plan_cost.speed_up(dofs, 2)
    return (f"at the median point's {dofs:,.0f} fluid dofs a 2-rank point runs {gain:.2f}× "
            f"faster (measured, plan_cost.SPEED_UP_2_RANKS): two 1-rank points side by side "
            f"finish the sweep {2 / gain:.2f}× sooner than 2-rank points one after another")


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
