"""One coupled scene on 1 and on 2 ranks: the speed-up and where each run's time goes.

Runs ``mpiexec -n R soft-wetting run SCENE`` for each rank count with steps of a fixed size (the
scene's own mesh and physics), then reads each run's ``summary.json["time_breakdown_s"]`` (the
coupled driver's decomposition: fluid solve, wall force, solid solve, solid io, transfer, mesh
motion, coupler, accept, observables, output, other) and the per-step wall times of its
metrics.csv. Prints a table and writes ``benchmarks/results/ranks_breakdown_<name>.csv`` (NAME:
``--name``, default the scene's stem).
Run the rank counts one after the other on an otherwise idle machine.

    .venv/bin/python benchmarks/ranks_breakdown.py demos/scenes/paper_point.toml --steps 5
    .venv/bin/python benchmarks/ranks_breakdown.py demos/scenes/stick_slip.toml --dt 0.05 \\
        --steps 20 --name stick_slip_v2 --set forcing.speed_ratio=2.0
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from soft_wetting.io.launch import timed_run
from soft_wetting.sweep.report import write_csv

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "results" / "ranks_breakdown"


def run(scene: Path, ranks: int, steps: int, dt: float, overrides: list[str],
        name: str) -> Path:
    """Run the scene (with `overrides`) on `ranks` ranks for `steps` steps of `dt` τ; its run
    directory."""
    sets = [*overrides, f"time.dt_over_tau={dt!r}", f"time.dt_max_over_tau={dt!r}",
            "time.adaptive=true", f"time.end_time_over_tau={steps * dt!r}",
            "time.stop_rule=end_time"]
    return timed_run(scene, sets, RUNS, f"{name}_{ranks}ranks", ranks)


def row(run_dir: Path, ranks: int) -> dict:
    summary = json.loads((run_dir / "summary.json").read_text())
    with open(run_dir / "metrics.csv") as fh:
        wall = [float(r["wall_time_s"]) for r in csv.DictReader(fh) if int(r["step"]) > 0]
    per_step = np.diff([0.0, *wall])
    out = {"ranks": ranks, "fluid_dofs": summary["fluid_dofs"],
           "solid_dofs": summary["solid_dofs"], "steps": summary["steps"],
           "retries": summary["retries"], "loop_s": summary["loop_wall_time_s"],
           "first_step_s": float(per_step[0]),
           "later_step_median_s": float(np.median(per_step[1:])) if per_step.size > 1
           else float("nan")}
    out.update({f"{k} [s]": v for k, v in summary["time_breakdown_s"].items()})
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene", type=Path)
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--dt", type=float, default=0.005, help="step [τ]")
    parser.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="a scene override (repeatable)")
    parser.add_argument("--name", help="the CSV's and the runs' name (default: the scene's)")
    args = parser.parse_args(argv)
    name = args.name or args.scene.stem
    rows = [row(run(args.scene, r, args.steps, args.dt, args.overrides, name), r)
            for r in args.ranks]
    base = rows[0]["later_step_median_s"]
    for r in rows:
        r["speed_up"] = base / r["later_step_median_s"]
    cols = list(rows[0])
    print(" | ".join(cols))
    for r in rows:
        print(" | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols))
    out = ROOT / "benchmarks" / "results" / f"ranks_breakdown_{name}.csv"
    print(f"wrote {write_csv(rows, out)}")


if __name__ == "__main__":
    main()
