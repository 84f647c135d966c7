"""Cox-Voinov estimate of the liquid's own (viscous) interface rotation (MODEL.md §6).

Cox (1986): g(θ, λ) − g(θ_m, λ) = Ca ln(L/λ_micro), g(θ, λ) = ∫₀^θ dβ / f(β, λ), with λ the
viscosity ratio ambient/liquid and θ measured through the liquid. For λ = 0 and small angles this
is θ³ − θ_m³ = 9 Ca ln(L/λ_micro). Near θ = 90° with λ = 1 the slope is
f(π/2, 1) = 2π/(π²/4 − 1) ≈ 4.28, hence φ_CV ≈ 4.28 Ca ln(L/λ_micro).
These are standard literature results recalled from memory (MODEL tags them [M]).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, optimize

COX_EQUAL_VISCOSITY_SLOPE = 2.0 * math.pi / (math.pi**2 / 4.0 - 1.0)


def _theta_minus_sc(t: float) -> float:
    """θ − sinθ cosθ without cancellation at small θ."""
    if t < 1e-2:
        return 2.0 * t**3 / 3.0 - 2.0 * t**5 / 15.0 + 4.0 * t**7 / 315.0
    return t - math.sin(t) * math.cos(t)


def _theta2_minus_s2(t: float) -> float:
    """θ² − sin²θ without cancellation at small θ."""
    if t < 1e-2:
        return t**4 / 3.0 - 2.0 * t**6 / 45.0 + t**8 / 315.0
    return t * t - math.sin(t) ** 2


def _cox_parts(theta: float, lam: float) -> tuple[float, float]:
    s = math.sin(theta)
    pt = math.pi - theta
    pi_part = _theta2_minus_s2(pt)  # (π−θ)² − sin²θ, as sin θ = sin(π−θ)
    num = 2.0 * s * (lam**2 * _theta2_minus_s2(theta) + 2.0 * lam * (theta * pt + s * s) + pi_part)
    # (π − θ) + sinθ cosθ = u − sin u cos u with u = π − θ
    den = lam * _theta2_minus_s2(theta) * _theta_minus_sc(pt) + pi_part * _theta_minus_sc(theta)
    return num, den


def cox_function(theta: float, viscosity_ratio: float = 1.0) -> float:
    """Cox's f(θ, λ) (λ = η_ambient/η_liquid, θ through the liquid, 0 < θ < π)."""
    num, den = _cox_parts(theta, viscosity_ratio)
    return num / den


def _g(theta: float, viscosity_ratio: float) -> float:
    def inverse_f(b: float) -> float:
        if b <= 0.0:
            return 0.0
        num, den = _cox_parts(b, viscosity_ratio)
        return den / num

    # split at π/2: near π the integrand of λ = 0 grows like 1/(π − θ), near 0 it is ~θ²/3
    pieces = [(0.0, min(theta, 0.5 * math.pi))]
    if theta > 0.5 * math.pi:
        pieces.append((0.5 * math.pi, theta))
    return sum(integrate.quad(inverse_f, a, b, epsabs=1e-14, epsrel=1e-11, limit=200)[0]
               for a, b in pieces)


def cox_voinov_angle(theta_micro: float, capillary_number: float, log_ratio: float,
                     viscosity_ratio: float = 1.0) -> float:
    """Apparent angle θ [rad] from g(θ) = g(θ_m) + Ca ln(L/λ) (advancing for Ca > 0)."""
    target = _g(theta_micro, viscosity_ratio) + capillary_number * log_ratio
    lo, hi = 1e-6, math.pi - 1e-6
    if not _g(lo, viscosity_ratio) < target < _g(hi, viscosity_ratio):
        raise ValueError("Ca ln(L/λ) is outside the range where Cox's relation has a solution "
                         "for 1e-6 < θ < π − 1e-6")
    return optimize.brentq(lambda t: _g(t, viscosity_ratio) - target, lo, hi, xtol=1e-13)


def cox_voinov_rotation(capillary_number: np.ndarray | float, log_ratio: float
                        ) -> np.ndarray | float:
    """Small-rotation estimate φ_CV ≈ f(π/2, 1) Ca ln(L/λ) ≈ 4.28 Ca ln(L/λ) [rad] for equal
    viscosities and θ_eq = 90° (the paper's minimal model)."""
    phi = COX_EQUAL_VISCOSITY_SLOPE * np.asarray(capillary_number, dtype=float) * log_ratio
    return float(phi) if np.ndim(phi) == 0 else phi
