"""The steady ridge under a traction moving at constant speed, solved in the co-moving frame.

One linear solve of (D, W, p) on the translating reference layer (forms in
`soft_wetting.solid.forms.comoving_forms`, where the transport stabilisation is argued). This is
what the analytical model computes (MODEL §5.3) and the cheap path for the paper's Fig. 1b: no time
stepping, no travelling refinement. Boundary data: D = W = 0 on the bonded surface; W = 0 on both
ends (clamped far from the load); D = 0 on the end where material enters the frame (s = L for
V > 0, the material moves at −V e_s), on both ends for V = 0, nothing else at the outflow.
"""

from __future__ import annotations

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import PETSc

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from soft_wetting.errors import SolverError
from soft_wetting.fem_spaces import collapse
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.solid import forms
from soft_wetting.solid.kelvin_voigt import LoadSpec, SolidParameters, mixed_space, zero_dirichlet
from soft_wetting.solid.linear_solver import DirectSolver
from soft_wetting.solid.observables import RidgeObservables, SurfaceProfile


class ComovingRidge:
    """Steady co-moving solve for ``load.speed`` = V; the load centre sits at ``load.start``."""

    def __init__(self, msh, facet_tags, params: SolidParameters | None = None,
                 load: LoadSpec | None = None, supg: bool = True,
                 petsc_options: dict | None = None, prefix: str = "sw_solid_") -> None:
        params = params or SolidParameters()
        load = load or LoadSpec()
        self.mesh, self.facet_tags, self.params, self.load = msh, facet_tags, params, load
        self.comm = msh.comm
        self.W = mixed_space(msh, 2)
        self.V0, self.d_map = collapse(self.W.sub(0))
        _, self.w_map = collapse(self.W.sub(1))
        self.kin = forms.Kinematics(params.kind, ufl.SpatialCoordinate(msh), params.orientation)
        speed = float(load.speed) * (1.0 if params.viscosity > 0 else 0.0)
        self.speed = speed
        inflow = [FacetTag.SOLID_OUTLET_END] if speed > 0 else [FacetTag.SOLID_INLET_END]
        if speed == 0:
            inflow = [FacetTag.SOLID_INLET_END, FacetTag.SOLID_OUTLET_END]
        ends = (FacetTag.SOLID_INLET_END, FacetTag.SOLID_OUTLET_END)
        self.bcs = [zero_dirichlet(self.W, 0, facet_tags, (FacetTag.BONDED, *inflow)),
                    zero_dirichlet(self.W, 1, facet_tags, (FacetTag.BONDED, *ends))]
        dx = ufl.Measure("dx", domain=msh)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=facet_tags)
        n = ufl.FacetNormal(msh)
        T = forms.traction_profile(load.kind, self.kin.wall_coordinate - load.start,
                                   eps_over_ell=load.eps_over_ell, gamma_ratio=load.gamma_ratio,
                                   width=load.width, pressure=load.pressure)
        D, Wv, p = ufl.TrialFunctions(self.W)
        chi, psi, q = ufl.TestFunctions(self.W)
        gamma = fem.Constant(msh, PETSc.ScalarType(params.surface_tension))
        eta = fem.Constant(msh, PETSc.ScalarType(params.viscosity))
        a, L = forms.comoving_forms(self.kin, (D, Wv, p), (chi, psi, q), speed,
                                    T * self.kin.toward_fluid, eta, gamma, n, dx,
                                    ds(int(FacetTag.FREE_SURFACE)), ufl.CellDiameter(msh),
                                    params.surface_form, params.reference_tension, supg)
        self.a_form, self.L_form = fem.form(a), fem.form(L)
        self.solution = fem.Function(self.W)
        self.displacement = fem.Function(self.V0, name="displacement")
        self.velocity = fem.Function(self.V0, name="velocity")
        self.surface = SurfaceProfile(self.V0, facet_tags, params.kind,
                                      orientation=params.orientation)
        self.solver = DirectSolver(self.comm, prefix, petsc_options)

    def solve(self) -> RidgeObservables:
        A = fem_petsc.assemble_matrix(self.a_form, bcs=self.bcs)
        A.assemble()
        b = fem_petsc.assemble_vector(self.L_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(b, self.bcs)  # homogeneous data: no lifting needed
        self.solver.set_matrix(A)
        self.solver.solve(b, self.solution.x.petsc_vec)
        A.destroy()
        b.destroy()
        self.displacement.x.array[:] = self.solution.x.array[self.d_map]
        self.velocity.x.array[:] = self.solution.x.array[self.w_map]
        finite = bool(np.all(np.isfinite(self.displacement.x.array)))
        if not self.comm.allreduce(finite, op=MPI.LAND):  # collective: every rank raises
            raise SolverError(f"co-moving solid solve produced NaN/inf at V = {self.speed:g}")
        return self.observables()

    def observables(self) -> RidgeObservables:
        return self.surface.observables(self.displacement, self.load.start, self.load.slope_step)

    def profile(self) -> tuple[np.ndarray, np.ndarray]:
        """(ξ, H) along the surface, ξ relative to the load centre."""
        return self.surface.s - self.load.start, self.surface.values(self.displacement)

    def dofs_global(self) -> int:
        return self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs

    def destroy(self) -> None:
        self.solver.destroy()
