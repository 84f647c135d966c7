"""The finite-strain (geometrically nonlinear) Kelvin–Voigt wall: Newton on each implicit step.

The same step object as `KelvinVoigtLayer` (it is a subclass: the state, the time scheme's rate
coefficients, the coupler face read/solve/write/advance, save/restore and the observables are
shared), with the residual of `finite_forms` in place of the linear system: incompressible
neo-Hookean elasticity, Kelvin–Voigt viscosity on the rate of deformation, γ_s on the current
surface, Taylor–Hood P2–P1 on the reference mesh.

Newton: the Jacobian is the exact (UFL) derivative of the residual, assembled and factorised
(MUMPS LU) every iteration, starting from the accepted displacement and the last pressure. A step
has converged when the residual's 2-norm falls below ``NEWTON_ATOL`` (in G0 ℓ per unit width: the
round-off floor of the assembled residual is orders of magnitude lower) or below ``NEWTON_RTOL``
times its value at the first iterate; ``NEWTON_MAX_IT`` iterations without that raise a
`SolverError` on every rank (the norms are global).
"""

from __future__ import annotations

import math

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import PETSc

import dolfinx.fem.petsc as fem_petsc
import ufl
from dolfinx import fem

from soft_wetting.errors import SolverError
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.reporting import LOG
from soft_wetting.solid import finite_forms, forms
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer

NEWTON_ATOL = 1e-10
NEWTON_RTOL = 1e-10
NEWTON_MAX_IT = 25


class FiniteStrainLayer(KelvinVoigtLayer):
    """Lab-frame neo-Hookean Kelvin–Voigt (or elastic) layer; the face of `KelvinVoigtLayer`.

    Differences in meaning: ``interface_load = "traction"`` is a traction per *current* wall
    length (scaled by the surface Jacobian); ``params.surface_form`` and
    ``params.reference_tension`` do not apply (γ_s acts on the current surface, exactly).
    ``newton_iterations`` counts the iterations of the last solve.
    """

    def __init__(self, *args, **kwargs) -> None:
        self.newton_iterations = 0
        self.newton_total = 0
        super().__init__(*args, **kwargs)
        self._dw = fem_petsc.create_vector(self.W)

    def _build_forms(self) -> None:
        msh, kin, lp = self.mesh, self.kin, self.load
        meta = {"quadrature_degree": finite_forms.QUADRATURE_DEGREE}
        dx = ufl.Measure("dx", domain=msh, metadata=meta)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=self.facet_tags, metadata=meta)
        ds_free = ds(int(FacetTag.FREE_SURFACE))
        n = ufl.FacetNormal(msh)
        centre = lp.start + lp.speed * self.time
        T = forms.traction_profile(lp.kind, kin.wall_coordinate - centre,
                                   eps_over_ell=lp.eps_over_ell, gamma_ratio=lp.gamma_ratio,
                                   width=lp.width, pressure=lp.pressure)
        dead_load = self.load_on * T * kin.toward_fluid
        current = self.traction_ext if self.interface_load == "traction" else None
        d, p = ufl.split(self.w)
        psi, q = ufl.TestFunctions(self.W)
        rate = self.c0 * d + self.c1 * self.d_n + self.c2 * self.d_nm1
        gamma = fem.Constant(msh, PETSc.ScalarType(self.params.surface_tension))
        eta = (fem.Constant(msh, PETSc.ScalarType(self.params.viscosity))
               if self.params.viscosity != 0.0 else None)
        R = finite_forms.step_residual(kin, d, p, psi, q, rate, eta, gamma, n, dx, ds_free,
                                       dead_load, current)
        self.residual_form = fem.form(R)
        self.jacobian_form = fem.form(ufl.derivative(R, self.w, ufl.TrialFunction(self.W)))
        self._b = fem_petsc.create_vector(self.W)

    def _assemble_residual(self) -> float:
        b = self._b
        with b.localForm() as local:
            local.set(0.0)
        fem_petsc.assemble_vector(b, self.residual_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        if self.interface_load == "force" and self.force_ext.size:
            with b.localForm() as local:
                local.array[self.v0_to_w[self._iface]] -= self._force_acting
        # The iterate satisfies the homogeneous Dirichlet data: those residual rows are zero.
        fem_petsc.set_bc(b, self.bcs)
        return b.norm()

    def _assemble_jacobian(self) -> None:
        if self._A is None:
            self._A = fem_petsc.create_matrix(self.jacobian_form)
        self._A.zeroEntries()
        fem_petsc.assemble_matrix(self._A, self.jacobian_form, bcs=self.bcs)
        self._A.assemble()
        self.solver.set_matrix(self._A)

    def solve(self) -> None:
        """Newton for the step t → t + Δt from the accepted state (nothing is committed)."""
        if self._dt is None:
            raise SolverError("solid: set_time_step(dt) before solve()")
        dt = self._dt
        c0, c1, c2 = self.rate_coefficients(dt)
        self.c0.value, self.c1.value, self.c2.value = c0, c1, c2
        t_new = self.t + dt
        self.time.value = t_new
        self.load_on.value = 1.0 if t_new >= self.load.start_time - 1e-12 else 0.0
        self.w.x.array[self.v0_to_w] = self.d_n.x.array  # initial iterate: the accepted state
        self.w.x.scatter_forward()
        first = None
        for it in range(NEWTON_MAX_IT + 1):
            norm = self._assemble_residual()
            if not math.isfinite(norm):
                raise SolverError(f"solid Newton: residual is {norm} at iteration {it}, "
                                  f"t = {t_new:g} τ (Δt = {dt:g} τ)")
            first = norm if first is None else first
            if norm <= NEWTON_ATOL or norm <= NEWTON_RTOL * first:
                break
            if it == NEWTON_MAX_IT:
                raise SolverError(
                    f"solid Newton did not converge in {NEWTON_MAX_IT} iterations at "
                    f"t = {t_new:g} τ (Δt = {dt:g} τ): residual {norm:.3e}, allowed "
                    f"≤ max({NEWTON_ATOL:g}, {NEWTON_RTOL:g} × {first:.3e}); reduce the load "
                    "or the time step")
            self._assemble_jacobian()
            self.solver.solve(self._b, self._dw)
            self.w.x.petsc_vec.axpy(-1.0, self._dw)
            self.w.x.scatter_forward()
        self.newton_iterations = it
        self.newton_total += it
        LOG.debug("solid Newton: %d iterations, residual %.3e (first %.3e)", it, norm, first)
        self.d_new.x.array[:] = self.w.x.array[self.v0_to_w]
        self.v_new.x.array[:] = (c0 * self.d_new.x.array + c1 * self.d_n.x.array
                                 + c2 * self.d_nm1.x.array)

    def destroy(self) -> None:
        self._dw.destroy()
        super().destroy()
