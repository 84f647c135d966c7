# ---
# jupyter:
#   jupytext:
#     text_representation:
#       format_name: light
# ---

# # The wetting ridge under a moving traction (the paper's Fig. 1b without the fluid)
#
# A planar incompressible Kelvin–Voigt layer at the paper's parameters (α_s = 0.038, ε/ℓ = 0.125,
# γ = γ_s) is pulled by the phase-field traction T(ξ) of MODEL §5.1 moving at V = v/v_ℓ. The steady
# ridge comes from one linear solve in the co-moving frame (`soft_wetting.solid.comoving`). The
# simulated profiles (markers) are drawn over the analytical model of MODEL §5.3 (lines), and the
# ridge-tip rotation φ(V) over its analytical curve (maximum ≈ 15.1° at V ≈ 0.86).
#
# Run: `mpirun -n 2 .venv/bin/python demos/solid_moving_ridge.py [--quick] [--out DIR]`.

# +
import argparse
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.analytic import ridge
from soft_wetting.solid.comoving import ComovingRidge
from soft_wetting.solid.kelvin_voigt import LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh

parser = argparse.ArgumentParser(description="ridge profiles at several V (Fig. 1b, solid only)")
parser.add_argument("--quick", action="store_true", help="coarse mesh (0.2ℓ), few speeds")
parser.add_argument("--out", type=Path, default=Path("docs/figures"))
args, _ = parser.parse_known_args()
comm = MPI.COMM_WORLD
# -

# ## Mesh: a layer 8 h_s long, 0.05ℓ cells (the paper's meniscus resolution) around the load

# +
ALPHA_S, EPS = 0.038, 0.125
h_s = 1.0 / ALPHA_S
length = 8 * h_s
centre = 0.5 * length
h = 0.2 if args.quick else 0.05
msh, tags = build_layer_mesh(LayerMeshSpec(kind="planar", thickness=h_s, length=length,
                                           fine_from=centre - 1.0, fine_to=centre + 1.0,
                                           h_fine=h, h_coarse=4.0, depth_fine=1.0, growth=1.2),
                             comm)
# -

# ## Steady ridges in the co-moving frame

# +
profile_speeds = [0.0, 0.3, 1.0, 3.0] if not args.quick else [0.0, 1.0]
rotation_speeds = ([0.1, 0.3, 0.5, 0.86, 1.0, 2.0, 5.0, 10.0, 30.0] if not args.quick
                   else [0.3, 1.0, 5.0])
profiles, rotations = {}, {}
for V in sorted(set(profile_speeds) | set(rotation_speeds)):
    model = ComovingRidge(msh, tags, SolidParameters(), LoadSpec(start=centre, speed=V))
    obs = model.solve()
    rotations[V] = obs.phi_rad
    if V in profile_speeds:
        profiles[V] = model.profile()
    model.destroy()
    if comm.rank == 0:
        exact = np.degrees(ridge.rotation(V, ALPHA_S, EPS, 1.0)) if V > 0 else 0.0
        print(f"V = {V:5g}: φ = {np.degrees(obs.phi_rad):7.3f}° (analytical {exact:7.3f}°), "
              f"H(0) = {obs.height_at_centre:.4f} ℓ, ridge lag {obs.ridge_lag:+.3f} ℓ")
# -

# ## Figure: profiles (markers: simulation, lines: analytical) and φ(V)

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    xi_line = np.linspace(-6, 6, 401)
    for i, V in enumerate(profile_speeds):
        xi, H = profiles[V]
        window = np.abs(xi) <= 6
        stride = max(1, int(np.sum(window) / 120))
        color = f"C{i}"
        ax1.plot(xi[window][::stride], H[window][::stride], "o", ms=3, mfc="none", color=color)
        ax1.plot(xi_line, ridge.profile(xi_line, V, ALPHA_S, EPS, 1.0), "-", color=color,
                 lw=1, label=f"V = {V:g}")
    ax1.set_xlabel("ξ / ℓ   (liquid at ξ < 0, contact line moves to +ξ)")
    ax1.set_ylabel("H / ℓ")
    ax1.set_title("ridge profiles: FEM (markers), analytical (lines)")
    ax1.legend()
    v_line = np.logspace(-2, np.log10(40), 200)
    ax2.semilogx(v_line, np.degrees(ridge.rotation(v_line, ALPHA_S, EPS, 1.0)), "k-", lw=1,
                 label="analytical −H′(0)")
    vs = sorted(rotations)
    vs = [v for v in vs if v > 0]
    ax2.semilogx(vs, [np.degrees(rotations[v]) for v in vs], "o", color="C3",
                 label="FEM, co-moving")
    ax2.set_xlabel("V = v / v_ℓ")
    ax2.set_ylabel("φ [deg]")
    ax2.set_title("ridge-tip rotation")
    ax2.legend()
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    target = args.out / "solid_moving_ridge.png"
    fig.savefig(target, dpi=130)
    print(f"wrote {target}")
# -
