"""Accuracy against cost of the solid module: φ and H(0) errors vs the analytical ridge, wall time.

For cell sizes h = 0.2, 0.1, 0.05, 0.025 ℓ at the load (paper parameters, planar layer 8 h_s long):

* the co-moving steady solve (one factorisation) at V = 0.86 and V = 5;
* lab-frame BDF2 from rest to t = 7τ at V = 0.86, with Δt = h/V (the load moves one fine cell per
  step), fine cells along the whole path; φ is the mean over the last τ (its value at one instant
  depends on where the load centre sits inside an edge), H(0) the final value;
* a time-step ladder for the lab frame at h = 0.05ℓ (``--dt-ladder``): VΔt = h, h/2, h/4, h/8.

Errors are relative to `soft_wetting.analytic.ridge` (MODEL §5.3–5.4). Prints a table, writes
CSV and an error-versus-time PNG (default: docs/figures/solid_accuracy.{csv,png}).

    .venv/bin/python benchmarks/solid_accuracy.py [--sizes 0.2 0.1] [--no-lab] [--out DIR]
    .venv/bin/mpiexec -n 2 .venv/bin/python benchmarks/solid_accuracy.py
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.analytic import ridge
from soft_wetting.solid.comoving import ComovingRidge
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh

ALPHA_S, EPS = 0.038, 0.125
H_S = 1.0 / ALPHA_S
LENGTH = 8.0 * H_S
T_END = 7.0


def mesh_for(comm, h, fine_from, fine_to):
    spec = LayerMeshSpec(kind="planar", thickness=H_S, length=LENGTH, fine_from=fine_from,
                         fine_to=fine_to, h_fine=h, h_coarse=4.0, depth_fine=1.0, growth=1.2)
    return build_layer_mesh(spec, comm)


def comoving_case(comm, h, V):
    centre = 0.5 * LENGTH
    comm.barrier()
    t0 = time.perf_counter()
    msh, tags = mesh_for(comm, h, centre - 1.0, centre + 1.0)
    model = ComovingRidge(msh, tags, SolidParameters(), LoadSpec(start=centre, speed=V))
    obs = model.solve()
    comm.barrier()
    wall = time.perf_counter() - t0
    row = {"method": "comoving", "V": V, "h_over_ell": h, "dt_over_tau": 0.0, "steps": 0,
           "dofs": model.dofs_global(), "phi_rad": obs.phi_rad,
           "height_at_centre_over_ell": obs.height_at_centre, "wall_time_s": wall}
    model.destroy()
    return row


def lab_case(comm, h, V, dt_factor=1.0):
    start = 0.5 * LENGTH - 0.5 * V * T_END
    comm.barrier()
    t0 = time.perf_counter()
    msh, tags = mesh_for(comm, h, start - 1.0, start + V * T_END + 1.0)
    model = KelvinVoigtLayer(msh, tags, SolidParameters(), LoadSpec(start=start, speed=V),
                             scheme="bdf2")
    dt = dt_factor * h / V
    n = int(np.ceil(T_END / dt))
    dt = T_END / n
    phis = []
    for _ in range(n):
        model.step(dt)
        if model.t > T_END - 1.0 - 1e-9:
            phis.append(model.observables().phi_rad)
    obs = model.observables()
    comm.barrier()
    wall = time.perf_counter() - t0
    row = {"method": "lab_bdf2", "V": V, "h_over_ell": h, "dt_over_tau": dt, "steps": n,
           "dofs": model.dofs_global(), "phi_rad": float(np.mean(phis)),
           "height_at_centre_over_ell": obs.height_at_centre, "wall_time_s": wall}
    model.destroy()
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[0.2, 0.1, 0.05, 0.025])
    parser.add_argument("--no-lab", action="store_true", help="skip the lab-frame runs")
    parser.add_argument("--dt-ladder", action="store_true",
                        help="only the lab-frame time-step ladder at h = 0.05ℓ")
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    rows = []
    cases = [("comoving", 0.86), ("comoving", 5.0)] + ([] if args.no_lab else [("lab", 0.86)])
    runs = [(m, V, h, 1.0) for m, V in cases for h in args.sizes]
    if args.dt_ladder:
        cases = [("lab_dt", 0.86)]
        runs = [("lab_dt", 0.86, 0.05, f) for f in (1.0, 0.5, 0.25, 0.125)]
    for method, V, h, factor in runs:
        phi_ref = float(ridge.rotation(V, ALPHA_S, EPS, 1.0))
        h0_ref = float(ridge.profile([0.0], V, ALPHA_S, EPS, 1.0)[0])
        if method == "comoving":
            row = comoving_case(comm, h, V)
        else:
            row = lab_case(comm, h, V, factor)
            if method == "lab_dt":
                row["method"] = "lab_bdf2_dt"
        row["phi_error"] = row["phi_rad"] / phi_ref - 1.0
        row["height_error"] = row["height_at_centre_over_ell"] / h0_ref - 1.0
        row["ranks"] = comm.size
        rows.append(row)
        if comm.rank == 0:
            print(f"{row['method']:11s} V={V:<5g} h={h:<6g} dt={row['dt_over_tau']:<7.4g} "
                  f"dofs={row['dofs']:>7d} steps={row['steps']:>4d} "
                  f"φ={np.degrees(row['phi_rad']):8.4f}° (err {row['phi_error']:+.4f}) "
                  f"H(0)={row['height_at_centre_over_ell']:.5f} (err {row['height_error']:+.5f})"
                  f" wall={row['wall_time_s']:7.1f} s", flush=True)
    if comm.rank != 0:
        return
    args.out.mkdir(parents=True, exist_ok=True)
    stem = "solid_accuracy_dt" if args.dt_ladder else "solid_accuracy"
    with open(args.out / f"{stem}.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    for (method, V) in cases:
        prefix = {"comoving": "comoving", "lab": "lab_bdf2", "lab_dt": "lab_bdf2_dt"}[method]
        sel = [r for r in rows if r["method"] == prefix and r["V"] == V]
        label = f"{sel[0]['method']} V={V:g}"
        t = [r["wall_time_s"] for r in sel]
        for ax, key in zip(axes, ("phi_error", "height_error"), strict=True):
            ax.loglog(t, [max(abs(r[key]), 1e-6) for r in sel], "o-", label=label)
            for r in sel:
                tag = (f"Δt={r['dt_over_tau']:.3g}" if method == "lab_dt"
                       else f"h={r['h_over_ell']:g}")
                ax.annotate(tag, (r["wall_time_s"], max(abs(r[key]), 1e-6)), fontsize=7)
    for ax, title in zip(axes, ("|φ error| (relative)", "|H(0) error| (relative)"), strict=True):
        ax.axhline(0.01, color="k", lw=0.8, ls="--")
        ax.set_xlabel(f"wall time [s] on {comm.size} rank(s)")
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / f"{stem}.png", dpi=120)
    print(f"wrote {args.out / (stem + '.csv')} and {args.out / (stem + '.png')}")


if __name__ == "__main__":
    main()
