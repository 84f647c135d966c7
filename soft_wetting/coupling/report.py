"""What a step of the coupling iteration did: the working report the coupler fills while it
iterates (and hands to its errors), and the frozen record of the last step it exposes as
`DirichletNeumannCoupler.last_report`."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class CouplingReport:
    """What one step of the coupling iteration did."""

    step: int
    dt: float | None
    iterations: int = 0
    residual_norms: list[float] = field(default_factory=list)
    relative_residuals: list[float] = field(default_factory=list)
    converged: bool = False

    @property
    def final_residual(self) -> float:
        """‖r‖ of the last iteration (NaN before the first)."""
        return self.residual_norms[-1] if self.residual_norms else float("nan")

    def history(self, head: int = 3, tail: int = 8) -> str:
        """The residual history as text for messages: all of it, or its first and last entries."""
        text = [f"{r:.3e}" for r in self.residual_norms]
        if len(text) > head + tail + 1:
            text = text[:head] + [f"... ({len(text) - head - tail} more)"] + text[-tail:]
        return ", ".join(text)


@dataclass(frozen=True)
class CouplingStepSummary:
    """A read-only record of the last :meth:`DirichletNeumannCoupler.step`, converged or not.

    Benchmarks read iteration counts, residual histories and the cost of each module's solve
    here instead of wrapping the coupler or the modules at run time. Seconds are wall time on
    this rank (`time.perf_counter`), one entry per iteration.
    """

    step: int
    dt: float | None
    converged: bool
    iterations: int
    residual_norms: tuple[float, ...]
    relative_residuals: tuple[float, ...]
    fluid_solve_seconds: tuple[float, ...]
    solid_solve_seconds: tuple[float, ...]
    seconds: float  # the whole step, both modules' read/solve/write and the accelerator
