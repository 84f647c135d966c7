"""Interface data between the fluid and the solid: velocities one way, forces the other.

Both modules describe the interface by the reference coordinate s of their interface dofs along
the (straight) reference wall — z in the tube, x for a planar layer — and hand over per-dof vectors
(n_dofs × 2). The solid's trace is a continuous piecewise-quadratic (P2) or linear function of s;
the transfer

- interpolates the solid's trace at the fluid's dof positions (velocity, displacement): matrix P;
- maps nodal forces (the fluid's variationally consistent reaction) back with Pᵀ, which preserves
  the total force exactly because the trace basis is a partition of unity (each column of P sums
  over the solid dofs of a fluid dof to one).

For a conforming interface P is a permutation, so both directions are exact. The interface is small
(≲ 10⁴ dofs): the owned coordinates of every rank are gathered once, P is built on every rank,
and each rank keeps the rows and columns of its own dofs.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

MATCH_TOLERANCE = 1e-9  # relative to the interface length: coincident dofs are one point


def _gather(comm, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All ranks' arrays concatenated in rank order, and the offset of each rank's block."""
    if comm is None or comm.size == 1:
        return np.asarray(local), np.array([0, len(local)])
    parts = comm.allgather(np.asarray(local))
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in parts])])
    return np.concatenate(parts), offsets


def trace_elements(s_dofs: np.ndarray, degree: int) -> np.ndarray:
    """Group the sorted interface dofs of a P1/P2 trace into elements (index triples or pairs).

    For P2 on a straight line the sorted dofs alternate vertex, midpoint, vertex, ...; a dof is a
    midpoint exactly when it lies halfway between its neighbours, which we check.
    """
    order = np.argsort(s_dofs, kind="stable")
    n = len(order)
    if degree == 1:
        return np.stack([order[:-1], order[1:]], axis=1)
    if degree != 2 or n % 2 != 1:
        raise ValueError(f"a P{degree} trace on a line needs an odd number of dofs, got {n}")
    elems = np.stack([order[0:-2:2], order[1:-1:2], order[2::2]], axis=1)
    s = s_dofs[elems]
    mid_err = np.abs(s[:, 1] - 0.5 * (s[:, 0] + s[:, 2]))
    if np.any(mid_err > 1e-6 * (s[:, 2] - s[:, 0]).max()):
        raise ValueError("interface dofs are not vertex/midpoint pairs of a P2 trace")
    return elems


def interpolation_matrix(s_source: np.ndarray, degree: int,
                         s_target: np.ndarray) -> sparse.csr_matrix:
    """P with (P u)_i = u_h(s_target_i), u_h the P1/P2 trace through the source dof values."""
    elems = trace_elements(s_source, degree)
    left = s_source[elems[:, 0]]
    right = s_source[elems[:, -1]]
    span = right[-1] - left[0]
    tol = MATCH_TOLERANCE * span
    if s_target.min() < left[0] - tol or s_target.max() > right[-1] + tol:
        raise ValueError(f"target interface [{s_target.min():g}, {s_target.max():g}] is not "
                         f"inside the source interface [{left[0]:g}, {right[-1]:g}]")
    e = np.clip(np.searchsorted(right, s_target - tol), 0, len(elems) - 1)
    t = np.clip((s_target - left[e]) / (right[e] - left[e]), 0.0, 1.0)  # local coordinate
    for node in (0.0, 0.5, 1.0) if degree == 2 else (0.0, 1.0):  # coincident dofs: exact weights
        t[np.abs(t - node) < 1e-9] = node
    if degree == 1:
        weights = np.stack([1 - t, t], axis=1)
    else:
        weights = np.stack([(1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1)], axis=1)
    rows = np.repeat(np.arange(len(s_target)), elems.shape[1])
    cols = elems[e].ravel()
    mat = sparse.csr_matrix((weights.ravel(), (rows, cols)), shape=(len(s_target), len(s_source)))
    mat.eliminate_zeros()
    return mat


class LineInterfaceTransfer:
    """Velocities solid → fluid by interpolation, forces fluid → solid by its transpose.

    Args:
        s_solid: reference coordinate of this rank's owned solid interface dofs.
        s_fluid: the same for the fluid.
        solid_degree: polynomial degree of the solid's trace (2 for Taylor–Hood).
        comm: the communicator both modules live on (None: serial).
    """

    def __init__(self, s_solid: np.ndarray, s_fluid: np.ndarray, solid_degree: int = 2,
                 comm=None):
        self.comm = comm
        s_all, self._solid_offsets = _gather(comm, np.asarray(s_solid, dtype=float))
        f_all, self._fluid_offsets = _gather(comm, np.asarray(s_fluid, dtype=float))
        rank = 0 if comm is None else comm.rank
        self._solid_slice = slice(*self._solid_offsets[rank:rank + 2])
        self._fluid_slice = slice(*self._fluid_offsets[rank:rank + 2])
        self.matrix = interpolation_matrix(s_all, solid_degree, f_all)
        self.is_permutation = bool(self.matrix.nnz == len(f_all) and
                                   np.allclose(self.matrix.data, 1.0))

    def values_to_fluid(self, solid_values: np.ndarray) -> np.ndarray:
        """Interface velocity/displacement (owned solid dofs × comps) at the owned fluid dofs."""
        full, _ = _gather(self.comm, np.asarray(solid_values))
        return np.asarray(self.matrix[self._fluid_slice] @ full)

    def forces_to_solid(self, fluid_forces: np.ndarray) -> np.ndarray:
        """Nodal forces on the owned fluid dofs → nodal forces on the owned solid dofs."""
        full, _ = _gather(self.comm, np.asarray(fluid_forces))
        return np.asarray(self.matrix.T[self._solid_slice] @ full)


class SolidSeenFromFluid:
    """The solid with its interface expressed in the fluid's dofs, for the Dirichlet–Neumann loop.

    `read` takes the fluid's nodal wall forces, `write` returns the solid's `wall_velocity()` (the
    fluid's no-slip datum: the material velocity in the lab frame, minus V_f e_z in a translating
    one) at the fluid's wall dofs; everything else is the solid's own. The coupler's arrays are flat
    (dof-major, `components` values per dof), as both modules hand them over.
    """

    def __init__(self, solid, transfer: LineInterfaceTransfer, components: int = 2):
        self.solid = solid
        self.transfer = transfer
        self.components = components

    def read(self, fluid_forces: np.ndarray) -> None:
        forces = self.transfer.forces_to_solid(np.reshape(fluid_forces, (-1, self.components)))
        self.solid.read(forces.ravel())

    def solve(self) -> None:
        self.solid.solve()

    def write(self) -> np.ndarray:
        values = np.reshape(self.solid.wall_velocity(), (-1, self.components))
        return self.transfer.values_to_fluid(values).ravel()

    def save_state(self):
        return self.solid.save_state()

    def restore_state(self, state) -> None:
        self.solid.restore_state(state)

    def advance(self) -> None:
        self.solid.advance()
