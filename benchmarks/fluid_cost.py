"""Cost of one monolithic fluid step (assembly, LU solve, Newton iterations) for three mesh sizes,
linearised and full Newton, with dofs and peak memory. Run serially and on 2 ranks:

    .venv/bin/python benchmarks/fluid_cost.py
    .venv/bin/mpiexec -n 2 .venv/bin/python benchmarks/fluid_cost.py

Axisymmetric moving meniscus at the paper's ratios (η/η_s = 3.3e-4, ε = 0.125ℓ, V̄ = 1, Δt = 0.01τ),
tube R = 4ℓ, L = 8ℓ, structured meshes refined at the meniscus. Appends to
benchmarks/results/fluid_cost.csv and prints a table.
"""

from __future__ import annotations

import csv
import resource
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

from mpi4py import MPI

from soft_wetting.testing import fluid_cases

ROOT = Path(__file__).resolve().parent.parent
COMM = MPI.COMM_WORLD
R, L, ZM, EPS, ETA = 4.0, 8.0, 3.0, 0.125, 3.3e-4


def measure(n_x: int, n_y: int, mode: str, steps: int = 5) -> dict:
    s = fluid_cases.meniscus_in_tube(COMM, R, L, ZM, n_x, n_y, EPS, ETA, mode, dt=0.01)
    s.solve()  # warm-up (form compilation is cached, first factorisation symbolic)
    s.advance()
    assemble = solve = 0.0
    iterations = 0
    start = time.perf_counter()
    for _ in range(steps):
        rep = s.solve()
        s.advance()
        assemble += rep.assemble_time
        solve += rep.solve_time
        iterations += rep.iterations
    total = time.perf_counter() - start
    dofs = s.W.dofmap.index_map.size_global * s.W.dofmap.index_map_bs
    peak = COMM.allreduce(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, op=MPI.MAX)
    s.destroy()
    return {"ranks": COMM.size, "mode": mode, "cells_z": n_y, "dofs": dofs,
            "h_over_eps": 0.2 * L / (0.6 * n_y) / EPS,
            "step_s": COMM.allreduce(total, op=MPI.MAX) / steps,
            "assemble_s": COMM.allreduce(assemble, op=MPI.MAX) / steps,
            "solve_s": COMM.allreduce(solve, op=MPI.MAX) / steps,
            "newton_iterations": iterations / steps, "peak_rss_mb_per_rank": peak}


def main() -> None:
    rows = []
    for n_x, n_y in ((8, 60), (16, 120), (32, 240)):
        for mode in ("linearised", "newton"):
            rows.append(measure(n_x, n_y, mode))
    if COMM.rank != 0:
        return
    out = ROOT / "benchmarks/results"
    out.mkdir(parents=True, exist_ok=True)
    path = out / "fluid_cost.csv"
    new = not path.exists()
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        if new:
            w.writeheader()
        w.writerows(rows)
    print("| ranks | mode | dofs | h/ε | s/step | assembly s | LU solve s | Newton it | "
          "peak MB/rank |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['ranks']} | {r['mode']} | {r['dofs']} | {r['h_over_eps']:.2f} | "
              f"{r['step_s']:.3f} | {r['assemble_s']:.3f} | {r['solve_s']:.3f} | "
              f"{r['newton_iterations']:.1f} | {r['peak_rss_mb_per_rank']:.0f} |")


if __name__ == "__main__":
    main()
