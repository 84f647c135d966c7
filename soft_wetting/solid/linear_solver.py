"""The solid's linear solver: one factorisation, back-substituted many times (MUMPS LU), or an
older step's factorisation preconditioning FGMRES on the current matrix.

The solid's matrix is constant while Δt (and, on the translating reference, the frame velocity
V_f) is: the layer calls :meth:`DirectSolver.set_matrix` only when they change, and :meth:`solve`
for every right-hand side (every step, every coupling iteration). A frame that follows the
contact line changes V_f every step, so with ``factorisation.mode = "fresh"`` the solid is
factorised every step; with ``"reuse"`` the factors of an older matrix precondition the new one
until they age (:class:`~soft_wetting.factor_reuse.FactorReuse` decides when to refresh them).
Options live under a prefix (default ``sw_solid_``), set by :func:`soft_wetting._petsc.make_ksp`:
command-line flags such as ``-sw_solid_pc_factor_mat_solver_type superlu_dist`` win over the
scene's, which win over the defaults set here.
"""

from __future__ import annotations

from soft_wetting._petsc import PETSc, make_ksp

from soft_wetting.errors import SolverError
from soft_wetting.factor_reuse import FactorisationSettings, FactorReuse
from soft_wetting.reporting import LOG

# MUMPS: more workspace for the saddle-point pivots, no null-pivot detection surprises.
MUMPS_OPTIONS = {"mat_mumps_icntl_14": 80}
DEFAULT_OPTIONS = {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps",
                   **MUMPS_OPTIONS}


class DirectSolver:
    """KSP wrapper that owns the factorisation, decides when to refresh it, and checks every
    converged reason."""

    def __init__(self, comm, prefix: str = "sw_solid_", options: dict | None = None,
                 factorisation: FactorisationSettings | None = None) -> None:
        self.prefix = prefix
        self._factors = FactorReuse(factorisation)
        defaults = {**self._factors.settings.petsc_defaults(), **MUMPS_OPTIONS}
        self.ksp = make_ksp(comm, prefix, defaults, options)
        if self._factors.reusing:
            # the last answer (the previous coupling iteration's, or the previous step's) is the
            # guess; the test stays relative to |b|
            self.ksp.setInitialGuessNonzero(True)
        self._dt: float | None = None

    @property
    def factorisation(self) -> FactorisationSettings:
        return self._factors.settings

    @property
    def factorisations(self) -> int:
        """LU factorisations since the solver was built."""
        return self._factors.factorisations

    @property
    def krylov_iterations(self) -> int:
        """FGMRES iterations of the last solve (0 in fresh mode)."""
        return self._factors.last_krylov

    @property
    def krylov_iterations_total(self) -> int:
        return self._factors.total_krylov

    def set_matrix(self, A: PETSc.Mat, dt: float = 1.0, refactor: bool = False) -> None:
        """Use A (new entries) from now on, a matrix of time step `dt`. Fresh mode: it is
        factorised at the next solve. Reuse mode: the older factors precondition it unless they
        have aged, Δt moved past the ratio, or `refactor` says the matrix's structure of
        Dirichlet rows changed."""
        self._dt = float(dt)
        self.ksp.setOperators(A)
        if refactor and self._factors.reusing:
            self._factors.invalidate()
        fresh = self._factors.refactor_for(self._dt)
        self.ksp.getPC().setReusePreconditioner(not fresh)

    def solve(self, b: PETSc.Vec, x: PETSc.Vec) -> None:
        reason = self._try_solve(b, x)
        if reason < 0 and not self._factors.factors_current:
            LOG.info("solid: KSP reason %d with reused factors; refactorising", reason)
            self.ksp.getPC().setReusePreconditioner(False)
            self._factors.refactored(self._dt if self._dt is not None else 1.0)
            reason = self._try_solve(b, x)
        if reason < 0:
            raise SolverError(f"solid linear solve failed (KSP reason {reason}, prefix "
                              f"{self.prefix}); check the PETSc options under that prefix")
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)

    def _try_solve(self, b: PETSc.Vec, x: PETSc.Vec) -> int:
        try:
            self.ksp.solve(b, x)
        except PETSc.Error as exc:
            raise SolverError(f"solid: the linear solver failed ({exc})") from exc
        if self._factors.reusing:
            self._factors.solved(self.ksp.getIterationNumber())
        return self.ksp.getConvergedReason()

    def destroy(self) -> None:
        self.ksp.destroy()
