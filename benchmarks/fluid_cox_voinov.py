"""Moving contact line on a rigid 90° wall (VALIDATION fluid rung 5): the dynamic interface
rotation φ_iso against Ca, compared in trend with Cox-Voinov for equal viscosities near 90°,
φ ≈ 4.28 Ca ln(δ/λ) (MODEL §6), and the effective λ it implies.

Axisymmetric tube R = 1, γ = η = 1 (so Ca = V̄), ε = 0.05, l_D = √(Mη) = ε, Poiseuille inflow; the
meniscus travels R through a band refined to h ≈ ε/2; φ_iso is fitted over δ ∈ [4ε, 8ε] from the
contact point (MODEL §8) and averaged over the last quarter of the run (steady by then).

    .venv/bin/python benchmarks/fluid_cox_voinov.py [--ca 0.01,0.03,0.1]

Prints a table and writes benchmarks/results/fluid_cox_voinov.csv.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.fluid import forms
from soft_wetting.fluid import observables as obs
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag

ROOT = Path(__file__).resolve().parent.parent
R, L, Z0, TRAVEL, EPS = 1.0, 4.0, 1.2, 1.0, 0.05
WINDOW = (4.0 * EPS, 8.0 * EPS)


def run(ca: float) -> dict:
    n_x, n_y = 24, 100
    # 80 % of the z-cells in the travel band [Z0 - 0.3, Z0 + TRAVEL + 0.3]
    lo, hi = (Z0 - 0.3) / L, (Z0 + TRAVEL + 0.3) / L
    msh, ft = tube_rectangle(MPI.COMM_WORLD, R, L, n_x, n_y, diagonal="right",
                             y_grading=band_grading(0.5 * (lo + hi), 0.5 * (hi - lo), 0.8))
    h_z = (hi - lo) * L / (0.8 * n_y)
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=EPS, mobility=EPS**2,
                                     viscosity_liquid=1.0, viscosity_ambient=1.0,
                                     axisymmetric=True)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
    dt = 0.25 * EPS / ca  # the mean flow moves ε/4 per step
    s = FluidSolver(msh, coeffs, bnd, dt=dt, inflow_speed=ca,
                    newton=NewtonSettings(mode="linearised"))
    s.set_initial(lambda x: np.tanh((Z0 - x[1]) / (math.sqrt(2.0) * EPS)))
    steps = int(round(TRAVEL / ca / dt))
    start = time.perf_counter()
    series = []
    for _ in range(steps):
        s.solve()
        s.advance()
        r_cl, z_cl = obs.contact_points(s)[0]
        phi = obs.isoline_angle(obs.isoline_points(s), (r_cl, z_cl), WINDOW)
        series.append((s.t, z_cl, obs.axis_crossing(s), phi))
    wall = time.perf_counter() - start
    tail = series[3 * len(series) // 4:]
    phi = float(np.mean([p[3] for p in tail]))
    t_a, z_a = tail[0][0], tail[0][1]
    t_b, z_b = tail[-1][0], tail[-1][1]
    v_cl = (z_b - z_a) / (t_b - t_a)
    delta = 0.5 * (WINDOW[0] + WINDOW[1])
    lam = delta * math.exp(-phi / (4.28 * ca)) if phi > 0 else float("nan")
    s.destroy()
    return {"Ca": ca, "h_over_eps": h_z / EPS, "steps": steps, "phi_iso_deg": math.degrees(phi),
            "v_cl_over_vbar": v_cl / ca, "apex_minus_zcl": tail[-1][2] - tail[-1][1],
            "lambda_fit": lam, "lambda_over_lD": lam / EPS, "wall_s": wall}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--ca", default="0.01,0.03,0.1")
    args = parser.parse_args()
    rows = [run(float(c)) for c in args.ca.split(",")]
    if MPI.COMM_WORLD.rank != 0:
        return
    out = ROOT / "benchmarks/results"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "fluid_cox_voinov.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("| Ca | h/ε | steps | φ_iso (deg) | φ/Ca (deg) | v_cl/v̄ | apex - z_cl | λ from "
          "4.28 Ca ln(δ/λ) | λ/l_D | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['Ca']:g} | {r['h_over_eps']:.2f} | {r['steps']} | {r['phi_iso_deg']:.3f} | "
              f"{r['phi_iso_deg'] / r['Ca']:.1f} | {r['v_cl_over_vbar']:.3f} | "
              f"{r['apex_minus_zcl']:.4f} | {r['lambda_fit']:.3e} | {r['lambda_over_lD']:.3f} | "
              f"{r['wall_s']:.0f} |")


if __name__ == "__main__":
    main()
