"""The wall's material point under the contact line.

The ridge H(s) is indexed by the wall's reference coordinate s while the contact line z_cl is a
current position, and the wall also moves along itself by d_z(s). In the linear model the
traction centre is a material point, so the ridge observables that compare with it are taken at
s_cl, the solution of s_cl + d_z(s_cl) = z_cl.
"""

from __future__ import annotations

import math

import numpy as np


def material_point(z_cl: float, s: np.ndarray, d_t: np.ndarray, iterations: int = 20) -> float:
    """s_cl with s_cl + d_z(s_cl) = z_cl by fixed-point iteration (d_z piecewise linear in s).

    The iteration contracts by |d_z′| ≪ 1 (the wall stretches little), so a fixed count is
    enough and keeps the result identical on every rank.
    """
    s_cl = z_cl
    for _ in range(iterations):
        s_cl = z_cl - float(np.interp(s_cl, s, d_t))
    return s_cl


def wall_profile(system) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sorted reference wall coordinate s, ridge height H(s), tangential displacement d_z(s)."""
    return system.wall_profile()


def material_frame(system) -> dict[str, float]:
    """Ridge observables of a coupled system at the material point under its contact line:
    d_z there, the ridge-tip rotation −H′(s_cl) (slope of the edge quadratics) and the lag
    s_top − s_cl; NaN when the contact line is off the wall."""
    from soft_wetting.solid.observables import ridge_maximum, slope_at

    z_cl = system.observer.row().get("z_cl", math.nan)
    s, H, d_t = wall_profile(system)
    if not (math.isfinite(z_cl) and s[0] < z_cl < s[-1]):
        return {"wall_dz_at_cl_over_ell": math.nan, "phi_ridge_tip_material_deg": math.nan,
                "ridge_lag_material_over_ell": math.nan}
    s_cl = material_point(z_cl, s, d_t)
    s_top, _ = ridge_maximum(s, H)
    return {"wall_dz_at_cl_over_ell": z_cl - s_cl,
            "phi_ridge_tip_material_deg": math.degrees(-slope_at(s, H, s_cl)),
            "ridge_lag_material_over_ell": s_top - s_cl}
