"""Resident memory after building, stepping and closing coupled systems one after another in one
process (a sweep driver or a notebook does that): does each build leave memory behind?

    .venv/bin/python benchmarks/coupling_memory.py [--scene demos/scenes/demo.toml] [--builds 4]

Prints one row per build (RSS after close + gc) and writes
benchmarks/results/coupling_memory.csv. Growth after the first build (form cache, MUMPS and MPI
start-up) would be a leak.
"""

from __future__ import annotations

import argparse
import csv
import gc
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

from mpi4py import MPI

ROOT = Path(__file__).resolve().parents[1]


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def main(argv: list[str] | None = None) -> None:
    from soft_wetting.config import load_scene
    from soft_wetting.coupling.system import CoupledSoftWetting

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scene", default=str(ROOT / "demos" / "scenes" / "demo.toml"))
    parser.add_argument("--builds", type=int, default=4)
    parser.add_argument("--steps", type=int, default=2)
    args = parser.parse_args(argv)
    scene = load_scene(args.scene)
    dt = scene.time.dt_over_tau
    rows = [{"build": 0, "rss_mb": round(rss_mb(), 1), "note": "before the first build"}]
    for i in range(1, args.builds + 1):
        system = CoupledSoftWetting(scene, MPI.COMM_WORLD)
        t = 0.0
        for _ in range(args.steps):
            system.try_step(t, dt)
            system.accept()
            t += dt
        system.close()
        del system
        gc.collect()
        rows.append({"build": i, "rss_mb": round(rss_mb(), 1), "note": f"{args.steps} steps"})
        print(f"build {i}: RSS {rows[-1]['rss_mb']:.0f} MB", flush=True)
    growth = rows[-1]["rss_mb"] - rows[1]["rss_mb"]
    print(f"growth from build 1 to build {args.builds}: {growth:+.0f} MB")
    out = ROOT / "benchmarks" / "results" / "coupling_memory.csv"
    if MPI.COMM_WORLD.rank == 0:
        with open(out, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
