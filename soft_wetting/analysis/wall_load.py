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


def p2_traction(s: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The P2 traction t on a straight wall whose consistent nodal forces ∫t φ_i are ``f``.

    ``s`` are the sorted nodes of whole P2 edges (vertices at even indices, midpoints between):
    t solves M t = f with the edges' mass matrix, so t is the L2 projection of whatever load
    produced f, and it hands the solid exactly the forces the coupled run did.
    """
    s, f = np.asarray(s, dtype=float), np.asarray(f, dtype=float)
    if s.size < 3 or s.size % 2 == 0:
        raise ValueError(f"need the nodes of whole P2 edges (an odd count ≥ 3), got {s.size}")
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    local = np.array([[4.0, 2.0, -1.0], [2.0, 16.0, 2.0], [-1.0, 2.0, 4.0]]) / 30.0
    first = np.arange(0, s.size - 2, 2)  # each edge's first node
    nodes = first[:, None] + np.arange(3)[None, :]
    rows = np.repeat(nodes, 3, axis=1).ravel()
    cols = np.tile(nodes, (1, 3)).ravel()
    values = ((s[first + 2] - s[first])[:, None, None] * local[None]).ravel()
    mass = coo_matrix((values, (rows, cols)), shape=(s.size, s.size)).tocsr()  # sums duplicates
    return np.asarray(spsolve(mass, f))


def p2_transform(s: np.ndarray, t: np.ndarray, Q: np.ndarray, points: int = 48) -> np.ndarray:
    """∫ t(s) e^{−iQs} ds of the P2 function with nodal values t on the nodes s (as in
    `p2_traction`), Gauss–Legendre on each edge (``points`` per edge: enough while Q·edge ≲
    points)."""
    x, w = np.polynomial.legendre.leggauss(points)
    # the edge's quadratic through its 3 nodes, at the Gauss points (reference coordinate x)
    shapes = np.stack([0.5 * x * (x - 1.0), 1.0 - x * x, 0.5 * x * (x + 1.0)])
    left, right = s[0:-2:2], s[2::2]
    half = 0.5 * (right - left)
    where = (0.5 * (left + right))[:, None] + half[:, None] * x[None, :]
    values = np.stack([t[0:-2:2], t[1:-1:2], t[2::2]], axis=1) @ shapes
    weights = (half[:, None] * w[None, :]).ravel()
    phase = np.exp(-1j * np.outer(np.asarray(Q, dtype=float), where.ravel()))
    return phase @ (values.ravel() * weights)


def model_under_load(s: np.ndarray, f_n: np.ndarray, speed: float, alpha_s: float,
                     gamma_ratio: float, q_max: float) -> dict[str, float]:
    """The plane-strain model's −H′(0) and φ_w (degrees) under the load of a coupled run.

    ``s`` are the wall's nodes relative to the contact line's material point (whole P2 edges)
    and ``f_n`` the normal nodal forces on them. The load is the P2 traction behind the forces
    (`p2_traction`), normalised to the model's total γ, so the two numbers differ from the
    model's own only by the load's shape and position: set against the run's tip slope and
    `force_weighted_slope` they tell whether a gap lies in the load or in the response to it.
    """
    from soft_wetting.analytic import ridge

    t = p2_traction(s, f_n)
    total = float(p2_transform(s, t, np.zeros(1))[0].real)

    def load_hat(Q):
        return p2_transform(s, t, Q) / total

    tip, phi_w = ridge.rotations_under_load(speed, load_hat, q_max, alpha_s, gamma_ratio)
    return {"phi_tip_model_sim_load_deg": math.degrees(float(tip.value)),
            "phi_w_model_sim_load_deg": math.degrees(float(phi_w.value))}


def _wall_forces(system, capillary_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """Sorted reference coordinates of every wall node and the fluid's force on each (n, 2),
    handed to the solid's nodes by the conforming transfer; on every rank."""
    fluid, solid, comm = system.fluid, system.solid, system.comm
    nodal = -fluid.wall_reaction(capillary_only=capillary_only)  # force of the fluid on the wall
    to_solid = system.parts.force_transfer.forces_to_solid(np.reshape(nodal, (-1, 2)))
    coords = solid.interface_coordinates()[::2, 1]  # one row per component: take the nodes
    s_all = np.concatenate(comm.allgather(coords))
    f_all = np.concatenate(comm.allgather(np.reshape(to_solid, (-1, 2))))
    order = np.argsort(s_all)
    return s_all[order], f_all[order]


def _material_contact_point(system) -> float:
    from soft_wetting.analysis.material_frame import contact_line_in_mesh, material_frame

    return contact_line_in_mesh(system) - material_frame(system)["wall_dz_at_cl_over_ell"]


def _wall_nodes(system, window_over_eps: float):
    """Every wall node within the window: (ξ = s − s_cl, F_n, F_z, H′, 1 + d_z′), the window
    widened to whole P2 edges, on every rank."""
    from soft_wetting.analysis.material_frame import wall_profile
    from soft_wetting.solid.observables import slope_at

    s_all, f_all = _wall_forces(system, capillary_only=True)
    s, H, d_t = wall_profile(system)
    s_cl = _material_contact_point(system)
    inside = np.flatnonzero(np.abs(s_all - s_cl) <= window_over_eps * system.eps)
    first = inside[0] - inside[0] % 2  # the wall's first node is a vertex: vertices are even
    last = min(inside[-1] + inside[-1] % 2, s_all.size - 1)
    near = slice(first, last + 1)
    nodes = s_all[near]
    slopes = np.array([slope_at(s, H, x) for x in nodes])
    stretch = 1.0 + np.array([slope_at(s, d_t, x) for x in nodes])
    # toward the fluid is −r in the tube: the normal load is −F_r
    return nodes - s_cl, -f_all[near, 0], f_all[near, 1], slopes, stretch


def wall_pressure_step(system, distance_over_ell: float = 2.0) -> float:
    """Δp/G0: how much harder the fluid presses the wall at ξ = −d than at +d, beyond the
    capillary load (the non-capillary normal traction, mostly the pressure, as the P2 traction
    behind its nodal forces on the whole wall).

    Positive when the side the model's liquid is on (ξ < 0 for a contact line moving toward
    +ξ, `_direction`) is pressed down more. This is the step the solid carries besides the
    capillary pull; ±2ℓ is outside the step's own ±0.5ℓ and inside the column's slow pressure
    gradients.
    """
    from soft_wetting.config.scales import derived_groups

    s, full = _wall_forces(system, capillary_only=False)
    _, capillary = _wall_forces(system, capillary_only=True)
    # toward the fluid: −F_r, as above; the tube's forces carry the weight r = R of the wall
    weight = derived_groups(system.scene).radius_over_ell \
        if system.scene.geometry.kind == "axisymmetric" else 1.0
    pull = p2_traction(s, -(full[:, 0] - capillary[:, 0]) / weight)
    s_cl = _material_contact_point(system)
    behind, ahead = (float(np.interp(s_cl + x, s, pull))
                     for x in (-distance_over_ell, distance_over_ell))
    return _direction(system) * (ahead - behind)


def _direction(system) -> float:
    """+1 when the contact line is driven toward +s (the model's +ξ), −1 toward −s: the sign of
    the imposed V̄ (+1 at rest), not of v_cl, which a resting meniscus's noise can flip."""
    from soft_wetting.config.scales import derived_groups

    return -1.0 if derived_groups(system.scene).speed_ratio < 0.0 else 1.0


def wall_load(system, window_over_eps: float = 6.0, *, nodes=None) -> dict[str, float]:
    """`wall_load_rotations` of a coupled system over |s − s_cl| ≤ window·ε.

    The forces are the capillary part of the fluid's wall reaction at the restored (accepted)
    state, handed to the solid's nodes by the conforming transfer; H′ is the solid's slope at
    those nodes (the mean of both edge quadratics at a vertex). ``nodes``: the window's
    `_wall_nodes`, when the caller has gathered them already.
    """
    nodes = _wall_nodes(system, window_over_eps) if nodes is None else nodes
    inside = np.abs(nodes[0]) <= window_over_eps * system.eps  # the window, not whole edges
    xi, f_n, f_z, slopes, stretch = (a[inside] for a in nodes)
    return wall_load_rotations(xi, f_n, f_z, slopes, stretch, system.eps, window_over_eps)


def model_under_wall_load(system, window_over_eps: float = 6.0, *, nodes=None
                          ) -> dict[str, float]:
    """`model_under_load` for a coupled system's load at its contact line's speed v_cl (V̄ before
    the contact line has a speed), with the model under the ideal T at that speed beside it
    (degrees). ``nodes`` as in `wall_load`."""
    from soft_wetting.analytic import ridge
    from soft_wetting.config.scales import derived_groups

    g = derived_groups(system.scene)
    v_cl = system.observer.row().get("v_cl", math.nan)
    speed = abs(v_cl if math.isfinite(v_cl) else g.speed_ratio)  # too short a history: V̄
    xi, f_n, _, _, _ = _wall_nodes(system, window_over_eps) if nodes is None else nodes
    if _direction(system) < 0.0:  # the model's contact line moves toward +ξ
        xi, f_n = -xi[::-1], f_n[::-1]
    q_max = ridge.RidgeParameters(alpha_s=g.alpha_s, eps_over_ell=g.eps_over_ell).q_max()
    args = (speed, g.alpha_s, g.eps_over_ell, g.gamma_ratio)
    return {"model_speed": speed,
            "phi_tip_model_deg": math.degrees(float(ridge.rotation(*args))),
            "phi_w_model_deg": math.degrees(float(ridge.interface_rotation(*args))),
            **model_under_load(xi, f_n, speed, g.alpha_s, g.gamma_ratio, q_max)}


def meniscus_pressure(kind: str, radius_over_ell: float, gamma_ratio: float,
                      phi_rad: float) -> float:
    """Δp/G0 of the liquid behind a meniscus that meets the wall at 90° − φ: γ sin φ/R in a
    planar channel of half-width R, 2γ sin φ/R in a tube of radius R (lengths in ℓ, so γ/G0ℓ
    is γ/γ_s)."""
    per_curvature = 2.0 if kind == "axisymmetric" else 1.0
    return per_curvature * gamma_ratio * math.sin(phi_rad) / radius_over_ell


def load_decomposition(system, window_over_eps: float = 6.0) -> dict[str, float]:
    """The model's rotations built up from what the coupled run's wall carries, beside the run's.

    At the contact line's speed v_cl: the model under the ideal T; under the run's own
    capillary load (`model_under_wall_load`); plus the step of the pressure the run's wall
    carries across the contact line (`wall_pressure_step`, measured on the wall;
    `analytic.ridge.pressure_step_rotation`), which the model leaves out. Beside it the Laplace
    pressure the meniscus would have at φ_iso (`meniscus_pressure`). The run's own numbers: the
    same load weighted with its own slope (φ_w,sim), its φ_F, φ_iso and tip slope at s_cl.
    Degrees.
    """
    from soft_wetting.analysis.material_frame import material_frame
    from soft_wetting.analytic import ridge
    from soft_wetting.config.scales import derived_groups

    g = derived_groups(system.scene)
    obs = system.observables()
    nodes = _wall_nodes(system, window_over_eps)  # one gather for both uses below
    out = model_under_wall_load(system, window_over_eps, nodes=nodes)
    laplace = meniscus_pressure(system.scene.geometry.kind, g.radius_over_ell, g.gamma_ratio,
                                math.radians(obs["phi_iso_deg"]))
    pressure = wall_pressure_step(system)
    params = ridge.RidgeParameters(alpha_s=g.alpha_s, eps_over_ell=g.eps_over_ell,
                                   gamma_ratio=g.gamma_ratio)
    step = {which: math.degrees(ridge.pressure_step_rotation(out["model_speed"], pressure,
                                                             params, which))
            for which in ("tip", "interface")}
    load = wall_load(system, window_over_eps, nodes=nodes)
    out.update(wall_pressure_step_over_g0=pressure, laplace_pressure_over_g0=laplace,
               pressure_step_tip_deg=step["tip"], pressure_step_phi_w_deg=step["interface"],
               phi_tip_model_sim_load_and_step_deg=out["phi_tip_model_sim_load_deg"]
               + step["tip"],
               phi_w_model_sim_load_and_step_deg=out["phi_w_model_sim_load_deg"]
               + step["interface"],
               phi_w_sim_deg=load["phi_w_sim_deg"],
               load_rms_width_over_eps=load["load_rms_width_over_eps"],
               phi_force_deg=obs["phi_force_deg"], phi_iso_deg=obs["phi_iso_deg"],
               phi_ridge_tip_material_deg=material_frame(system)["phi_ridge_tip_material_deg"])
    return out


def axis_curvature(points: np.ndarray, radius: float, reach: float = 0.4) -> float:
    """The c = 0 isoline's principal curvature where it crosses the axis (1/ℓ), from the parabola
    x1 = z0 + a x0² fitted over x0 ≤ reach·R: −2a, positive when the apex leads (the meniscus
    bulges toward +x1, into the ambient phase when the liquid is below it)."""
    near = points[:, 0] <= reach * radius
    basis = np.column_stack([np.ones(int(near.sum())), points[near, 0] ** 2])
    (_, a), *_ = np.linalg.lstsq(basis, points[near, 1], rcond=None)
    return -2.0 * float(a)


def meniscus_balance(system, distance_over_ell: float = 2.0) -> dict[str, float]:
    """The meniscus's normal balance on the axis, away from the wall: its Laplace pressure γκ
    (κ: the sum of the principal curvatures, 2× the isoline's in the tube), the chemical
    potential's jump 2μ there, and the pressure's jump between ±d along the axis (liquid side,
    c > 0, minus the other), beside the wall's step (`wall_pressure_step`). All over G0.

    With the potential form of the capillary force (−∇p + μ∇c = 0 where viscosity is weak) the
    pressure jumps by μ[c] = 2μ wherever μ is uniform across the interface; an equilibrium
    profile has 2μ = γκ (Gibbs–Thomson), so the three agree at rest, and in motion while the
    meniscus stays in its refined band; Fig. 4's record, whose meniscus bulged out of a flat
    band, had 2μ up to 3.5× γκ (docs/coupled.md, "The meniscus's pressure"). Beside
    them `potential_over_korteweg`, the potential force on the central meniscus over the
    Korteweg stress's of the same fields (`_capillary_force_ratio`): 1 wherever the discrete μ
    is the chemical potential of the discrete c's shape.
    """
    from soft_wetting.config.scales import derived_groups
    from soft_wetting.fluid import observables as obs

    g = derived_groups(system.scene)
    fluid = system.fluid
    profiles = {name: obs.boundary_values(fluid, fluid.boundaries.axis, name)
                for name in ("c", "mu", "p")}
    points = obs.isoline_points(fluid)
    wall = wall_pressure_step(system, distance_over_ell)
    c_axis = profiles["c"]
    crossings = obs.zero_crossings(c_axis)
    if not crossings or points.shape[0] < 3:
        return {"potential_over_korteweg": math.nan, "axis_curvature": math.nan,
                "laplace_axis_over_g0": math.nan, "two_mu_axis_over_g0": math.nan,
                "pressure_jump_axis_over_g0": math.nan, "wall_pressure_step_over_g0": wall}
    z_apex = crossings[0][1]
    along = c_axis[:, 1]

    def at(name: str, z: float) -> float:
        return float(np.interp(z, along, profiles[name][:, 2]))

    below, above = z_apex - distance_over_ell, z_apex + distance_over_ell
    liquid_below = at("c", below) > at("c", above)
    jump = at("p", below) - at("p", above)
    kappa = axis_curvature(points, g.radius_over_ell)
    per_curvature = 2.0 if system.scene.geometry.kind == "axisymmetric" else 1.0
    return {"potential_over_korteweg": _capillary_force_ratio(fluid, z_apex,
                                                              0.4 * g.radius_over_ell),
            "axis_curvature": kappa if liquid_below else -kappa,
            "laplace_axis_over_g0": per_curvature * g.gamma_ratio
            * (kappa if liquid_below else -kappa),
            "two_mu_axis_over_g0": 2.0 * at("mu", z_apex),
            "pressure_jump_axis_over_g0": jump if liquid_below else -jump,
            "wall_pressure_step_over_g0": wall}


def _capillary_force_ratio(fluid, z_apex: float, reach: float, half_height: float = 1.5) -> float:
    """∫ μ∇c·ψ over ∫ (∇·σ_K)·ψ for ψ = χ e_z, χ = 1 on the meniscus within `reach` of the
    axis and `half_height` of its apex (ramps of 0.5ℓ to 0): the potential form's axial force on
    the central meniscus over the Korteweg stress's of the same c, μ. They are one force in
    the continuum (μ∇c = ∇·σ_K for μ = σ̃(W'/ε − εΔc)); 1 at rest."""
    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    from soft_wetting.fluid import forms

    c, mu = fluid.field("c"), fluid.field("mu")
    coeffs = fluid.coeffs
    axi = coeffs.axisymmetric
    chi = fem.Function(c.function_space)
    chi.interpolate(lambda x: np.clip((reach + 0.25 - x[0]) / 0.5, 0.0, 1.0)
                    * np.clip((half_height + 0.25 - np.abs(x[1] - z_apex)) / 0.5, 0.0, 1.0))
    psi = ufl.as_vector((0.0, chi))
    wr = forms.weight(fluid.mesh, axi)
    potential = fem.form(mu * ufl.dot(ufl.grad(c), psi) * wr * ufl.dx)
    # the residual's −∫(∇·σ_K)·ψ is ∫σ_K:∇ψ (ψ vanishes on the boundary but the axis, where
    # σ_K's shear c_r c_z does)
    korteweg = fem.form(-ufl.inner(forms.korteweg_stress(c, coeffs), forms.grad_vector(psi, axi))
                        * wr * ufl.dx)
    total = [fluid.comm.allreduce(fem.assemble_scalar(f), op=MPI.SUM)
             for f in (potential, korteweg)]
    return float(total[0] / total[1])
