"""Acceleration of the Dirichlet–Neumann fixed point x = H(x) on the interface velocity.

Notation (per coupling iteration k of one time step): x_k is the interface velocity handed to the
fluid, x̃_k = H(x_k) the velocity the solid returns, r_k = x̃_k − x_k the residual. An accelerator
maps (x_k, x̃_k, r_k) to the next input x_{k+1}.

* :class:`ConstantRelaxation`: x_{k+1} = x_k + ω r_k.
* :class:`Aitken`: the same with ω updated by the secant (Aitken Δ²) rule of Küttler & Wall 2008.
* :class:`IQNILS`: interface quasi-Newton with an inverse Jacobian from a least-squares model
  (Degroote, Bathe & Vierendeels 2009), with reuse of earlier time steps and QR filtering
  (Haelterman et al. 2016), in the formulation preCICE documents.

MODEL.md §12: at this project's viscosity ratio the plain Dirichlet–Neumann map contracts by
≈ η/η_s ≈ 4e-4 per iteration, so under-relaxation only slows it down; every scheme here therefore
starts a step with ω₀ = 1 by default.

All global operations go through :class:`~soft_wetting.coupling.interface.InterfaceNorm`, i.e. one
``Allreduce`` per reduction, so the iterates are the same on any number of ranks up to round-off.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from mpi4py import MPI

from soft_wetting.coupling.interface import InterfaceNorm
from soft_wetting.reporting import LOG

__all__ = [
    "Accelerator",
    "Aitken",
    "ConstantRelaxation",
    "IQNILS",
    "filtered_qr",
]



class Accelerator(Protocol):
    """What the coupler asks of an acceleration scheme."""

    def start_step(self) -> None:
        """Forget the iterates of an unfinished step (a new step or a retry begins)."""

    def propose(self, x: np.ndarray, x_tilde: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The next interface input from the current input, output and residual (a new array)."""

    def converged(self, x_tilde: np.ndarray, residual: np.ndarray) -> None:
        """The iteration met the tolerances with this output and residual (no proposal follows)."""

    def accept_step(self) -> None:
        """The current step converged and was accepted: keep what later steps may reuse."""

    def save_state(self) -> dict[str, np.ndarray]:
        """History that later steps depend on, as plain arrays (meaningful between steps)."""

    def restore_state(self, state: dict[str, np.ndarray]) -> None:
        """Reinstate a :meth:`save_state` snapshot."""


