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


def cox_function(theta: float, viscosity_ratio: float = 1.0) -> float:
    """Cox's f(θ, λ) (λ = η_ambient/η_liquid)."""
    lam = viscosity_ratio
    s, c = math.sin(theta), math.cos(theta)
    pt = math.pi - theta
    num = 2.0 * s * (lam**2 * (theta**2 - s * s) + 2.0 * lam * (theta * pt + s * s)
                     + (pt**2 - s * s))
    den = (lam * (theta**2 - s * s) * (pt + s * c) + (pt**2 - s * s) * (theta - s * c))
    return num / den


def _g(theta: float, viscosity_ratio: float) -> float:
    return integrate.quad(lambda b: 1.0 / cox_function(b, viscosity_ratio), 0.0, theta,
                          epsabs=1e-14, epsrel=1e-12, limit=200)[0]


def cox_voinov_angle(theta_micro: float, capillary_number: float, log_ratio: float,
                     viscosity_ratio: float = 1.0) -> float:
    """Apparent angle θ [rad] from g(θ) = g(θ_m) + Ca ln(L/λ) (advancing for Ca > 0)."""
    target = _g(theta_micro, viscosity_ratio) + capillary_number * log_ratio
    g_pi = _g(math.pi - 1e-9, viscosity_ratio)
    if not 0.0 < target < g_pi:
        raise ValueError("Ca ln(L/λ) is outside the range where Cox's relation has a solution")
    return optimize.brentq(lambda t: _g(t, viscosity_ratio) - target, 1e-9, math.pi - 1e-9,
                           xtol=1e-13)


def cox_voinov_rotation(capillary_number: np.ndarray | float, log_ratio: float
                        ) -> np.ndarray | float:
    """Small-rotation estimate φ_CV ≈ f(π/2, 1) Ca ln(L/λ) ≈ 4.28 Ca ln(L/λ) [rad] for equal
    viscosities and θ_eq = 90° (the paper's minimal model)."""
    phi = COX_EQUAL_VISCOSITY_SLOPE * np.asarray(capillary_number, dtype=float) * log_ratio
    return float(phi) if np.ndim(phi) == 0 else phi
