"""Richardson extrapolation of a ladder of runs: the observed order and the converged value.

A run's answer q(h) at a control h (a cell size, a step, ε) behaves as q∞ + C·h^p once h is
small enough. Three levels h₁ > h₂ > h₃ give p from

    (q₁ − q₂)/(q₂ − q₃) = (h₁^p − h₂^p)/(h₂^p − h₃^p)

(any ratios h₁/h₂, h₂/h₃; for a constant ratio r it is p = ln((q₁ − q₂)/(q₂ − q₃))/ln r) and then
q∞ = q₃ + (q₃ − q₂)/((h₂/h₃)^p − 1). This is the estimate the issue asks for ("refine h until the
rotations converge: Richardson estimate and observed order"); it is meaningful only when the
three differences have one sign and shrink (a converging sequence). Otherwise the ladder is not
in its asymptotic range and `extrapolate` says so instead of returning a number: an oscillating
or growing ladder has no limit to quote.

The error bar is the distance of the finest level from the limit, |q∞ − q₃|, the usual
estimate of the finest level's own error; the limit is uncertain by about as much as that
distance times the uncertainty of p, so quote it as q∞ ± |q∞ − q₃| (a factor-2 band on the
finest level's error, as the project's tolerances are argued).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

# observed orders outside this range are not a converging ladder: below, the differences hardly
# shrink (no limit within reach); above, the finest level has already converged to round-off
ORDER_RANGE = (0.05, 12.0)


@dataclass(frozen=True, slots=True)
class Extrapolation:
    """The limit of one measure over a ladder, or why there is none (`reason`)."""

    order: float = math.nan
    limit: float = math.nan
    finest: float = math.nan
    reason: str = ""

    @property
    def converging(self) -> bool:
        return not self.reason

    @property
    def error_bar(self) -> float:
        """|q∞ − q_finest|: the finest level's estimated error (NaN without a limit)."""
        return abs(self.limit - self.finest) if self.converging else math.nan


def _ratio_of_differences(p: float, h1: float, h2: float, h3: float) -> float:
    return (h1**p - h2**p) / (h2**p - h3**p)


def extrapolate(h: list[float] | tuple[float, ...], q: list[float] | tuple[float, ...]
                ) -> Extrapolation:
    """The observed order and the limit from the three finest levels of (h, q).

    `h` and `q` are the ladder's controls and answers in any order; levels whose q is not finite
    are left out. Fewer than three levels, equal controls, a ladder already flat to 1e-12, or
    differences that change sign or do not shrink give an `Extrapolation` with a `reason`."""
    pairs = sorted(((float(a), float(b)) for a, b in zip(h, q, strict=True)
                    if math.isfinite(a) and math.isfinite(b) and a > 0), reverse=True)
    if len(pairs) < 3:
        return Extrapolation(reason=f"{len(pairs)} levels with a value (3 needed)")
    (h1, q1), (h2, q2), (h3, q3) = pairs[-3:]
    if not h1 > h2 > h3:
        return Extrapolation(finest=q3, reason="two levels have the same control")
    d12, d23 = q1 - q2, q2 - q3
    scale = max(abs(q1), abs(q2), abs(q3), 1e-300)
    if abs(d23) <= 1e-12 * scale:
        return Extrapolation(order=math.inf, limit=q3, finest=q3)  # converged already
    if d12 * d23 <= 0.0:
        return Extrapolation(finest=q3, reason="the differences change sign (not monotone)")
    target = d12 / d23
    lo, hi = ORDER_RANGE
    f_lo = _ratio_of_differences(lo, h1, h2, h3) - target
    f_hi = _ratio_of_differences(hi, h1, h2, h3) - target
    if f_lo * f_hi > 0.0:
        return Extrapolation(finest=q3, reason=(
            f"no order in [{lo:g}, {hi:g}]: the differences shrink by {target:.3g} per level"))
    p = brentq(lambda s: _ratio_of_differences(s, h1, h2, h3) - target, lo, hi, xtol=1e-10)
    limit = q3 + (q3 - q2) / ((h2 / h3) ** p - 1.0)
    return Extrapolation(order=p, limit=limit, finest=q3)
