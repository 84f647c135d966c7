"""What the linearised fluid step keeps between solves of one step.

In the ``"linearised"`` mode the Jacobian depends only on the accepted state, Δt and the mesh, not
on the wall velocity, which enters as Dirichlet data. The Dirichlet–Neumann coupler solves one
step several times with new wall data, so the factorisation is reused (one back-substitution)
and, while only the wall velocity changed, the step's right-hand side before `set_bc` too (only
the lifting of the changed wall values is assembled). This object is the bookkeeping of that
reuse: which step the factorisation and the kept right-hand side belong to, and the kept vectors.
It lives apart from :class:`~soft_wetting.fluid.solver.FluidSolver` so that the rule "when may a
solve reuse what" is one small class, readable and testable on its own.
"""

from __future__ import annotations

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import PETSc

import dolfinx.fem.petsc
import numpy as np
from mpi4py import MPI


class LinearisedStepCache:
    """Keys of the factorised step and of the kept right-hand side, and the kept vectors.

    A step key is (state version, step count, Δt): the state version changes whenever the
    accepted state or the mesh changes outside `advance` (`invalidate`).
    """

    def __init__(self, comm):
        self.comm = comm
        self._state_version = 0
        self._factorised_for = None
        self._rhs_for = None
        self._rhs_step = None  # the right-hand side before set_bc
        self._rhs_lift = None  # work vector of the wall lifting
        self._rhs_x0 = None  # x0 of the wall lifting: the wall velocity the kept one used
        self._rhs_inflow = None

    def invalidate(self) -> None:
        """The accepted state or the geometry changed: nothing kept belongs to the next solve."""
        self._state_version += 1

    def key(self, step_count: int, dt: float) -> tuple:
        """The key of a solve of step `step_count` with time step `dt` from the current state."""
        return (self._state_version, step_count, float(dt))

    @property
    def factorised_for(self):
        """The key of the step whose Jacobian the KSP holds, factorised or preconditioned by
        an older step's factors (`factor_reuse`); None: no reuse."""
        return self._factorised_for

    def set_factorised(self, key) -> None:
        """Record that the KSP now holds the Jacobian of step `key` (None: of none)."""
        self._factorised_for = key

    def keep_rhs(self, b: PETSc.Vec, wall_velocity: np.ndarray, velocity_dofs: np.ndarray,
                 inflow: np.ndarray, key) -> None:
        """Keep `b` (before set_bc) with the wall velocity (at `velocity_dofs` of the mixed
        space) and inflow values it was lifted with, as the right-hand side of step `key`."""
        if self._rhs_step is None:
            self._rhs_step = b.duplicate()
            self._rhs_lift = b.duplicate()
            self._rhs_x0 = b.duplicate()
        b.copy(self._rhs_step)
        with self._rhs_x0.localForm() as loc:
            loc.set(0.0)
            loc.array[velocity_dofs] = wall_velocity
        self._rhs_inflow = inflow.copy()
        self._rhs_for = key

    def forget_rhs(self) -> None:
        """Drop the kept right-hand side: the next solve assembles it over the whole mesh."""
        self._rhs_for = None

    def rhs_kept_for(self, key, inflow: np.ndarray) -> bool:
        """Whether the kept right-hand side belongs to step `key` and the inflow is unchanged
        (the key covers state, geometry and Δt); the same answer on every rank."""
        same = (self._rhs_for == key and self._rhs_inflow is not None
                and np.array_equal(self._rhs_inflow, inflow))
        return self.comm.allreduce(bool(same), op=MPI.LAND)

    def rhs_with_new_wall(self, b: PETSc.Vec, wall_lifting_form, wall_bc) -> None:
        """b = the kept right-hand side + J[:, wall](g_new − g_kept) (before set_bc): x is the
        accepted state and only the wall Dirichlet values changed, so the residual is the kept
        one and only the lifting changes; `wall_lifting_form` is the Jacobian over the cells
        holding a wall dof."""
        lift = self._rhs_lift
        with lift.localForm() as loc:
            loc.set(0.0)
        dolfinx.fem.petsc.apply_lifting(lift, [wall_lifting_form], bcs=[[wall_bc]],
                                        x0=[self._rhs_x0], alpha=-1.0)
        lift.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        self._rhs_step.copy(b)
        b.axpy(1.0, lift)

    def destroy(self) -> None:
        for vec in (self._rhs_step, self._rhs_lift, self._rhs_x0):
            if vec is not None:
                vec.destroy()
