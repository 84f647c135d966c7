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


# the parts of a coupled run's wall time, in the order `time_breakdown` reports them
TIME_PARTS = ("fluid solve", "wall force", "solid solve", "solid io", "transfer", "mesh motion",
              "coupler", "accept", "observables", "output", "other")


def time_breakdown(timings: dict[str, float], loop_seconds: dict[str, float] | None = None,
                   loop_wall: float | None = None) -> dict[str, float]:
    """Seconds per part of the coupled run (`TIME_PARTS`), from `CoupledSoftWetting.timings`
    and, for a whole run, the time loop's `loop_seconds` and total wall time.

    The modules are timed as the coupler calls them, nested: the interface's calls contain the
    solid's, so the transfer is the interface's time less the solid's own. The coupler is the
    rest of the trial steps (the fixed-point update, the acceleration, the residual norms); with
    the loop's numbers, "steps" beyond the trial steps themselves are the retried steps' rest,
    and "other" is the loop's time outside its booked stages (stop rules, the log).
    """
    tm = timings
    fluid = tm.get("fluid solve", 0.0)
    wall_force = tm.get("fluid write", 0.0) + tm.get("fluid read", 0.0)
    solid = tm.get("solid solve", 0.0)
    solid_io = tm.get("solid read", 0.0) + tm.get("solid write", 0.0)
    transfer = (tm.get("interface read", 0.0) + tm.get("interface write", 0.0)
                + tm.get("interface solve", 0.0) - solid_io - tm.get("solid solve", 0.0))
    motion, step = tm.get("mesh motion", 0.0), tm.get("step", 0.0)
    out = {"fluid solve": fluid, "wall force": wall_force, "solid solve": solid,
           "solid io": solid_io, "transfer": transfer, "mesh motion": motion,
           "coupler": step - fluid - wall_force - solid - solid_io - transfer - motion}
    if loop_seconds is not None:
        out["coupler"] += loop_seconds.get("steps", 0.0) - step
        out["accept"] = loop_seconds.get("accept", 0.0)  # both modules advance, the mesh moves
        out["observables"] = loop_seconds.get("observables", 0.0)
        out["output"] = loop_seconds.get("output", 0.0)
        if loop_wall is not None:
            out["other"] = loop_wall - sum(loop_seconds.values())
    return out
