"""The fluid's time order on a moving mesh: backward Euler against BDF2, Newton and linearised.

The resting meniscus of `soft_wetting.testing.fluid_cases.resting_meniscus` (the case of
tests/fem/test_fluid_ale.py and test_fluid_bdf2.py): the nodes slide along z by
A sin(πz/L) sin(2πt/T), A = 0.15 = 1.2ε, over one period T = 1, in steps alternately 0.7 and
1.3 of the mean, so the variable-step coefficients and the BDF2 mesh velocity are exercised.
Each scheme and mode runs 10, 20, 40, 80 and 160 steps; the error is max|c(T) − c_ref(T)| against
Newton BDF2 at `--reference` steps, and the ratio is that of successive errors (2 for first
order, 4 for second).

    .venv/bin/python benchmarks/fluid_bdf2_order.py

Prints the table and writes ``benchmarks/results/fluid_bdf2_order.csv``. Serial.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.testing.fluid_cases import resting_meniscus, slide_mesh, variable_steps

ROOT = Path(__file__).resolve().parents[1]
RUNS = (("backward_euler", "newton"), ("backward_euler", "linearised"), ("bdf2", "newton"),
        ("bdf2", "linearised"))


def final_c(scheme: str, mode: str, steps: int) -> np.ndarray:
    """c at T after `steps` variable steps of the sliding mesh."""
    solver = resting_meniscus(MPI.COMM_SELF, scheme, mode)
    slide_mesh(solver, variable_steps(steps), solver.mesh.geometry.x.copy())
    c = solver.x_old.x.array[solver.maps[0]].copy()
    solver.destroy()
    return c


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, nargs="+", default=[10, 20, 40, 80, 160])
    parser.add_argument("--reference", type=int, default=640, help="steps of the reference")
    args = parser.parse_args()
    c_ref = final_c("bdf2", "newton", args.reference)
    rows = []
    for scheme, mode in RUNS:
        previous = None
        for steps in args.steps:
            error = float(np.abs(final_c(scheme, mode, steps) - c_ref).max())
            rows.append({"scheme": scheme, "mode": mode, "steps": steps, "error": error,
                         "ratio": previous / error if previous else math.nan})
            previous = error
    out = ROOT / "benchmarks" / "results" / "fluid_bdf2_order.csv"
    with open(out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print("| scheme | mode | steps | max error of c(T) | ratio |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scheme']} | {r['mode']} | {r['steps']} | {r['error']:.3e} | "
              f"{r['ratio']:.2f} |")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
