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


def last_profile(path) -> tuple[float, np.ndarray, np.ndarray] | None:
    """(t, ξ = z − z_cl, H) of the last snapshot in a run's ``ridge_profiles.csv``, sorted by ξ
    (rows with a missing value dropped); None when the file is absent or holds no snapshot."""
    from pathlib import Path

    from soft_wetting.io.rundir import read_metrics

    if not Path(path).is_file():
        return None
    rows = read_metrics(Path(path))
    t = np.array([r.get("t_over_tau", np.nan) for r in rows])
    if not np.isfinite(t).any():
        return None
    last = t == np.nanmax(t)
    xi = np.array([r.get("z_minus_z_cl_over_ell", np.nan) for r in rows])[last]
    H = np.array([r.get("H_over_ell", np.nan) for r in rows])[last]
    ok = np.isfinite(xi) & np.isfinite(H)
    order = np.argsort(xi[ok])
    return float(np.nanmax(t)), xi[ok][order], H[ok][order]


def profile_difference(xi_ref: np.ndarray, H_ref: np.ndarray, xi: np.ndarray, H: np.ndarray,
                       half_width: float, samples: int = 2001) -> tuple[float, float]:
    """(rms, max) of H − H_ref over |ξ| ≤ half_width, both relative to max H_ref there.

    The two profiles live on different wall meshes (the lab frame's and the translating frame's),
    so both are interpolated linearly to one uniform grid; the grid is much finer than either
    mesh, so the number is the profiles' difference, not the sampling's.
    """
    grid = np.linspace(-half_width, half_width, samples)
    a, b = np.interp(grid, xi_ref, H_ref), np.interp(grid, xi, H)
    scale = float(a.max())
    return float(np.sqrt(np.mean((b - a) ** 2)) / scale), float(np.abs(b - a).max() / scale)
