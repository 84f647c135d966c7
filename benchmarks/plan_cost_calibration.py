"""Measure what a coupled run needs on this machine, for the cost model of `soft_wetting.plan_cost`.

    PYTHONPATH=$PWD .venv/bin/python benchmarks/plan_cost_calibration.py NAME SCENE [--set K=V ...]
        [--steps 4] [--ranks 2]

Meshes and runs SCENE for a few fixed steps on RANKS ranks (`mpiexec ... soft-wetting run`, fields,
checkpoints and figures off), and appends one row to benchmarks/results/plan_cost.csv: the
a-priori estimate (cells, dofs), the real dofs of the run, the peak RSS summed over the ranks
(GNU time per rank) and the median wall time of the steps after the first.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "plan_cost.csv"
BIN = Path(sys.executable).parent


def main() -> None:
    from soft_wetting.config import load_scene
    from soft_wetting.plan_cost import estimate

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("name")
    parser.add_argument("scene")
    parser.add_argument("--set", dest="overrides", action="append", default=[])
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--ranks", type=int, default=2)
    args = parser.parse_args()
    scene = load_scene(args.scene, args.overrides)
    est = estimate(scene, ranks=args.ranks)
    dt = scene.time.dt_over_tau
    sets = [*args.overrides, "time.adaptive=false", f"time.end_time_over_tau={dt * args.steps}",
            "output.fields_every=0", "output.checkpoint_every=0", "output.figures=false"]
    with tempfile.TemporaryDirectory() as out:
        cmd = [str(BIN / "mpiexec"), "-n", str(args.ranks), "/usr/bin/time", "-f",
               "peak_rss_kb %M", str(BIN / "python"), "-m", "soft_wetting", "run", args.scene,
               "--out", out, *[x for s in sets for x in ("--set", s)]]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
        if proc.returncode != 0:
            sys.exit(f"run failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
        rss = [int(k) * 1024 for k in re.findall(r"peak_rss_kb (\d+)", proc.stderr)]
        (run_dir,) = Path(out).iterdir()
        summary = json.loads((run_dir / "summary.json").read_text())
        with open(run_dir / "metrics.csv") as fh:
            walls = [float(r["wall_time_s"]) for r in csv.DictReader(fh)]
    steps = [b - a for a, b in zip(walls, walls[1:], strict=False)]
    row = dict(name=args.name, ranks=args.ranks, est_fluid_cells=round(est.fluid.cells),
               est_fluid_dofs=round(est.fluid_dofs), fluid_dofs=summary["fluid_dofs"],
               est_solid_dofs=round(est.solid_dofs), solid_dofs=summary["solid_dofs"],
               peak_rss_total_gb=round(sum(rss) / 1e9, 3), est_memory_gb=round(
                   est.memory_bytes / 1e9, 3),
               first_step_s=round(walls[0], 2), step_s=round(statistics.median(steps), 2),
               est_step_s=round(est.seconds_per_step, 2), wall_time_s=round(
                   summary["wall_time_s"], 1), overrides=" ".join(args.overrides))
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    new = not RESULTS.exists()
    with open(RESULTS, "a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)
    print(json.dumps(row))


if __name__ == "__main__":
    main()
