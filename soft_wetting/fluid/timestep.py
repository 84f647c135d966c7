"""Adaptive time-step control for the monolithic fluid step.

Criterion (stated, not an error estimate): a step is accepted when the solve succeeded and the
phase field changed by at most ``dc_reject`` anywhere (max |c^{n+1} - c^n|; through the interface
|Δc| ≈ Δz/(√2ε), so 0.5 means the interface moved less than ≈ 0.7ε). After a step the next Δt aims
at ``dc_target``: Δt ← Δt·clip(0.9·dc_target/|Δc|, 1/2, 2), and Newton iterations above
``max_iterations_target`` shrink it by 0.7. A rejected step (solver failure or |Δc| > dc_reject) is
retried at half the step; below ``dt_min`` the run stops with a SolverError naming the cause.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class PhaseChangeRule:
    """How far the phase field may change in one step: aim at ``target``, refuse above ``reject``.

    The one definition of the |Δc| rule, shared by the fluid's own step controller, the rigid-wall
    driver and the coupled step.
    """

    target: float = 0.1
    reject: float = 0.5


PHASE_CHANGE = PhaseChangeRule()

# Below this contact-line speed (ℓ/τ) the rule sets no bound: a contact line at rest would
# otherwise ask for an infinite step, and a speed near zero is z_cl's hopping noise.
CONTACT_LINE_SPEED_FLOOR = 1e-6


def contact_line_step_limit(v_mesh: float, v_solid: float, eps: float, h_cl: float,
                            c1: float) -> float:
    """The largest Δt with |v| Δt ≤ c1 · min(ε, h_cl) (MODEL §13); inf when there is no bound.

    The contact line must cross a fraction of the interface width and of a cell per step on two
    counts: the phase field it drags through the fluid's mesh (`v_mesh`) and its load, with the
    ridge tip under it, through the points at which the solid takes its time derivative
    (`v_solid`). In the lab frame those are the wall material, and both speeds are v_cl. In the
    translating frame the solid's ∂_t d is taken at fixed mesh points (the transport term
    carries the material through them), so both are v_cl − V_f: a contact line at rest in the
    frame is a steady state of the step whatever Δt. A speed that is not a number (no history
    yet), below `CONTACT_LINE_SPEED_FLOOR`, or c1 = 0 (the rule off) sets no bound.
    """
    speeds = [abs(v) for v in (v_mesh, v_solid) if math.isfinite(v)]
    v = max(speeds, default=0.0)
    if c1 <= 0.0 or v < CONTACT_LINE_SPEED_FLOOR:
        return math.inf
    return c1 * min(eps, h_cl) / v


NEWTON_ITERATIONS_TARGET = 6  # Newton iterations above which a step counts as hard


@dataclass
class StepController:
    dt: float
    dt_min: float
    dt_max: float
    adaptive: bool = True
    dc_target: float = PHASE_CHANGE.target
    dc_reject: float = PHASE_CHANGE.reject
    max_iterations_target: int = NEWTON_ITERATIONS_TARGET

    def accept(self, dc: float) -> bool:
        """Whether a solved step whose phase field changed by `dc` is accepted."""
        return not self.adaptive or dc <= self.dc_reject

    def next_dt(self, dc: float, iterations: int) -> float:
        """The step after an accepted one."""
        if not self.adaptive:
            return self.dt
        factor = 2.0 if dc <= 0.0 else min(2.0, max(0.5, 0.9 * self.dc_target / dc))
        if iterations > self.max_iterations_target:
            factor = min(factor, 0.7)
        self.dt = min(self.dt_max, max(self.dt_min, self.dt * factor))
        return self.dt

    def reject(self) -> float:
        """Halve the step after a failure; raises ValueError below dt_min (caller names cause)."""
        self.dt *= 0.5
        if self.dt < self.dt_min:
            raise ValueError(f"time step {self.dt:.3e} fell below dt_min = {self.dt_min:.3e}")
        return self.dt
