"""Planar drops on a rigid wall at θ = 30°, 60°, 120°, 150° (VALIDATION fluid rung 4): the relaxed
cap's fitted radius against R of A = R²(θ - sinθ cosθ), and its fitted angle.

Half drop (symmetry x = 0) on the wall y = 0 of the box [0, 1.5] × [0, 1], started as a half
disc of radius 0.5 (90°); γ = η = 1, ε = 0.04, l_D = ε; adaptive linearised steps to t_end
(default 40).

    .venv/bin/python benchmarks/fluid_wetting.py [--h 0.04,0.02] [--theta 30,60,120,150]
        [--t-end 40] [--csv fluid_wetting.csv]

Prints a table and writes benchmarks/results/fluid_wetting.csv.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

from mpi4py import MPI

from soft_wetting.fluid import observables as obs
from soft_wetting.testing.fluid_cases import relax_adaptively, wetting_drop

ROOT = Path(__file__).resolve().parent.parent
W, H, R0, EPS = 1.5, 1.0, 0.5, 0.04


def relax(theta: float, h: float, t_end: float) -> dict:
    s = wetting_drop(MPI.COMM_WORLD, W, H, h, EPS, theta, R0)
    mass0 = s.mass()
    start = time.perf_counter()
    steps = relax_adaptively(s, t_end)
    cap = obs.planar_cap(s)  # the definition the fluid run's summary reports
    row = {"theta_deg": theta, "h": h, "t_end": t_end, "h_over_eps": h / EPS, "steps": steps,
           "cap_radius": cap.radius, "expected_radius": cap.expected_radius,
           "radius_error": cap.radius_error, "fitted_angle_deg": cap.angle_deg,
           "angle_error_deg": cap.angle_deg - theta, "max_speed": obs.max_speed(s),
           "mass_drift": s.mass() - mass0, "wall_s": time.perf_counter() - start}
    s.destroy()
    return row


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--h", default="0.04,0.02")
    parser.add_argument("--theta", default="30,60,120,150")
    parser.add_argument("--t-end", type=float, default=40.0)
    parser.add_argument("--csv", default="fluid_wetting.csv")
    args = parser.parse_args()
    rows = [relax(float(t), float(h), args.t_end) for h in args.h.split(",")
            for t in args.theta.split(",")]
    if MPI.COMM_WORLD.rank != 0:
        return
    out = ROOT / "benchmarks/results"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / args.csv, "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("| θ | h/ε | steps | fitted R | expected R | R error | fitted θ | θ error | max|u| | "
          "mass drift | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['theta_deg']:g}° | {r['h_over_eps']:.2f} | {r['steps']} | "
              f"{r['cap_radius']:.4f} | {r['expected_radius']:.4f} | {r['radius_error']:+.2%} | "
              f"{r['fitted_angle_deg']:.2f}° | {r['angle_error_deg']:+.2f}° | "
              f"{r['max_speed']:.1e} | {r['mass_drift']:.1e} | {r['wall_s']:.0f} |")


if __name__ == "__main__":
    main()
