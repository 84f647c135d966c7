"""A direct solver for one fixed matrix: factorise once, back-substitute many times (MUMPS LU).

The solid's matrix is constant while Δt is: the time stepper calls :meth:`DirectSolver.set_matrix`
only when the step changes, and :meth:`solve` for every right-hand side (every step, every coupling
iteration). Options live under a prefix (default ``sw_solid_``), set by
:func:`soft_wetting._petsc.make_ksp`: command-line flags such as
``-sw_solid_pc_factor_mat_solver_type superlu_dist`` win over the scene's, which win over the
defaults set here.
"""

from __future__ import annotations

from soft_wetting._petsc import PETSc, make_ksp

from soft_wetting.errors import SolverError

DEFAULT_OPTIONS = {
    "ksp_type": "preonly",
    "pc_type": "lu",
    "pc_factor_mat_solver_type": "mumps",
    # MUMPS: more workspace for the saddle-point pivots, no null-pivot detection surprises.
    "mat_mumps_icntl_14": 80,
}


class DirectSolver:
    """KSP wrapper that owns one factorisation and checks every converged reason."""

    def __init__(self, comm, prefix: str = "sw_solid_", options: dict | None = None) -> None:
        self.prefix = prefix
        self.ksp = make_ksp(comm, prefix, DEFAULT_OPTIONS, options)
        self.factorisations = 0

    def set_matrix(self, A: PETSc.Mat) -> None:
        """Use A from now on; the factorisation happens at the next solve (once)."""
        self.ksp.setOperators(A)
        self.ksp.setFromOptions()
        self.ksp.setUp()
        self.factorisations += 1

    def solve(self, b: PETSc.Vec, x: PETSc.Vec) -> None:
        self.ksp.solve(b, x)
        reason = self.ksp.getConvergedReason()
        if reason < 0:
            raise SolverError(f"solid linear solve failed (KSP reason {reason}, prefix "
                              f"{self.prefix}); check the PETSc options under that prefix")
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)

    def destroy(self) -> None:
        self.ksp.destroy()
