"""The Dirichlet–Neumann coupler: one time step of fluid and solid iterated to a common interface.

Per step (MODEL.md "The coupling is partitioned"): the predictor guesses the interface velocity
x_0; then for k = 0, 1, …

    fluid.read(x_k); fluid.solve(); t_k = fluid.write()          # wall velocity → wall traction
    solid.read(t_k); solid.solve(); x̃_k = solid.write()          # traction → interface velocity
    r_k = x̃_k − x_k

until ‖r_k‖ ≤ abs_tol or ‖r_k‖ ≤ rel_tol ‖x̃_k‖ (global norms over owned dofs); otherwise the
accelerator proposes x_{k+1}. The velocity of the converged step is x̃_k, the solid's own.

Who advances: by default :meth:`DirichletNeumannCoupler.step` accepts a converged step itself
(``fluid.advance(); solid.advance()``, then the predictor and accelerator histories are updated).
A driver that may still reject a converged step (e.g. a time-step error estimate) calls
``step(dt, accept=False)`` and then :meth:`~DirichletNeumannCoupler.accept`, or simply calls
``step`` again with another Δt. A failed step raises and commits nothing, so the driver can retry
with a smaller Δt directly (the modules' ``solve`` always starts from their accepted state).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
from mpi4py import MPI

from soft_wetting.coupling.acceleration import IQNILS, Accelerator, Aitken, ConstantRelaxation
from soft_wetting.coupling.errors import CouplingDivergence, CouplingNotConverged
from soft_wetting.coupling.interface import InterfaceNorm, InterfaceSolver
from soft_wetting.coupling.predictor import Predictor, make_predictor
from soft_wetting.coupling.report import CouplingReport, CouplingStepSummary
from soft_wetting.reporting import LOG

if TYPE_CHECKING:
    from soft_wetting.config.schema import Coupling

__all__ = ["DirichletNeumannCoupler", "coupler_from_config"]



class DirichletNeumannCoupler:
    """Iterates a fluid and a solid :class:`InterfaceSolver` to a converged interface per step.

    Args:
        fluid: reads the wall velocity, writes the wall traction.
        solid: reads the traction, writes the interface velocity.
        accelerator: :class:`ConstantRelaxation`, :class:`Aitken` or :class:`IQNILS`.
        predictor: first guess of a step from accepted steps (:mod:`.predictor`).
        abs_tol, rel_tol: converged when ‖r‖ ≤ abs_tol or ‖r‖ ≤ rel_tol ‖x̃‖.
        max_iterations: evaluations of fluid + solid per step before :class:`CouplingNotConverged`.
        comm: communicator of the interface arrays (default COMM_WORLD).
        divergence_window, divergence_factor: :class:`CouplingDivergence` when the residual grew in
            each of the last ``divergence_window`` iterations and by at least ``divergence_factor``
            overall; a NaN/inf residual raises at once.
        initial_velocity: the accepted interface velocity at the start; None: ``solid.write()``
            before the first step.
    """

    def __init__(self, fluid: InterfaceSolver, solid: InterfaceSolver, accelerator: Accelerator,
                 predictor: Predictor, abs_tol: float = 1e-10, rel_tol: float = 1e-6,
                 max_iterations: int = 30, comm: MPI.Comm | None = None, *,
                 divergence_window: int = 3, divergence_factor: float = 10.0,
                 initial_velocity: np.ndarray | None = None) -> None:
        if not (abs_tol >= 0.0 and rel_tol >= 0.0 and (abs_tol > 0.0 or rel_tol > 0.0)):
            raise ValueError(f"tolerances must be >= 0 and not both 0: abs_tol={abs_tol}, "
                             f"rel_tol={rel_tol}")
        if max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {max_iterations}")
        if divergence_window < 1 or divergence_factor <= 1.0:
            raise ValueError("divergence_window must be >= 1 and divergence_factor > 1")
        self.fluid = fluid
        self.solid = solid
        self.accelerator = accelerator
        self.predictor = predictor
        self.abs_tol = float(abs_tol)
        self.rel_tol = float(rel_tol)
        self.max_iterations = int(max_iterations)
        self.divergence_window = int(divergence_window)
        self.divergence_factor = float(divergence_factor)
        self.norm = InterfaceNorm(comm)
        self.steps_accepted = 0
        self._accepted: np.ndarray | None = None
        if initial_velocity is not None:
            self._seed(initial_velocity)
        self._pending: tuple[np.ndarray, float | None] | None = None
        self._last_report: CouplingStepSummary | None = None

    @property
    def last_report(self) -> CouplingStepSummary | None:
        """What the last `step` did (also when it raised); None before the first."""
        return self._last_report

    def _seed(self, velocity: np.ndarray) -> None:
        self._accepted = np.array(velocity, dtype=np.float64, copy=True)
        self.predictor.record(self._accepted, None)

    @property
    def interface_velocity(self) -> np.ndarray | None:
        """The accepted interface velocity (owned dofs), None before anything was seeded."""
        return None if self._accepted is None else self._accepted.copy()

    def step(self, dt: float | None = None, *, accept: bool = True) -> CouplingReport:
        """Iterate one time step of size ``dt`` (None: as the last) to convergence.

        Raises:
            CouplingDivergence: NaN/inf residual, or steady growth (see the class docstring).
            CouplingNotConverged: ``max_iterations`` without meeting the tolerances.
        """
        if self._accepted is None:
            self._seed(self.solid.write())
        self._pending = None
        self.accelerator.start_step()
        report = CouplingReport(step=self.steps_accepted + 1, dt=dt)
        seconds: tuple[list[float], list[float]] = ([], [])
        t_start = time.perf_counter()
        try:
            x_tilde = self._iterate(report, dt, seconds)
        finally:
            self._last_report = CouplingStepSummary(
                step=report.step, dt=dt, converged=report.converged,
                iterations=report.iterations, residual_norms=tuple(report.residual_norms),
                relative_residuals=tuple(report.relative_residuals),
                fluid_solve_seconds=tuple(seconds[0]), solid_solve_seconds=tuple(seconds[1]),
                seconds=time.perf_counter() - t_start)
        LOG.debug("coupling step %d: %d iterations, |r| = %.3e", report.step, report.iterations,
                    report.final_residual)
        self._pending = (x_tilde, dt)
        if accept:
            self.accept()
        return report

    def _iterate(self, report: CouplingReport, dt: float | None,
                 seconds: tuple[list[float], list[float]]) -> np.ndarray:
        """The iterations of one step into `report` (and the solve times into `seconds`);
        returns the converged interface velocity."""
        x = self.predictor.predict(dt)
        for iteration in range(1, self.max_iterations + 1):
            self.fluid.read(x)
            t0 = time.perf_counter()
            self.fluid.solve()
            seconds[0].append(time.perf_counter() - t0)
            traction = np.array(self.fluid.write(), dtype=np.float64, copy=True)
            self.solid.read(traction)
            t0 = time.perf_counter()
            self.solid.solve()
            seconds[1].append(time.perf_counter() - t0)
            x_tilde = np.array(self.solid.write(), dtype=np.float64, copy=True)
            residual = x_tilde - x
            residual_norm = self.norm.norm(residual)
            output_norm = self.norm.norm(x_tilde)
            report.iterations = iteration
            report.residual_norms.append(residual_norm)
            report.relative_residuals.append(residual_norm / output_norm if output_norm > 0.0
                                             else float("inf"))
            LOG.debug("step %d iteration %d: |r| = %.3e, |r|/|x| = %.3e", report.step,
                         iteration, residual_norm, report.relative_residuals[-1])
            if not (np.isfinite(residual_norm) and np.isfinite(output_norm)):
                raise CouplingDivergence(
                    f"coupling step {report.step}: non-finite interface residual at iteration "
                    f"{iteration} (residual norms: {report.history()})", report)
            if residual_norm <= self.abs_tol or residual_norm <= self.rel_tol * output_norm:
                report.converged = True
                self.accelerator.converged(x_tilde, residual)
                break
            self._check_growth(report)
            if iteration == self.max_iterations:
                raise CouplingNotConverged(
                    f"coupling step {report.step}: not converged in {iteration} iterations, "
                    f"|r| = {residual_norm:.3e} (|r|/|x| = {report.relative_residuals[-1]:.3e}) "
                    f"against abs_tol = {self.abs_tol:.1e}, rel_tol = {self.rel_tol:.1e} "
                    f"(residual norms: {report.history()})", report)
            x = self.accelerator.propose(x, x_tilde, residual)
        return x_tilde

    def _check_growth(self, report: CouplingReport) -> None:
        norms = report.residual_norms
        window = self.divergence_window
        if len(norms) <= window:
            return
        recent = norms[-window - 1:]
        growing = all(b > a for a, b in zip(recent[:-1], recent[1:], strict=True))
        if growing and recent[-1] >= self.divergence_factor * recent[0]:
            raise CouplingDivergence(
                f"coupling step {report.step}: residual grew in each of the last {window} "
                f"iterations, by {recent[-1] / recent[0]:.3g}x, up to iteration "
                f"{report.iterations} (residual norms: {report.history()})", report)

    def accept(self) -> None:
        """Accept the last converged step: advance both modules and the coupler's history."""
        if self._pending is None:
            raise RuntimeError("no converged coupling step to accept")
        velocity, dt = self._pending
        self._pending = None
        self.fluid.advance()
        self.solid.advance()
        self._accepted = velocity
        self.predictor.record(velocity, dt)
        self.accelerator.accept_step()
        self.steps_accepted += 1

    def save_state(self) -> dict[str, np.ndarray]:
        """The coupler's own history (not the modules'), plain arrays, between steps.

        Arrays hold this rank's owned dofs: restore on the same partition.
        """
        state = {"steps_accepted": np.array(self.steps_accepted, dtype=np.int64),
                 "seeded": np.array(self._accepted is not None)}
        if self._accepted is not None:
            state["interface_velocity"] = self._accepted.copy()
        for key, value in self.predictor.save_state().items():
            state[f"predictor.{key}"] = value
        for key, value in self.accelerator.save_state().items():
            state[f"accelerator.{key}"] = value
        return state

    def restore_state(self, state: dict[str, np.ndarray]) -> None:
        """Reinstate :meth:`save_state`; the next :meth:`step` continues identically."""
        self.steps_accepted = int(state["steps_accepted"])
        self._accepted = (np.array(state["interface_velocity"], dtype=np.float64)
                          if bool(state["seeded"]) else None)
        self._pending = None
        self.predictor.restore_state({key.removeprefix("predictor."): value
                                      for key, value in state.items()
                                      if key.startswith("predictor.")})
        self.accelerator.restore_state({key.removeprefix("accelerator."): value
                                        for key, value in state.items()
                                        if key.startswith("accelerator.")})


