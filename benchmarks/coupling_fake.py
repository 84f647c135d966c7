"""Coupling iterations per step for each acceleration scheme on fake linear solvers.

The fakes of `soft_wetting.testing.fakes` (those of the coupler tests): the fluid returns
t = −(1 + drift·t) F (v − g(t)), the solid v = C (t − d_n) with d_{n+1} = d_n + Δt v; the
composed Dirichlet–Neumann map has Jacobian −C F, scaled so that its spectral radius (the plain
DN contraction) is ρ. The forcing g and the stiffness drift slowly, so
consecutive steps are similar (what IQN-ILS reuse and the predictor exploit). The paper's regime
is ρ ≈ η/η_s ≈ 4e-4 (MODEL §12); larger ρ show what the schemes do on harder interfaces.

Run: ``.venv/bin/python benchmarks/coupling_fake.py`` (or under ``mpiexec -n 2``: the interface
dofs are split over the ranks, the counts must be the same). Prints a table and writes
``benchmarks/results/coupling_fake.csv``.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from soft_wetting.coupling import (
    IQNILS,
    Aitken,
    ConstantRelaxation,
    CouplingDivergence,
    CouplingNotConverged,
    DirichletNeumannCoupler,
    make_predictor,
)
from soft_wetting.testing.fakes import fake_pair

COMM = MPI.COMM_WORLD


def schemes(iqn_filter: float) -> dict:
    """Accelerator factories by table label; ``iqn_filter`` is the IQN-ILS QR2 threshold."""
    return {
        "constant w=1": lambda: ConstantRelaxation(1.0),
        "constant w=0.5": lambda: ConstantRelaxation(0.5),
        "aitken": lambda: Aitken(comm=COMM),
        "iqn_ils reuse=0": lambda: IQNILS(reuse_steps=0, filter_threshold=iqn_filter, comm=COMM),
        "iqn_ils reuse=8": lambda: IQNILS(reuse_steps=8, filter_threshold=iqn_filter, comm=COMM),
        "iqn_ils reuse=8 qn-first": lambda: IQNILS(reuse_steps=8, filter_threshold=iqn_filter,
                                                   quasi_newton_first_iteration=True, comm=COMM),
    }


def run_case(n, rho, accelerator, predictor, steps, dt, rel_tol, max_iterations, drift):
    # the forcing has period 1 (the unit of --dt)
    fluid, solid, _ = fake_pair(n, rho, COMM, symmetric=False, drift=drift,
                                forcing_frequency=2.0 * np.pi)
    coupler = DirichletNeumannCoupler(fluid, solid, accelerator, make_predictor(predictor),
                                      abs_tol=1e-14, rel_tol=rel_tol,
                                      max_iterations=max_iterations, comm=COMM)
    iterations, outcome = [], "ok"
    for _ in range(steps):
        fluid.dt = solid.dt = dt
        try:
            iterations.append(coupler.step(dt).iterations)
        except CouplingDivergence:
            outcome = "diverged"
            break
        except CouplingNotConverged:
            outcome = "stalled"
            break
    return iterations, outcome


def markdown_pivot(rows: list[dict], predictor: str) -> str:
    """Mean / max iterations, one row per contraction, one column per scheme."""
    labels = list(dict.fromkeys(row["scheme"] for row in rows))
    lines = ["| ρ | " + " | ".join(labels) + " |", "|---|" + "---|" * len(labels)]
    for rho in dict.fromkeys(row["contraction"] for row in rows):
        cells = []
        for label in labels:
            (row,) = [r for r in rows if r["contraction"] == rho and r["predictor"] == predictor
                      and r["scheme"] == label]
            cells.append(f"{row['mean_iterations']:.2f} / {row['max_iterations']}"
                         if row["outcome"] == "ok" else row["outcome"])
        lines.append(f"| {rho:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dofs", type=int, default=200, help="global interface dofs")
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--dt", type=float, default=0.01, help="step (forcing period 1)")
    parser.add_argument("--rel-tol", type=float, default=1e-6)
    parser.add_argument("--max-iterations", type=int, default=100)
    parser.add_argument("--drift", type=float, default=0.05, help="stiffness drift per unit time")
    parser.add_argument("--contractions", type=float, nargs="+",
                        default=[4e-4, 1e-2, 0.3, 0.9, 3.0, 10.0])
    parser.add_argument("--predictors", nargs="+", default=["none", "constant", "linear"])
    parser.add_argument("--iqn-filter", type=float, default=1e-2, help="IQN-ILS QR2 threshold")
    parser.add_argument("--csv", type=Path,
                        default=Path(__file__).parent / "results" / "coupling_fake.csv")
    args = parser.parse_args()

    rows = []
    for rho in args.contractions:
        for predictor in args.predictors:
            for scheme, factory in schemes(args.iqn_filter).items():
                start = time.perf_counter()
                iterations, outcome = run_case(args.dofs, rho, factory(), predictor, args.steps,
                                               args.dt, args.rel_tol, args.max_iterations,
                                               args.drift)
                rows.append(dict(
                    contraction=rho, predictor=predictor, scheme=scheme, outcome=outcome,
                    steps_done=len(iterations),
                    mean_iterations=float(np.mean(iterations)) if iterations else float("nan"),
                    max_iterations=max(iterations) if iterations else 0,
                    seconds=time.perf_counter() - start))
    if COMM.rank == 0:
        header = (f"{'rho':>8} {'predictor':>9} {'scheme':>26} {'mean':>6} {'max':>4} "
                  f"{'steps':>5} outcome")
        print(f"fake DN: {args.dofs} dofs on {COMM.size} rank(s), {args.steps} steps of "
              f"dt={args.dt}, rel_tol={args.rel_tol:g}, drift={args.drift}, "
              f"IQN-ILS filter {args.iqn_filter:g}")
        print(header)
        print("-" * len(header))
        for row in rows:
            print(f"{row['contraction']:8.1e} {row['predictor']:>9} {row['scheme']:>26} "
                  f"{row['mean_iterations']:6.2f} {row['max_iterations']:4d} "
                  f"{row['steps_done']:5d} {row['outcome']}")
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with args.csv.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {args.csv}")
        for predictor in args.predictors:
            print(f"\npredictor = {predictor} (mean / max iterations per step)\n")
            print(markdown_pivot(rows, predictor))


if __name__ == "__main__":
    main()
