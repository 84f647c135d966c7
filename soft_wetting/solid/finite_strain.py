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
`SolverError` on every rank (the norms are global). Each Newton step is damped by halving until
the residual decreases (at most ``LINE_SEARCH_HALVINGS`` times): from rest, the first Newton
iterate is the linear answer, which under a concentrated load inverts cells at the tip.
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
LINE_SEARCH_HALVINGS = 10


class NewtonSteps:
    """Newton with a damped line search for one implicit step of a finite-strain layer.

    Shared by the lab-frame `FiniteStrainLayer` and the translating-frame
    `finite_translating.FiniteTranslatingLayer`. The layer provides the mixed unknown ``w``, its
    accepted values ``_w_accepted`` (every solve starts there, so that a solve depends on the
    accepted state alone: restart, repeated coupler solves), ``residual_form`` and
    ``jacobian_form``, the vectors ``_b`` and ``_dw``, ``bcs`` (homogeneous), ``solver`` (a
    `DirectSolver`), and, for ``interface_load = "force"``, the rows ``_force_rows`` of ``w``
    where the coupler's nodal forces act. The mixin keeps ``_w_accepted`` with the layer's own
    accepted state (``advance``, ``save_state``/``restore_state``) and destroys ``_dw``.
    """

    newton_iterations = 0
    newton_total = 0

    def _assemble_residual(self) -> float:
        b = self._b
        with b.localForm() as local:
            local.set(0.0)
        fem_petsc.assemble_vector(b, self.residual_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        if self.interface_load == "force" and self.force_ext.size:
            with b.localForm() as local:
                local.array[self._force_rows] -= self._force_acting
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

    def _line_search(self, norm: float, t_new: float) -> float:
        """w ← w − α δw with the first α = 1, ½, ¼, … that makes the residual finite and smaller
        (a full step at a strong load can invert cells, J ≤ 0, where ln J is undefined)."""
        start = self.w.x.array.copy()
        alpha = 1.0
        for _ in range(LINE_SEARCH_HALVINGS + 1):
            self.w.x.array[:] = start
            self.w.x.petsc_vec.axpy(-alpha, self._dw)
            self.w.x.scatter_forward()
            trial = self._assemble_residual()
            if math.isfinite(trial) and (trial < norm or trial <= NEWTON_ATOL):
                return trial
            alpha *= 0.5
        raise SolverError(f"solid Newton: no decrease of the residual {norm:.3e} along the "
                          f"Newton direction down to step {2 * alpha:g} at t = {t_new:g} τ; "
                          "reduce the load or the time step")

    def _newton(self, dt: float, t_new: float) -> None:
        """Solve the step's residual for ``w`` from the accepted state (nothing is committed).

        The initial iterate takes the step's Dirichlet values (zero) first: in the translating
        frame the end where d = 0 moves with the sign of V_f.
        """
        self.w.x.array[:] = self._w_accepted
        for bc in self.bcs:
            bc.set(self.w.x.array)
        self.w.x.scatter_forward()
        norm = self._assemble_residual()
        if not math.isfinite(norm):
            raise SolverError(f"solid Newton: the initial residual is {norm} at t = {t_new:g} τ")
        first, it = norm, 0
        while not (norm <= NEWTON_ATOL or norm <= NEWTON_RTOL * first):
            if it == NEWTON_MAX_IT:
                raise SolverError(
                    f"solid Newton did not converge in {NEWTON_MAX_IT} iterations at "
                    f"t = {t_new:g} τ (Δt = {dt:g} τ): residual {norm:.3e}, allowed "
                    f"≤ max({NEWTON_ATOL:g}, {NEWTON_RTOL:g} × {first:.3e}); reduce the load "
                    "or the time step")
            self._assemble_jacobian()
            self.solver.solve(self._b, self._dw)
            norm = self._line_search(norm, t_new)
            it += 1
        self.newton_iterations = it
        self.newton_total += it
        LOG.debug("solid Newton: %d iterations, residual %.3e (first %.3e)", it, norm, first)

    def advance(self) -> None:
        super().advance()
        self._w_accepted[:] = self.w.x.array

    def save_state(self) -> dict:
        return {**super().save_state(), "w": self._w_accepted.copy()}

    def restore_state(self, state: dict) -> None:
        super().restore_state(state)
        self._w_accepted[:] = state["w"]
        self.w.x.array[:] = state["w"]

    def destroy(self) -> None:
        self._dw.destroy()
        super().destroy()


class FiniteStrainLayer(NewtonSteps, KelvinVoigtLayer):
    """Lab-frame neo-Hookean Kelvin–Voigt (or elastic) layer; the face of `KelvinVoigtLayer`.

    Differences in meaning: ``interface_load = "traction"`` is a traction per *current* wall
    length (scaled by the surface Jacobian); ``params.surface_form`` and
    ``params.reference_tension`` do not apply (γ_s acts on the current surface, exactly).
    ``newton_iterations`` counts the iterations of the last solve.
    """

    def __init__(self, *args, **kwargs) -> None:
        self.load_scale = None  # set in _build_forms (the mesh is known there)
        super().__init__(*args, **kwargs)
        self._dw = fem_petsc.create_vector(self.W)
        self._w_accepted = self.w.x.array.copy()  # (d^n, p^n): every Newton solve starts here

    def _build_forms(self) -> None:
        msh, kin, lp = self.mesh, self.kin, self.load
        self.load_scale = fem.Constant(msh, PETSc.ScalarType(1.0))
        meta = {"quadrature_degree": finite_forms.QUADRATURE_DEGREE}
        dx = ufl.Measure("dx", domain=msh, metadata=meta)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=self.facet_tags, metadata=meta)
        ds_free = ds(int(FacetTag.FREE_SURFACE))
        n = ufl.FacetNormal(msh)
        centre = lp.start + lp.speed * self.time
        T = forms.traction_profile(lp.kind, kin.wall_coordinate - centre,
                                   eps_over_ell=lp.eps_over_ell, gamma_ratio=lp.gamma_ratio,
                                   width=lp.width, pressure=lp.pressure)
        dead_load = self.load_scale * self.load_on * T * kin.toward_fluid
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

    @property
    def _force_rows(self):
        return self.v0_to_w[self._iface]

    def solve(self) -> None:
        """Newton for the step t → t + Δt from the accepted state (nothing is committed)."""
        dt, coefficients, t_new = self._start_step()
        self._newton(dt, t_new)
        self.d_new.x.array[:] = self.w.x.array[self.v0_to_w]
        self._set_velocity(coefficients)

    def solve_static(self, increments: int = 1) -> None:
        """The elastic layer's equilibrium under the prescribed load, by load continuation.

        The prescribed traction is scaled by k/``increments``, k = 1 … increments, each Newton
        solve starting from the previous equilibrium (a concentrated load applied at once makes
        the first Newton iterate, the linear answer, invert cells at the tip). Accepts the result.
        """
        if self.params.viscosity != 0.0:
            raise ValueError("solve_static is the elastic layer's (viscosity 0): a Kelvin–Voigt "
                             "layer reaches its equilibrium by time stepping")
        for k in range(1, increments + 1):
            self.load_scale.value = k / increments
            self.step(1.0)
        self.load_scale.value = 1.0
