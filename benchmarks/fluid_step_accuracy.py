"""Linearised (one Newton step per time step) against full Newton, and the time-step error of both.

Axisymmetric moving meniscus at the paper's ratios (η/η_s = 3.3e-4, ε = 0.125ℓ, l_D = ε, V̄ = 1),
tube R = 4ℓ, L = 8ℓ, h_z = 0.33ε at the meniscus; run to t = 0.4τ with fixed Δt. The reference is
full Newton at Δt = 0.005τ. Prints the contact line and apex errors and writes
benchmarks/results/fluid_step_accuracy.csv.

    .venv/bin/python benchmarks/fluid_step_accuracy.py
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

from mpi4py import MPI

from soft_wetting.fluid import observables as obs
from soft_wetting.testing import fluid_cases

ROOT = Path(__file__).resolve().parent.parent
R, L, ZM, EPS, ETA, T_END = 4.0, 8.0, 3.0, 0.125, 3.3e-4, 0.4


def run(mode: str, dt: float) -> dict:
    s = fluid_cases.meniscus_in_tube(MPI.COMM_WORLD, R, L, ZM, 8, 80, EPS, ETA, mode, dt)
    start = time.perf_counter()
    iterations = 0
    for _ in range(int(round(T_END / dt))):
        iterations += s.solve().iterations
        s.advance()
    lo, hi = s.c_bounds()
    row = {"mode": mode, "dt": dt, "dt_over_explicit": dt / (ETA * 0.2 * L / (0.6 * 80)),
           "z_cl": obs.contact_points(s)[0][1], "apex": obs.axis_crossing(s),
           "c_min": lo, "c_max": hi, "newton_iterations": iterations,
           "wall_s": time.perf_counter() - start}
    s.destroy()
    return row


def main() -> None:
    reference = run("newton", 0.005)
    rows = [run(mode, dt) for dt in (0.01, 0.05, 0.2) for mode in ("linearised", "newton")]
    if MPI.COMM_WORLD.rank != 0:
        return
    for r in [reference, *rows]:
        r["z_cl_error"] = r["z_cl"] - reference["z_cl"]
        r["apex_error"] = r["apex"] - reference["apex"]
    out = ROOT / "benchmarks/results"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "fluid_step_accuracy.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(reference))
        w.writeheader()
        w.writerows([reference, *rows])
    print(f"reference: Newton, Δt = 0.005: z_cl = {reference['z_cl']:.6f}, "
          f"apex = {reference['apex']:.6f}")
    print("| mode | Δt/τ | Δt/(ηh/γ) | z_cl error | apex error | c range | Newton it | wall s |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['mode']} | {r['dt']:g} | {r['dt_over_explicit']:.0f} | "
              f"{r['z_cl_error']:+.2e} | {r['apex_error']:+.2e} | "
              f"[{r['c_min']:.4f}, {r['c_max']:.4f}] | {r['newton_iterations']} | "
              f"{r['wall_s']:.0f} |")


if __name__ == "__main__":
    main()
