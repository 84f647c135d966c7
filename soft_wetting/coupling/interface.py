"""The contract between the coupler and a physics module, and global reductions over interface dofs.

The coupler never sees a mesh: each module hands it a numpy array of the interface values on the
dofs this rank *owns* (ghosts excluded, so that every dof is counted once in a reduction). All
global quantities (dot products, norms) go through :class:`InterfaceNorm`, which reduces over the
module's communicator. That keeps the coupler free of dolfinx and testable with fake solvers.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from mpi4py import MPI

__all__ = ["InterfaceNorm", "InterfaceSolver"]


@runtime_checkable
class InterfaceSolver(Protocol):
    """A physics module as the coupler sees it.

    Contract (what the coupler relies on):

    * ``read`` stores the interface input for the next ``solve``: the wall velocity for the fluid
      (a Dirichlet datum), the wall traction for the solid (a Neumann load), as a 1-D float array
      over the owned interface dofs in the module's own fixed ordering.
    * ``solve`` computes the step from the last *accepted* state and the last input; it does not
      commit anything, so calling it again with a different input (the next coupling iteration, or
      a retry with a smaller Δt) starts from the same state.
    * ``write`` returns the interface output of the last ``solve`` (traction from the fluid,
      velocity from the solid), same layout as the partner's ``read``. Before any ``solve`` the
      solid's ``write`` returns its accepted interface velocity (the coupler's starting value).
    * ``advance`` accepts the converged step (the solved state becomes the accepted state).
    * ``save_state``/``restore_state`` snapshot and reinstate the accepted state, for checkpoints.
    """

    def read(self, values: np.ndarray) -> None: ...

    def solve(self) -> None: ...

    def write(self) -> np.ndarray: ...

    def save_state(self) -> object: ...

    def restore_state(self, state: object) -> None: ...

    def advance(self) -> None: ...


class InterfaceNorm:
    """Global dot products and norms of interface arrays distributed over a communicator.

    Each rank passes only its owned entries; the result is the same on every rank (one
    ``Allreduce`` per call). ``COMM_SELF`` gives plain serial numpy semantics.
    """

    def __init__(self, comm: MPI.Comm | None = None) -> None:
        self.comm = MPI.COMM_WORLD if comm is None else comm

    def dot(self, a: np.ndarray, b: np.ndarray) -> float:
        """Global ⟨a, b⟩."""
        return float(self.comm.allreduce(float(np.dot(a, b)), op=MPI.SUM))

    def norm(self, a: np.ndarray) -> float:
        """Global Euclidean norm; NaN or inf on any rank gives NaN/inf on every rank."""
        return float(np.sqrt(self.comm.allreduce(float(np.dot(a, a)), op=MPI.SUM)))

    def column_dots(self, columns: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Global Cᵀb for a local block ``columns`` of shape (n_local, m), in one reduction."""
        local = np.ascontiguousarray(columns.T @ b, dtype=np.float64)
        result = np.empty_like(local)
        self.comm.Allreduce(local, result, op=MPI.SUM)
        return result

    def global_size(self, a: np.ndarray) -> int:
        """Number of interface dofs over all ranks."""
        return int(self.comm.allreduce(int(a.size), op=MPI.SUM))
