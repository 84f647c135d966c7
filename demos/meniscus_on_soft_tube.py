# ---
# jupyter:
#   jupytext:
#     text_representation:
#       format_name: light
# ---

# # A meniscus pushed through a soft Kelvin–Voigt tube (the paper's set-up)
#
# Two fluids of equal viscosity (phase-field Cahn–Hilliard, ε = 4.75 µm) fill a tube whose wall is
# an incompressible Kelvin–Voigt solid (G0 = 1 kPa, η_s = 3 Pa s, γ = γ_s = 38 mN/m); an imposed
# flux pushes the meniscus at the mean speed V̄ = v̄/v_ℓ. The fluid and the solid are separate
# modules coupled every step by a Dirichlet–Neumann fixed point; the fluid mesh follows the wall.
# The run starts from a flat meniscus on a flat wall: the wetting ridge grows under the contact
# line, the interface rotates, and the contact line brakes. At the end the rotations are compared
# with the plane-strain ridge model at the same V̄, α_s and ε/ℓ.
#
# Run: `mpirun -n 2 .venv/bin/python demos/meniscus_on_soft_tube.py [--scene S] [--speed V]`
# (default scene: demos/scenes/demo.toml, a coarse, quick version of
# demos/scenes/soft_wetting.toml).

# +
import argparse
import json
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

from mpi4py import MPI

from soft_wetting.config import derived_groups, load_scene
from soft_wetting.run import run_scene

here = Path(__file__).resolve().parent
parser = argparse.ArgumentParser(description="the coupled soft-wetting run of the paper")
parser.add_argument("--scene", default=str(here / "scenes" / "demo.toml"))
parser.add_argument("--speed", type=float, default=None, help="V̄ = v̄/v_ℓ (default: the scene's)")
parser.add_argument("--end", type=float, default=None, help="end time in τ (default: the scene's)")
parser.add_argument("--out", default="results/demos")
args, _ = parser.parse_known_args()
comm = MPI.COMM_WORLD
# -

# ## The scene, with the requested speed

# +
overrides = []
if args.speed is not None:
    overrides.append(f"forcing.speed_ratio={args.speed!r}")
if args.end is not None:
    overrides.append(f"time.end_time_over_tau={args.end!r}")
scene = load_scene(args.scene, overrides)
g = derived_groups(scene)
if comm.rank == 0:
    print(f"V̄ = {g.speed_ratio:.3g}, α_s = {g.alpha_s:.3g}, ε/ℓ = {g.eps_over_ell:.3g}, "
          f"η/η_s = {g.eta_ratio:.3g}, Ca = {g.capillary_number:.2g}")
# -

# ## Run: fluid + solid + coupler + mesh motion, on all ranks

summary = run_scene(scene, out=args.out, comm=comm)

# ## Compare with the plane-strain ridge model (MODEL §5.4: compare like with like)
#
# The isoline and force angles measure the interface rotation φ_w; the wall slope at the contact
# line measures the ridge-tip rotation −H′(0).

if comm.rank == 0:
    final = summary["final"]
    print(json.dumps({"isoline rotation [deg]": final["phi_iso_deg"],
                      "force rotation [deg]": final["phi_force_deg"],
                      "analytic φ_w [deg]": summary["analytic_phi_w_deg"],
                      "ridge-tip rotation [deg]": final["phi_ridge_tip_deg"],
                      "analytic −H′(0) [deg]": summary["analytic_phi_tip_deg"],
                      "figures": sorted(str(p) for p in
                                        (Path(summary["run_directory"]) / "figures")
                                        .glob("*.png"))}, indent=2))