def _check_omega(omega: float, name: str) -> float:
    if not (np.isfinite(omega) and omega > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {omega!r}")
    return float(omega)


class ConstantRelaxation:
    """x_{k+1} = x_k + ω r_k.

    On the linear map H(x) = Jx + d the error obeys e_{k+1} = ((1 − ω)I + ωJ) e_k, so the
    asymptotic rate is max_i |1 − ω(1 − λ_i)| over the eigenvalues λ_i of J.
    """

    def __init__(self, omega: float = 1.0) -> None:
        self.omega = _check_omega(omega, "omega")

    def start_step(self) -> None:
        pass

    def propose(self, x: np.ndarray, x_tilde: np.ndarray, residual: np.ndarray) -> np.ndarray:
        return x + self.omega * residual

    def converged(self, x_tilde: np.ndarray, residual: np.ndarray) -> None:
        pass

    def accept_step(self) -> None:
        pass

    def save_state(self) -> dict[str, np.ndarray]:
        return {}

    def restore_state(self, state: dict[str, np.ndarray]) -> None:
        pass


class Aitken:
    """Relaxation with the dynamic Aitken factor ω_k = −ω_{k−1} ⟨r_{k−1}, Δr⟩ / ‖Δr‖².

    Here Δr = r_k − r_{k−1}: the secant step along the last residual difference, exact when J is
    a multiple of the identity. The first iteration of every step uses ``omega0`` (1 by default,
    MODEL §12).
    ``omega_max`` optionally bounds |ω| (None: unbounded).
    """

    def __init__(self, omega0: float = 1.0, omega_max: float | None = None,
                 comm: MPI.Comm | None = None) -> None:
        self.omega0 = _check_omega(omega0, "omega0")
        self.omega_max = None if omega_max is None else _check_omega(omega_max, "omega_max")
        self.norm = InterfaceNorm(comm)
        self.omega = self.omega0
        self._previous_residual: np.ndarray | None = None

    def start_step(self) -> None:
        self.omega = self.omega0
        self._previous_residual = None

    def propose(self, x: np.ndarray, x_tilde: np.ndarray, residual: np.ndarray) -> np.ndarray:
        if self._previous_residual is not None:
            difference = residual - self._previous_residual
            denominator = self.norm.dot(difference, difference)
            if denominator > 0.0:
                numerator = self.norm.dot(self._previous_residual, difference)
                self.omega = -self.omega * numerator / denominator
                if self.omega_max is not None:
                    self.omega = float(np.clip(self.omega, -self.omega_max, self.omega_max))
        self._previous_residual = residual.copy()
        LOG.debug("Aitken omega = %.6g", self.omega)
        return x + self.omega * residual

    def converged(self, x_tilde: np.ndarray, residual: np.ndarray) -> None:
        self._previous_residual = None

    def accept_step(self) -> None:
        self._previous_residual = None

    def save_state(self) -> dict[str, np.ndarray]:
        return {}

    def restore_state(self, state: dict[str, np.ndarray]) -> None:
        pass


def filtered_qr(columns: list[np.ndarray], norm: InterfaceNorm, threshold: float
                ) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """QR factorisation of the column list with the relative (QR2-type) filter, distributed.

    Columns are processed in the given order (newest first in IQN-ILS). Each is orthogonalised
    against the kept ones by classical Gram–Schmidt applied twice (CGS2), and dropped if what is
    left is shorter than ``threshold`` times its original length, i.e. if it is linearly dependent
    on the kept columns to that relative precision.

    Why CGS2 with per-column reductions rather than one ``Allreduce`` of the Gram matrix VᵀV: the
    residual differences of one step span the whole convergence history, so their lengths differ by
    the ratio of the first to the last residual (1e6 and more) and κ(V) is at least that large;
    the normal equations square it (κ² ≳ 1e12) and leave few correct digits, while CGS2 is as
    accurate as Householder QR, O(ε κ) (Giraud et al., Numer. Math. 101, 2005). Its cost is three
    reductions of ≤ m + 1 numbers per column, microseconds next to one fluid or solid solve.

    Returns (Q, R, kept) with Q of shape (n_local, p) orthonormal over the communicator, R (p, p)
    upper triangular, ``kept`` the indices of the p columns retained, so Q R = V[:, kept].
    """
    n_local = columns[0].size if columns else 0
    q_matrix = np.empty((n_local, len(columns)))
    r_matrix = np.zeros((len(columns), len(columns)))
    kept: list[int] = []
    for index, column in enumerate(columns):
        p = len(kept)
        q = q_matrix[:, :p]
        first = norm.column_dots(np.column_stack([q, column]), column)
        length = float(np.sqrt(max(first[-1], 0.0)))
        if not np.isfinite(length) or length == 0.0:
            LOG.debug("QR filter: column %d has zero or non-finite length, dropped", index)
            continue
        coefficients = first[:-1].copy()
        remainder = column - q @ coefficients
        correction = norm.column_dots(q, remainder)
        remainder -= q @ correction
        coefficients += correction
        remainder_length = norm.norm(remainder)
        if remainder_length < threshold * length:
            LOG.debug("QR filter: column %d dropped (%.3g < %.3g x %.3g)", index,
                         remainder_length, threshold, length)
            continue
        q_matrix[:, p] = remainder / remainder_length
        r_matrix[:p, p] = coefficients
        r_matrix[p, p] = remainder_length
        kept.append(index)
    p = len(kept)
    return q_matrix[:, :p].copy(), r_matrix[:p, :p].copy(), kept


def _back_substitute(upper: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve R c = rhs for upper triangular R (small, replicated on every rank)."""
    solution = np.zeros_like(rhs)
    for i in range(rhs.size - 1, -1, -1):
        solution[i] = (rhs[i] - upper[i, i + 1:] @ solution[i + 1:]) / upper[i, i]
    return solution


class IQNILS:
    """Interface quasi-Newton, inverse Jacobian by least squares (IQN-ILS).

    In iteration k the columns v_i = r_{i+1} − r_i, w_i = x̃_{i+1} − x̃_i of this step (newest
    first), followed by those of the last ``reuse_steps`` accepted steps, form V and W. With
    c = argmin ‖V c + r_k‖ (filtered QR of V, :func:`filtered_qr`), the update is
    x_{k+1} = x̃_k + W c. For a linear map this is GMRES in disguise: with n independent columns
    (n + 1 evaluations for n interface dofs) the next update is exact, so at most n + 2
    evaluations, the last one confirming convergence. The last difference of a converged step is
    kept as well (:meth:`converged`), for reuse.

    * ``omega0``: the first iteration of a step is x_1 = x_0 + ω₀ r_0 (no column of this step yet),
      unless ``quasi_newton_first_iteration`` is set and reused columns exist, in which case they
      already give a quasi-Newton step.
    * ``filter_threshold``: relative QR2 filter; a column is dropped (permanently) when less than
      this fraction of its length is independent of the newer kept columns. 1e-2 (as in preCICE's
      tutorials) discards columns whose coefficients would amplify the inconsistency between steps
      (reused columns come from a slightly different Jacobian, and carry solver tolerances) by more
      than 100. On exactly linear fakes a looser 1e-4 reuses more (docs/coupling.md).
    * ``max_columns``: keep at most this many (newest) columns; None: no cap beyond the filter.
    """

    def __init__(self, omega0: float = 1.0, reuse_steps: int = 8, filter_threshold: float = 1e-2,
                 max_columns: int | None = None, quasi_newton_first_iteration: bool = False,
                 comm: MPI.Comm | None = None) -> None:
        self.omega0 = _check_omega(omega0, "omega0")
        if reuse_steps < 0:
            raise ValueError(f"reuse_steps must be >= 0, got {reuse_steps}")
        if not 0.0 <= filter_threshold < 1.0:
            raise ValueError(f"filter_threshold must lie in [0, 1), got {filter_threshold}")
        if max_columns is not None and max_columns < 1:
            raise ValueError(f"max_columns must be >= 1 or None, got {max_columns}")
        self.reuse_steps = int(reuse_steps)
        self.filter_threshold = float(filter_threshold)
        self.max_columns = max_columns
        self.quasi_newton_first_iteration = bool(quasi_newton_first_iteration)
        self.norm = InterfaceNorm(comm)
        # Newest first. Age 0: this step; age a: the a-th accepted step before it.
        self._v: list[np.ndarray] = []
        self._w: list[np.ndarray] = []
        self._age: list[int] = []
        self._previous_residual: np.ndarray | None = None
        self._previous_output: np.ndarray | None = None

    @property
    def n_columns(self) -> int:
        """Columns currently stored (after filtering)."""
        return len(self._v)

    def start_step(self) -> None:
        self._keep([i for i, age in enumerate(self._age) if age > 0])
        self._previous_residual = None
        self._previous_output = None

    def _keep(self, indices: list[int]) -> None:
        self._v = [self._v[i] for i in indices]
        self._w = [self._w[i] for i in indices]
        self._age = [self._age[i] for i in indices]

    def propose(self, x: np.ndarray, x_tilde: np.ndarray, residual: np.ndarray) -> np.ndarray:
        first_iteration = self._previous_residual is None
        self._add_difference(x_tilde, residual)
        if not self._v or (first_iteration and not self.quasi_newton_first_iteration):
            return x + self.omega0 * residual
        q, r, kept = filtered_qr(self._v, self.norm, self.filter_threshold)
        if len(kept) < len(self._v):
            LOG.debug("IQN-ILS: QR filter dropped %d of %d columns",
                         len(self._v) - len(kept), len(self._v))
            self._keep(kept)
        if not kept:
            return x + self.omega0 * residual
        coefficients = _back_substitute(r, -self.norm.column_dots(q, residual))
        return x_tilde + np.column_stack(self._w) @ coefficients

    def _add_difference(self, x_tilde: np.ndarray, residual: np.ndarray) -> None:
        """Insert the column pair from the previous to this iterate (newest first)."""
        if self._previous_residual is not None:
            self._v.insert(0, residual - self._previous_residual)
            self._w.insert(0, x_tilde - self._previous_output)
            self._age.insert(0, 0)
            if self.max_columns is not None and len(self._v) > self.max_columns:
                self._keep(list(range(self.max_columns)))
        self._previous_residual = residual.copy()
        self._previous_output = x_tilde.copy()

    def converged(self, x_tilde: np.ndarray, residual: np.ndarray) -> None:
        """Keep the last difference of the step too: unused now, but reused by later steps
        (what preCICE does when a time window converges)."""
        self._add_difference(x_tilde, residual)
        self._previous_residual = None
        self._previous_output = None

    def accept_step(self) -> None:
        self._age = [age + 1 for age in self._age]
        self._keep([i for i, age in enumerate(self._age) if age <= self.reuse_steps])
        self._previous_residual = None
        self._previous_output = None

    def save_state(self) -> dict[str, np.ndarray]:
        n_local = self._v[0].size if self._v else 0
        return {
            "v": np.array(self._v).reshape(len(self._v), n_local),
            "w": np.array(self._w).reshape(len(self._w), n_local),
            "age": np.array(self._age, dtype=np.int64),
        }

    def restore_state(self, state: dict[str, np.ndarray]) -> None:
        self._v = [np.array(row, dtype=np.float64) for row in state["v"]]
        self._w = [np.array(row, dtype=np.float64) for row in state["w"]]
        self._age = [int(a) for a in state["age"]]
        self._previous_residual = None
        self._previous_output = None