def coupler_from_config(cfg: Coupling, fluid: InterfaceSolver, solid: InterfaceSolver,
                        comm: MPI.Comm | None = None) -> DirichletNeumannCoupler:
    """Build the coupler a scene's ``[coupling]`` section asks for.

    ``cfg`` is a :class:`soft_wetting.config.schema.Coupling`; ``relaxation`` is ω for ``constant``
    and ω₀ (first iteration of a step) for ``aitken`` and ``iqn_ils``.
    """
    if cfg.scheme == "constant":
        accelerator: Accelerator = ConstantRelaxation(cfg.relaxation)
    elif cfg.scheme == "aitken":
        accelerator = Aitken(omega0=cfg.relaxation, comm=comm)
    elif cfg.scheme == "iqn_ils":
        accelerator = IQNILS(omega0=cfg.relaxation, reuse_steps=cfg.reuse_steps, comm=comm,
                             quasi_newton_first_iteration=cfg.quasi_newton_first_iteration)
    else:
        raise ValueError(f"unknown coupling scheme {cfg.scheme!r}")
    return DirichletNeumannCoupler(fluid, solid, accelerator, make_predictor(cfg.predictor),
                                   abs_tol=cfg.abs_tolerance, rel_tol=cfg.rel_tolerance,
                                   max_iterations=cfg.max_iterations, comm=comm)
