"""When a step's matrix is factorised afresh, and when an older LU preconditions it (fluid, solid).

A fresh MUMPS factorisation costs tens of back-substitutions, and a step's matrix changes little
from one step to the next. The fluid's linearised Jacobian moves with the mesh (the wall's
displacement increment) and with c and μ by one step (MODEL §13, "Reuse factors across steps");
the translating solid's moves with Δt and the frame velocity V_f, which a frame following the
contact line changes every step. With ``mode = "reuse"`` a new step's matrix is assembled as
always, but the KSP keeps the factors of an older matrix as its preconditioner (PETSc's
``KSPSetReusePreconditioner``) and FGMRES solves the current system to a relative residual
``rtol``. The systems are ill-conditioned, so ``rtol`` is set by the answer's difference to the
direct solution (docs/fluid.md, "Reusing the factorisation"; docs/solid.md, "Reusing the
solid's factorisation"), not by the residual alone.

The factors are refreshed

* when a solve needed more than ``max_krylov`` iterations (for the next matrix: the old factors
  have aged past paying for themselves);
* when Δt differs from the factorised step's by more than the factor ``dt_ratio`` (the 1/Δt block
  of the matrix scales with it);
* after `invalidate`: a restart or new initial data make the old factors belong to another
  trajectory (the fluid), or the matrix's Dirichlet rows moved (the translating solid's inflow
  end when V_f changes sign). A mesh move (`set_geometry`, every coupled step) does not: it is
  the slow change the old factors are meant to absorb;
* at once, for the same system, when a solve with old factors fails (one retry).

This object is the bookkeeping and the counters; the solvers
(:class:`~soft_wetting.fluid.solver.FluidSolver`,
:class:`~soft_wetting.solid.linear_solver.DirectSolver`) own the PETSc objects. ``mode = "fresh"``
is the behaviour without reuse (``preonly``: every new matrix is factorised), counted the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

MODES = ("fresh", "reuse")
# a solve with old factors is abandoned (and repeated with fresh ones) after this many times the
# Krylov bound: by then a refactorisation is cheaper than carrying on
GIVE_UP_FACTOR = 3


@dataclass(frozen=True)
class FactorisationSettings:
    """The scene's [solver] fluid_* or solid_* keys (see `soft_wetting.config.schema.Solver`)."""

    mode: str = "fresh"
    max_krylov: int = 20
    dt_ratio: float = 2.0
    rtol: float = 1e-10

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"factorisation mode={self.mode!r}; allowed: {', '.join(MODES)}")

    def petsc_defaults(self) -> dict:
        """The KSP options of the mode (the scene's [petsc.fluid] and the command line win)."""
        direct = {"pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
        if self.mode == "fresh":
            return {"ksp_type": "preonly", **direct}
        cap = GIVE_UP_FACTOR * self.max_krylov
        return {"ksp_type": "fgmres", "ksp_rtol": self.rtol, "ksp_atol": 0.0,
                "ksp_max_it": cap, "ksp_gmres_restart": cap, **direct}


class FactorReuse:
    """The decision "refactorise now?" and the counters of factorisations and Krylov iterations.

    The solver calls `refactor_for(dt)` after assembling a new matrix, `solved(its)` after every
    linear solve, `refactored(dt)` when it forced fresh factors after a failure, `invalidate()`
    when the accepted state is replaced from outside the time stepping.
    """

    def __init__(self, settings: FactorisationSettings | None = None):
        self.settings = settings or FactorisationSettings()
        self.factorisations = 0
        self.last_krylov = 0
        self.total_krylov = 0
        self._dt = None  # the Δt of the factorised matrix
        self._valid = False  # factors exist and belong to this trajectory
        self._aged = False  # the last solve needed more than max_krylov iterations
        self._current = False  # the factors are those of the matrix the KSP holds now

    @property
    def reusing(self) -> bool:
        return self.settings.mode == "reuse"

    @property
    def factors_current(self) -> bool:
        """Whether the factors are of the assembled matrix (a failure then is not theirs)."""
        return self._current

    def invalidate(self) -> None:
        """The accepted state was replaced (restart, new initial data): refactorise next."""
        self._valid = False

    def refactor_for(self, dt: float) -> bool:
        """A new matrix of time step `dt` was assembled: whether to factorise it (and record)."""
        fresh = not self.reusing or not self._valid or self._aged or self._dt_changed(dt)
        if fresh:
            self.refactored(dt)
        else:
            self._current = False
        return fresh

    def refactored(self, dt: float) -> None:
        """The KSP factorises the matrix it holds, of time step `dt`."""
        self.factorisations += 1
        self._dt = float(dt)
        self._valid = True
        self._aged = False
        self._current = True

    def solved(self, iterations: int) -> None:
        self.last_krylov = int(iterations)
        self.total_krylov += int(iterations)
        if self.reusing and iterations > self.settings.max_krylov:
            self._aged = True

    def _dt_changed(self, dt: float) -> bool:
        ratio = max(dt / self._dt, self._dt / dt)
        return ratio > self.settings.dt_ratio * (1.0 + 1e-12)
