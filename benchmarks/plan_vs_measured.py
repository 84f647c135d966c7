"""`sweep plan`'s a-priori cost of each point against what the point took: steps and wall time.

Joins the plan of a sweep (`soft_wetting.sweep.report.plan_rows`: the cost model of
`soft_wetting.plan_cost` and `soft_wetting.sweep.plan`, no mesh built) with a `sweep collect` CSV
of the same sweep (the done points' ``steps`` and ``wall_time_s``, the run's loop plus set-up as
its summary.json reports it), prints one row per done point, the median and the median absolute
error of each, and writes ``benchmarks/results/plan_vs_measured_<sweep>.csv``. The measured times
are what the runs took where they ran (state the machine and its load with the numbers).

    .venv/bin/python benchmarks/plan_vs_measured.py \\
        demos/sweeps/phase_diagram_eta_s_reservoir.toml \\
        docs/figures/phase_diagram/eta_s_reservoir.csv
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

from soft_wetting.sweep.report import plan_rows, write_csv
from soft_wetting.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]


def _number(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def compare(sweep_path: Path, collected: Path) -> list[dict]:
    sweep = load_sweep(sweep_path)
    with collected.open(newline="") as fh:
        measured = {int(r["index"]): r for r in csv.DictReader(fh) if r.get("state") == "done"}
    rows = []
    for planned in plan_rows(sweep, memory_per_node=24.0, cores_per_node=2):
        got = measured.get(planned["index"])
        if got is None or "steps" not in planned:
            continue
        steps, wall = _number(got.get("steps")), _number(got.get("wall_time_s"))
        plan_wall = planned["steps"] * planned["s_per_step"]
        rows.append({**{k: planned[k] for k in planned if k not in ("note",)},
                     "steps_measured": steps, "wall_s_planned": plan_wall,
                     "wall_s_measured": wall,
                     "steps_error": planned["steps"] / steps - 1.0,
                     "wall_error": plan_wall / wall - 1.0,
                     "regime": got.get("regime", "")})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path)
    ap.add_argument("collected", type=Path, help="a `sweep collect` CSV of that sweep")
    args = ap.parse_args(argv)
    rows = compare(args.sweep, args.collected)
    if not rows:
        sys.exit(f"{args.collected}: no done point of {args.sweep} with a plan")
    keys = [k for k in rows[0] if "." in k]  # the swept parameters
    print("| " + " | ".join([*keys, "regime plan", "regime", "steps plan", "steps run", "error",
                             "wall plan [s]", "wall run [s]", "error"]) + " |")
    print("|" + "---|" * (len(keys) + 8))
    for r in rows:
        print("| " + " | ".join([*(f"{r[k]:g}" if isinstance(r[k], float) else str(r[k])
                                   for k in keys), r["regime_expected"], r["regime"],
                                 f"{r['steps']}", f"{r['steps_measured']:.0f}",
                                 f"{r['steps_error']:+.0%}", f"{r['wall_s_planned']:.0f}",
                                 f"{r['wall_s_measured']:.0f}", f"{r['wall_error']:+.0%}"])
              + " |")
    for name in ("steps_error", "wall_error"):
        errors = [r[name] for r in rows]
        print(f"{name}: median {statistics.median(errors):+.0%}, median |error| "
              f"{statistics.median(abs(e) for e in errors):.0%} over {len(rows)} points")
    out = ROOT / "benchmarks" / "results" / f"plan_vs_measured_{args.sweep.stem}.csv"
    print(f"written {write_csv(rows, out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
