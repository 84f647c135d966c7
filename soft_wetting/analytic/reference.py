"""The analytical model as a run's reference: what solid-only and coupled summaries compare with.

One place decides when the plane-strain model (MODEL §5.3–5.4) applies: its layer kernel is
written in q/α_s, so a wall without surface tension (α_s = 0, valid physics) has no reference, and
a run reports that instead of failing after its time loop.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from soft_wetting.analytic import ridge


def not_applicable(alpha_s: float) -> str | None:
    """Why the plane-strain reference does not apply, or None if it does."""
    if not alpha_s > 0.0:
        return f"not applicable: α_s = {alpha_s:g} (solid.surface_tension = 0)"
    return None


def coupled_rotations(speed_ratio: float, alpha_s: float, eps_over_ell: float,
                      gamma_ratio: float) -> dict[str, Any]:
    """The model's ridge-tip rotation −H′(0), interface rotation φ_w (degrees) and static height.

    At α_s = 0 the dict holds only ``analytic_reference`` saying why there is none.
    """
    why = not_applicable(alpha_s)
    if why:
        return {"analytic_reference": why}
    args = (speed_ratio, alpha_s, eps_over_ell, gamma_ratio)
    return {"analytic_phi_tip_deg": math.degrees(float(ridge.rotation(*args))),
            "analytic_phi_w_deg": math.degrees(float(ridge.interface_rotation(*args))),
            "analytic_static_height_over_ell": float(
                ridge.profile([0.0], 0.0, alpha_s, eps_over_ell, gamma_ratio)[0])}


def moving_ridge(speed: float, alpha_s: float, eps_over_ell: float, gamma_ratio: float,
                 xi: np.ndarray) -> dict[str, Any] | None:
    """The ridge under the phase-field traction moving at ``speed``: φ, H(0), H(ξ) (None at
    α_s = 0)."""
    if not_applicable(alpha_s):
        return None
    V = abs(speed)
    return {"phi_rad": float(ridge.rotation(V, alpha_s, eps_over_ell, gamma_ratio)),
            "height_at_centre_over_ell": float(ridge.profile([0.0], V, alpha_s, eps_over_ell,
                                                             gamma_ratio)[0]),
            "profile": ridge.profile(xi, V, alpha_s, eps_over_ell, gamma_ratio)}
