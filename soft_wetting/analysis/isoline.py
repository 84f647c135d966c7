"""φ_iso through the contact point over several windows of distance from the wall.

One window gives MODEL §8's φ_iso; the sequence shows how the isoline bends between the
diffuse-interface scale near the wall and the outer meniscus, which tells whether a gap to φ_w
is a local (inner-region) effect.
"""

from __future__ import annotations

import math

import numpy as np

BANDS_OVER_EPS = ((0.5, 1.5), (1.5, 3.0), (4.0, 8.0), (8.0, 16.0), (16.0, 32.0))


def isoline_angles(points: np.ndarray, contact: tuple[float, float], eps: float,
                   bands=BANDS_OVER_EPS, wall_axis: int = 0) -> dict[str, float]:
    """φ_iso (degrees) fitted through ``contact`` over each band [lo, hi]·ε from the wall."""
    from soft_wetting.fluid.observables import isoline_angle

    return {f"phi_iso_{lo:g}_{hi:g}eps_deg": math.degrees(
        isoline_angle(points, contact, (lo * eps, hi * eps), wall_axis))
        for lo, hi in bands}


def isoline_profile(system) -> dict[str, float]:
    """`isoline_angles` of a coupled system's c = 0 isoline at its first contact point."""
    from soft_wetting.fluid import observables as obs

    fluid = system.fluid
    contact = obs.contact_points(fluid)[0]
    return isoline_angles(obs.isoline_points(fluid), contact, system.eps)
