"""Figure: the wall traction of a resting 90° meniscus against T(z) of MODEL §5.1 (serial).

The reaction R_i (force per wall dof) is turned into a traction density by the L2 projection
M_Γ t = R on the wall trace (M_Γ the wall's P2 mass matrix with the r weight), at h = 0.38ε (the
standard 0.05ℓ) and h = 0.76ε. Writes docs/figures/fluid_traction.png.

    .venv/bin/python benchmarks/fluid_traction_figure.py
"""

from __future__ import annotations

import math
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from scipy.sparse import csr_matrix
from scipy.sparse.linalg import spsolve

from soft_wetting.fluid import forms
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag

ROOT = Path(__file__).resolve().parent.parent
R, L, ZM, EPS = 2.0, 4.0, 2.0, 0.125


def traction_profile(n_y: int):
    msh, ft = tube_rectangle(MPI.COMM_SELF, R, L, 8, n_y, y_grading=band_grading(ZM / L, 0.15, 0.7))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=EPS, mobility=1.0,
                                     viscosity_liquid=0.01, viscosity_ambient=0.01,
                                     axisymmetric=True)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
    s = FluidSolver(msh, coeffs, bnd, dt=1.0, newton=NewtonSettings(mode="newton"))
    s.set_initial(lambda x: np.tanh((ZM - x[1]) / (math.sqrt(2.0) * EPS)))
    for _ in range(3):
        s.solve()
        s.advance()
    reaction = s.wall_reaction()[0::2]
    ds = ufl.Measure("ds", domain=msh, subdomain_data=ft)
    u, v = ufl.TrialFunction(s.V_u), ufl.TestFunction(s.V_u)
    A = dolfinx.fem.petsc.assemble_matrix(
        fem.form(ufl.inner(u, v) * ufl.SpatialCoordinate(msh)[0] * ds(int(FacetTag.INTERFACE))))
    A.assemble()
    indptr, indices, data = A.getValuesCSR()
    mass = csr_matrix((data, indices, indptr))
    wall = s.wall_dofs[0::2]  # the r components of the wall nodes (unrolled)
    sub = mass[wall][:, wall]
    t = spsolve(sub.tocsc(), reaction)
    z = s.interface_coordinates()[:, 1]
    order = np.argsort(z)
    return z[order], t[order], 0.3 * L / (0.7 * n_y) / EPS


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    zz = np.linspace(ZM - 1.0, ZM + 1.0, 400)
    exact = 3.0 / (4.0 * math.sqrt(2.0) * EPS) / np.cosh((zz - ZM) / (math.sqrt(2.0) * EPS)) ** 4
    ax.plot((zz - ZM) / EPS, exact, "k-", lw=2, label="T(z), MODEL §5.1")
    for n_y, style in ((18, "s--"), (36, "o:")):
        z, t, h = traction_profile(n_y)
        keep = np.abs(z - ZM) < 1.0
        ax.plot((z[keep] - ZM) / EPS, t[keep], style, ms=3, label=f"fluid reaction, h = {h:.2f}ε")
    ax.set_xlabel("(z − z_cl)/ε")
    ax.set_ylabel("normal wall traction / (γ/ℓ)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = ROOT / "docs/figures"
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "fluid_traction.png", dpi=120)
    print(f"wrote {out / 'fluid_traction.png'}")


if __name__ == "__main__":
    main()
