"""The time schemes of the modules' rates: backward Euler and variable-step BDF2.

Every time derivative of the project (the solid's ∂_t d, the phase field's ∂_t c, the ALE mesh
velocity) is written as ẏ^{n+1} ≈ c₀ y^{n+1} + c₁ y^n + c₂ y^{n−1}. One function gives the
coefficients, so that the modules that are coupled through a rate (the wall velocity the fluid
sees is the solid's ḋ) integrate in time the same way.
"""

from __future__ import annotations

SCHEMES = ("backward_euler", "bdf2")


def check_scheme(scheme: str, key: str = "time.scheme") -> str:
    if scheme not in SCHEMES:
        raise ValueError(f"{key}={scheme!r}; allowed: {', '.join(SCHEMES)}")
    return scheme


def rate_coefficients(scheme: str, dt: float, dt_prev: float | None
                      ) -> tuple[float, float, float]:
    """(c₀, c₁, c₂) for a step Δt after a step Δt_prev (None: the first step, which is BE).

    BDF2 with ω = Δt/Δt_prev: c₀ = (1 + 2ω)/((1 + ω)Δt), c₁ = −(1 + ω)/Δt, c₂ = ω²/((1 + ω)Δt);
    the three sum to zero (a constant has no rate) and are exact for a quadratic in t.
    """
    if scheme == "bdf2" and dt_prev is not None:
        w = dt / dt_prev
        return (1 + 2 * w) / ((1 + w) * dt), -(1 + w) / dt, w * w / ((1 + w) * dt)
    return 1.0 / dt, -1.0 / dt, 0.0
