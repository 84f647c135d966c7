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
    """s_cl with s_cl + d_z(s_cl) = z_cl by fixed-point iteration, d_z on the wall's P2 edges.

    The edge quadratics are the solid's own interpolation (as in the system's observables): a
    chord between nodes differs from it by ~1e-4ℓ where d_z wiggles node to node. The iteration
    contracts by |d_z′| ≪ 1 (the wall stretches little), so a fixed count is enough and keeps
    the result identical on every rank.
    """
    from soft_wetting.solid.observables import value_at

    s_cl = z_cl
    for _ in range(iterations):
        s_cl = z_cl - value_at(s, d_t, s_cl)
    return s_cl


def wall_profile(system) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sorted reference wall coordinate s, ridge height H(s), tangential displacement d_z(s)."""
    return system.wall_profile()


def contact_line_in_mesh(system) -> float:
    """The contact line's position in the mesh (the coordinate s of the wall lives in).

    The observer reports z_cl in the lab; a translating frame's mesh has moved by X_f since,
    so the wall under the contact line is at z_cl − X_f (X_f = 0 in the lab frame).
    """
    return system.observer.row().get("z_cl", math.nan) - system.frame_position


def material_frame(system) -> dict[str, float]:
    """Ridge observables of a coupled system at the material point under its contact line:
    d_z there, the ridge-tip rotation −H′(s_cl) (slope of the edge quadratics) and the lag
    s_top − s_cl; NaN when the contact line is off the wall."""
    from soft_wetting.solid.observables import ridge_maximum, slope_at

    z_cl = contact_line_in_mesh(system)
    s, H, d_t = wall_profile(system)
    if not (math.isfinite(z_cl) and s[0] < z_cl < s[-1]):
        return {"wall_dz_at_cl_over_ell": math.nan, "phi_ridge_tip_material_deg": math.nan,
                "ridge_lag_material_over_ell": math.nan}
    s_cl = material_point(z_cl, s, d_t)
    s_top, _ = ridge_maximum(s, H)
    return {"wall_dz_at_cl_over_ell": z_cl - s_cl,
            "phi_ridge_tip_material_deg": math.degrees(-slope_at(s, H, s_cl)),
            "ridge_lag_material_over_ell": s_top - s_cl}
