"""The fluid's load on the wall: its moments against the ideal T, and the ridge slope it weights.

MODEL §5.4 defines the interface rotation φ_w = −∫T H′ / ∫T. A coupled run has no T, but it has
the capillary nodal forces F_i that the fluid hands the solid; the same weighting with F_i in
place of T gives the φ_w of the simulation's own load and ridge, which separates a gap between
φ_iso and the model's φ_w into "the ridge differs" and "the load differs".
"""

from __future__ import annotations

import math

import numpy as np


def force_weighted_slope(f_n: np.ndarray, slopes: np.ndarray, stretch=1.0) -> float:
    """φ_w = −Σ F_i H′(s_i) / Σ F_i (radians, small-slope): the ridge slope seen by the load.

    ``stretch`` = 1 + d_z′(s_i) turns the reference-frame slope into the current frame's.
    """
    return -float(np.sum(f_n * slopes / stretch) / np.sum(f_n))


def ideal_rms_width(eps: float, window_over_eps: float, samples: int = 4001) -> float:
    """The rms width of the phase-field traction T of MODEL §5.1 over |ξ| ≤ window·ε.

    Cut at the same window as the measured load, so that the two widths compare like for like.
    """
    from soft_wetting.analytic import ridge

    x = np.linspace(-window_over_eps * eps, window_over_eps * eps, samples)
    T = np.asarray(ridge.traction(x, eps), dtype=float)
    return math.sqrt(float(np.trapezoid(T * x**2, x) / np.trapezoid(T, x)))


def load_moments(xi: np.ndarray, f_n: np.ndarray, eps: float, window_over_eps: float
                 ) -> dict[str, float]:
    """Where the normal load sits and how wide it is, against the ideal T of §5.1.

    Nodal forces F_i = ∫T φ_i of P2 functions reproduce the first two moments of T exactly
    (Σφ_i s_i^k = s^k for k ≤ 2 on straight edges), so Σ F_i ξ_i / Σ F_i is the load's centroid
    relative to ξ = 0 (the contact line's material point) and the second moment its rms width.
    """
    total = float(np.sum(f_n))
    centre = float(np.sum(f_n * xi)) / total
    width = math.sqrt(float(np.sum(f_n * (xi - centre) ** 2)) / total)
    return {"load_centroid_minus_s_cl_over_ell": centre, "load_rms_width_over_eps": width / eps,
            "load_rms_width_ideal_over_eps": ideal_rms_width(eps, window_over_eps) / eps}


def wall_load_rotations(xi: np.ndarray, f_n: np.ndarray, f_z: np.ndarray, slopes: np.ndarray,
                        stretch: np.ndarray, eps: float, window_over_eps: float
                        ) -> dict[str, float]:
    """φ_w of the nodal load in the reference frame (H′) and in the current frame (H′ / stretch,
    stretch = 1 + d_z′: the wall the fluid sees), the force angle atan(ΣF_z / ΣF_n), the total
    normal force and the load moments; the nodes at ξ = s − s_cl are those to be counted."""
    return {"phi_w_sim_deg": math.degrees(force_weighted_slope(f_n, slopes)),
            "phi_w_sim_current_frame_deg": math.degrees(
                force_weighted_slope(f_n, slopes, stretch)),
            "phi_force_nodal_deg": math.degrees(math.atan2(float(np.sum(f_z)),
                                                           float(np.sum(f_n)))),
            "capillary_force_normal_sum": float(np.sum(f_n)),
            **load_moments(xi, f_n, eps, window_over_eps)}


def wall_load(system, window_over_eps: float = 6.0) -> dict[str, float]:
    """`wall_load_rotations` of a coupled system over |s − s_cl| ≤ window·ε.

    The forces are the capillary part of the fluid's wall reaction at the restored (accepted)
    state, handed to the solid's nodes by the conforming transfer; H′ is the solid's slope at
    those nodes (the mean of both edge quadratics at a vertex).
    """
    from soft_wetting.analysis.material_frame import material_frame, wall_profile
    from soft_wetting.solid.observables import slope_at

    fluid, solid, comm = system.fluid, system.solid, system.comm
    nodal = -fluid.wall_reaction(capillary_only=True)  # force of the fluid on the wall
    to_solid = system.parts.force_transfer.forces_to_solid(np.reshape(nodal, (-1, 2)))
    coords = solid.interface_coordinates()[::2, 1]  # one row per component: take the nodes
    s_all = np.concatenate(comm.allgather(coords))
    f_all = np.concatenate(comm.allgather(np.reshape(to_solid, (-1, 2))))
    s, H, d_t = wall_profile(system)
    s_cl = system.observer.row()["z_cl"] - material_frame(system)["wall_dz_at_cl_over_ell"]
    near = np.abs(s_all - s_cl) <= window_over_eps * system.eps
    nodes = s_all[near]
    slopes = np.array([slope_at(s, H, x) for x in nodes])
    stretch = 1.0 + np.array([slope_at(s, d_t, x) for x in nodes])
    # toward the fluid is −r in the tube: the normal load is −F_r
    return wall_load_rotations(nodes - s_cl, -f_all[near, 0], f_all[near, 1], slopes, stretch,
                               system.eps, window_over_eps)
