"""The finite-strain wall against the linear one: the static ridge and the load sweep.

Elastic planar layer at the paper's parameters (α_s = 0.038, γ = γ_s, layer 8 h_s long, clamped
ends), the phase-field traction of MODEL §5.1 at rest:

* ``ridge``: linear and finite at ε/ℓ = 0.125 over cell sizes h at the load (``--sizes``), then
  (``--eps``) narrower loads ε/ℓ = 0.0625, 0.03125 at h = ε/2.5 (the finite one by load
  continuation in 4 increments), to follow the largest slope toward the sharp-tip Neumann
  construction (γ = γ_s: the finite side slope tan 30° = 0.577 against the linear γ/2γ_s = 0.5).
  Columns: H(0), the largest slope of the deformed surface over 0 < ξ < 8ε and the slope at
  ξ = ε (both with the fourth-order stencil of step 0.4ε; the linear slope is H′), Newton
  iterations, wall time. ``--kind axisymmetric``: the same in a tube of radius R = 10 h_s.
* ``load``: γ/γ_s = 0.01 … 1 at h = 0.1ℓ: max|d_finite − d_linear| and its ratio to the previous
  load (4 for a doubled load if the difference is O(load²)).

Prints the tables and writes benchmarks/results/solid_finite_{ridge,load}.csv.

    .venv/bin/python benchmarks/solid_finite.py [ridge|load|all] [--sizes 0.1 0.07 0.05] [--eps]
        [--kind planar|axisymmetric]
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.solid.finite_strain import FiniteStrainLayer
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh
from soft_wetting.solid.observables import current_slope

ALPHA_S = 0.038
H_S = 1.0 / ALPHA_S
LENGTH = 8.0 * H_S
CENTRE = 0.5 * LENGTH
OUT = Path(__file__).resolve().parent / "results"


def layer(comm, h, band, kind="planar"):
    spec = LayerMeshSpec(kind=kind, thickness=H_S, length=LENGTH, radius=10.0 * H_S,
                         fine_from=CENTRE - band, fine_to=CENTRE + band, h_fine=h,
                         h_coarse=4.0, depth_fine=band, growth=1.2)
    return build_layer_mesh(spec, comm)


def solve(comm, cls, msh, tags, load, increments=1, kind="planar"):
    comm.barrier()
    t0 = time.perf_counter()
    model = cls(msh, tags, SolidParameters(kind=kind, viscosity=0.0), load)
    if cls is FiniteStrainLayer:
        model.solve_static(increments)
    else:
        model.step(1.0)
    comm.barrier()
    return model, time.perf_counter() - t0


def ridge_row(model, eps, finite):
    s, H = model.surface.s, model.surface.values(model.d_n)
    U = model.surface.tangential_values(model.d_n) if finite else 0.0 * H
    xi = np.arange(0.02, 8.0, 0.02) * eps
    slopes = np.abs([current_slope(s, H, U, CENTRE + x, 0.4 * eps) for x in xi])
    return {"height_at_centre_over_ell": model.observables().height_at_centre,
            "max_slope": float(slopes.max()), "xi_max_slope": float(xi[np.argmax(slopes)]),
            "slope_at_eps": abs(current_slope(s, H, U, CENTRE + eps, 0.4 * eps))}


def ridge(comm, sizes, eps_sweep, kind="planar"):
    cases = [(0.125, h) for h in sizes]
    if eps_sweep:
        cases += [(e, e / 2.5) for e in (0.0625, 0.03125)]
    rows = []
    for eps, h in cases:
        msh, tags = layer(comm, h, max(1.0, 8.0 * eps) if eps >= 0.125 else 8.0 * eps, kind)
        load = LoadSpec(kind="phase_field", start=CENTRE, eps_over_ell=eps)
        for cls in (KelvinVoigtLayer, FiniteStrainLayer):
            finite = cls is FiniteStrainLayer
            model, wall = solve(comm, cls, msh, tags, load, 4 if eps < 0.125 else 1, kind)
            row = {"kind": kind, "kinematics": "finite" if finite else "linear",
                   "eps_over_ell": eps,
                   "h_over_ell": h, "dofs": model.dofs_global(), **ridge_row(model, eps, finite),
                   "newton_iterations": model.newton_total if finite else 0,
                   "wall_time_s": wall, "ranks": comm.size}
            rows.append(row)
            model.destroy()
            if comm.rank == 0:
                print(f"{row['kinematics']:6s} ε={eps:<7g} h={h:<7g} dofs={row['dofs']:>7d} "
                      f"H(0)={row['height_at_centre_over_ell']:.5f} "
                      f"max slope={row['max_slope']:.4f} at ξ={row['xi_max_slope']:.3f} "
                      f"slope(ε)={row['slope_at_eps']:.4f} Newton={row['newton_iterations']:>2d} "
                      f"{wall:6.1f} s", flush=True)
    return rows


def load_sweep(comm, h=0.1):
    msh, tags = layer(comm, h, 1.0)
    rows, previous = [], None
    for g in (0.01, 0.02, 0.04, 0.08, 0.16, 0.32, 0.64, 1.0):
        load = LoadSpec(kind="phase_field", start=CENTRE, gamma_ratio=g)
        out = []
        for cls in (KelvinVoigtLayer, FiniteStrainLayer):
            model, _ = solve(comm, cls, msh, tags, load)
            out.append(model.d_n.x.array.copy())
            model.destroy()
        diff = comm.allreduce(float(np.abs(out[1] - out[0]).max(initial=0.0)), op=MPI.MAX)
        size = comm.allreduce(float(np.abs(out[0]).max(initial=0.0)), op=MPI.MAX)
        row = {"gamma_ratio": g, "h_over_ell": h, "max_difference_over_ell": diff,
               "relative_difference": diff / size,
               "ratio_to_previous": diff / previous[1] if previous else float("nan"),
               "load_ratio_to_previous": g / previous[0] if previous else float("nan")}
        previous = (g, diff)
        rows.append(row)
        if comm.rank == 0:
            print(f"γ/γ_s={g:<5g} max|Δd|={diff:.4e} ℓ  (|Δd|/|d| = {diff / size:.4f}) "
                  f"ratio {row['ratio_to_previous']:.4f} for load ×"
                  f"{row['load_ratio_to_previous']:.3g}", flush=True)
    return rows


def write(rows, name, comm):
    if comm.rank == 0 and rows:
        OUT.mkdir(parents=True, exist_ok=True)
        path = OUT / name
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", nargs="?", default="all", choices=("ridge", "load", "all"))
    parser.add_argument("--sizes", type=float, nargs="+", default=[0.1, 0.07, 0.05])
    parser.add_argument("--eps", action="store_true", help="add the narrower loads")
    parser.add_argument("--kind", default="planar", choices=("planar", "axisymmetric"),
                        help="ridge: the layer (the tube has R = 10 h_s)")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    if args.what in ("ridge", "all"):
        name = "solid_finite_ridge.csv" if args.kind == "planar" else (
            f"solid_finite_ridge_{args.kind}.csv")
        write(ridge(comm, args.sizes, args.eps, args.kind), name, comm)
    if args.what in ("load", "all"):
        write(load_sweep(comm), "solid_finite_load.csv", comm)


if __name__ == "__main__":
    main()
