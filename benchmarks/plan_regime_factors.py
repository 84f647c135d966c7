"""The regime-aware step factors of `sweep plan`: measured steps over the end-time count.

For every settled point of the given sweeps (each a sweep file and a `sweep collect` CSV of it)
the ratio of the steps it took to `soft_wetting.sweep.plan.expected_steps` (the count to the end
time at the scene's step rule), grouped by the regime it settled in; the median and the largest
of each group are `STEADY_STEPS_FACTOR`, `SLIP_STEPS_FACTOR` and `SLIP_STEPS_FACTOR_MAX`. Also
how often the regime the plan expects (`plan.expected_regime`) is the one measured. Prints a
table and writes ``benchmarks/results/plan_regime_factors.csv``.

    .venv/bin/python benchmarks/plan_regime_factors.py \\
        demos/sweeps/phase_diagram_eta_s_reservoir.toml \\
        docs/figures/phase_diagram/eta_s_reservoir.csv \\
        demos/sweeps/phase_diagram_gamma_reservoir.toml \\
        docs/figures/phase_diagram/gamma_reservoir.csv
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

from soft_wetting.sweep import plan
from soft_wetting.sweep.report import write_csv
from soft_wetting.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]
SETTLED = ("steady", "stick_slip")


def ratios(sweep_path: Path, collected: Path) -> list[dict]:
    sweep = load_sweep(sweep_path)
    with collected.open(newline="") as fh:
        measured = {int(r["index"]): r for r in csv.DictReader(fh)
                    if r.get("state") == "done" and r.get("regime") in SETTLED}
    rows = []
    for point in sweep.points:
        got = measured.get(point.index)
        if got is None:
            continue
        count = plan.expected_steps(point.scene)
        expected, _, _ = plan.expected_regime(point.scene)
        rows.append({"sweep": sweep.name, "index": point.index,
                     "speed_ratio": point.scene.forcing.speed_ratio,
                     "onset": plan.onset_speed(point.scene), "regime": got["regime"],
                     "regime_expected": "steady" if expected == "fast_steady" else expected,
                     "steps": int(float(got["steps"])), "count": count,
                     "ratio": float(got["steps"]) / count})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pairs", nargs="+", type=Path, help="SWEEP CSV [SWEEP CSV ...]")
    args = ap.parse_args(argv)
    if len(args.pairs) % 2:
        sys.exit("give sweep files and collect CSVs in pairs")
    rows = [r for s, c in zip(args.pairs[::2], args.pairs[1::2], strict=True)
            for r in ratios(s, c)]
    if not rows:
        sys.exit("no settled point in these CSVs")
    print("| regime | points | median steps / count | least | largest |")
    print("|---|---|---|---|---|")
    for regime in SETTLED:
        got = [r["ratio"] for r in rows if r["regime"] == regime]
        if got:
            print(f"| {regime} | {len(got)} | {statistics.median(got):.2f} | {min(got):.2f} "
                  f"| {max(got):.2f} |")
    hits = sum(r["regime"] == r["regime_expected"] for r in rows)
    print(f"regime expected = regime measured at {hits} of {len(rows)} points; the misses:")
    for r in rows:
        if r["regime"] != r["regime_expected"]:
            print(f"  {r['sweep']} point {r['index']}: V̄ = {r['speed_ratio']:g} "
                  f"(onset {r['onset']:.3g}) expected {r['regime_expected']}, was {r['regime']}")
    print(f"written {write_csv(rows, ROOT / 'benchmarks' / 'results' / 'plan_regime_factors.csv')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
