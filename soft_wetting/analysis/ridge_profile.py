"""The ridge H(ξ) around the contact line's material point against the plane-strain model.

The model's profile (MODEL §5.4) at the run's own V̄, α_s and ε/ℓ, so that a difference is the
coupled discretisation's, not a geometry mismatch.
"""

from __future__ import annotations

import numpy as np


def model_profile(xi: np.ndarray, groups) -> np.ndarray:
    """H(ξ)/ℓ of the plane-strain model at the scene's derived groups (V̄, α_s, ε/ℓ)."""
    from soft_wetting.analytic import ridge

    return np.asarray(ridge.profile(xi, groups.speed_ratio, groups.alpha_s, groups.eps_over_ell,
                                    1.0))


def profile_error(H: np.ndarray, H_model: np.ndarray) -> float:
    """rms(H − H_model) / max H_model: one number for the whole profile, relative to its size."""
    return float(np.sqrt(np.mean((H - H_model) ** 2)) / H_model.max())


def ridge_against_model(system, s_cl: float, groups, half_width: float = 1.5):
    """(ξ, H, H_model) of a coupled system's wall over |s − s_cl| < half_width (ℓ)."""
    from soft_wetting.analysis.material_frame import wall_profile

    s, H, _ = wall_profile(system)
    window = np.abs(s - s_cl) < half_width
    xi = s[window] - s_cl
    return xi, H[window], model_profile(xi, groups)
