"""Static fluid checks at three meshes, both capillary forms (VALIDATION fluid rungs 2-3).

1. Resting 90° meniscus in an axisymmetric tube (R = 2ℓ, ε = 0.125ℓ): the wall reaction's
   integral / (γR), its shape error against the consistent load of T(z) (MODEL §5.1), and the
   spurious velocity max|u| η/γ.
2. Resting quarter drop (planar, R0 = 0.5, ε = 0.04): Laplace jump error and max|u| η/γ.

    .venv/bin/python benchmarks/fluid_static.py

Prints markdown tables and writes benchmarks/results/fluid_static.csv.
"""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from soft_wetting.fluid import forms
from soft_wetting.fluid import observables as obs
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.testing import fluid_cases

ROOT = Path(__file__).resolve().parent.parent
COMM = MPI.COMM_WORLD


def total(values) -> float:
    return COMM.allreduce(float(np.sum(values)), op=MPI.SUM)


def meniscus(n_y: int, form: str) -> dict:
    R, L, zm, eps, eta = 2.0, 4.0, 2.0, 0.125, 0.01
    msh, ft = tube_rectangle(COMM, R, L, 8, n_y, y_grading=band_grading(zm / L, 0.15, 0.7))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=eps, mobility=1.0,
                                     viscosity_liquid=eta, viscosity_ambient=eta,
                                     axisymmetric=True, capillary_form=form)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
    s = FluidSolver(msh, coeffs, bnd, dt=1.0, newton=NewtonSettings(mode="newton"))
    s.set_initial(lambda x: np.tanh((zm - x[1]) / (math.sqrt(2.0) * eps)))
    start = time.perf_counter()
    for _ in range(3):
        s.solve()
        s.advance()
    x = ufl.SpatialCoordinate(msh)
    arg = (x[1] - zm) / (math.sqrt(2.0) * eps)
    traction = 3.0 / (4.0 * math.sqrt(2.0) * eps) * (1.0 - ufl.tanh(arg) ** 2) ** 2
    v = ufl.TestFunction(s.V_u)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=ft)
    vec = dolfinx.fem.petsc.assemble_vector(
        fem.form(traction * v[0] * x[0] * ds(int(FacetTag.INTERFACE))))
    vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    exact = vec.array_r[s.wall_dofs[0::2]].copy()
    reaction = s.wall_reaction()[0::2]
    row = {"case": "meniscus", "form": form, "h_over_eps": 0.3 * L / (0.7 * n_y) / eps,
           "integral_over_gamma": total(reaction) / R,
           "shape_error": math.sqrt(total((reaction - exact) ** 2) / total(exact**2)),
           "spurious": obs.max_speed(s) * eta, "laplace_error": float("nan"),
           "wall_s": time.perf_counter() - start}
    s.destroy()
    return row


def drop(n: int, form: str) -> dict:
    eps, r0 = 0.04, 0.5
    s = fluid_cases.quarter_drop(COMM, n, eps, r0, axisymmetric=False, capillary_form=form)
    start = time.perf_counter()
    for _ in range(10):
        s.solve()
        s.advance()
    radius = math.sqrt(4.0 * obs.phase_body(s, 1).size / math.pi)
    row = {"case": "drop", "form": form, "h_over_eps": 1.0 / n / eps,
           "integral_over_gamma": float("nan"), "shape_error": float("nan"),
           "spurious": obs.max_speed(s),
           "laplace_error": obs.phase_pressure_jump(s) * radius - 1.0,
           "wall_s": time.perf_counter() - start}
    s.destroy()
    return row


def main() -> None:
    rows = []
    for form in ("potential", "korteweg"):
        rows += [meniscus(n, form) for n in (18, 36, 72)]
        rows += [drop(n, form) for n in (16, 32, 64)]
    if COMM.rank != 0:
        return
    out = ROOT / "benchmarks/results"
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "fluid_static.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("| case | form | h/ε | ∫ reaction/(γR) | shape error vs T | max|u| η/γ | "
          "Laplace error | wall s |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['form']} | {r['h_over_eps']:.2f} | "
              f"{r['integral_over_gamma']:.5f} | {r['shape_error']:.4f} | {r['spurious']:.2e} | "
              f"{r['laplace_error']:+.4f} | {r['wall_s']:.1f} |")


if __name__ == "__main__":
    main()
