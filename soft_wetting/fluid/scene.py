"""The fluid's scene adapter: a `Scene` → the fluid's coefficients, its set-up (`FluidCase`) and
the built problem (mesh, boundaries, `FluidSolver`, initial phase field), in scaled units.

Three set-ups: a meniscus driven through a tube by the Poiseuille inflow (the paper's forcing), a
planar drop relaxing on a wall with angle θ, and a rising bubble (Navier–Stokes, gravity). At
θ ≠ 90° the meniscus starts at its equilibrium cap, so that the first step only relaxes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.config.loader import fluid_setup
from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene
from soft_wetting.factor_reuse import FactorisationSettings
from soft_wetting.fluid import forms
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.reporting import LOG


@dataclass(frozen=True)
class FluidCase:
    """What the scene schema does not (yet) say about a fluid-only run; scaled units.

    The scene says only which set-up (`case_from_scene`); the rest are the defaults below, which
    tests and benchmarks may replace by handing `build_problem` their own case.

    Attributes:
        setup: "meniscus" (tube, Poiseuille inflow, do-nothing outflow), "drop" (planar half drop
            on the bottom wall x[1] = 0, symmetry x[0] = 0, closed box) or "bubble" (the phase
            c = -1 in a box with free-slip side x[0] = W, no-slip top and bottom).
        newton_mode: "linearised" (one Newton step per time step) or "newton".
        isoline_window_over_eps: the δ window of φ_iso (MODEL §8), in ε.
        force_window_over_eps: the half-width of the wall window of φ_F, in ε.
        drop_radius: initial drop/bubble radius (None: 0.125 of the box height for bubbles,
            half the smaller box side for drops).
        drop_centre_height: initial centre x[1] (None: 0 for drops, the Hysing 0.25 H for bubbles).
    """

    setup: str = "meniscus"
    newton_mode: str = "linearised"
    isoline_window_over_eps: tuple[float, float] = (4.0, 8.0)
    force_window_over_eps: float = 6.0
    drop_radius: float | None = None
    drop_centre_height: float | None = None


def case_from_scene(scene: Scene) -> FluidCase:
    """The run's set-up (`soft_wetting.config.loader.fluid_setup`) with the default settings."""
    return FluidCase(setup=fluid_setup(scene))


def factorisation_from_scene(scene: Scene) -> FactorisationSettings:
    """The scene's [solver] fluid_* keys: fresh factors every step, or reused ones."""
    s = scene.solver
    return FactorisationSettings(mode=s.fluid_factorisation, max_krylov=s.fluid_refactor_krylov,
                                 dt_ratio=s.fluid_refactor_dt_ratio, rtol=s.fluid_krylov_rtol)


def coefficients_from_scene(scene: Scene, capillary_form: str | None = None
                            ) -> forms.FluidCoefficients:
    """The fluid's scaled coefficients; ``capillary_form`` overrides the scene's
    `fluid.capillary_form`."""
    g = derived_groups(scene)
    f = scene.fluid
    return forms.FluidCoefficients(
        surface_tension=g.gamma_ratio, width=g.eps_over_ell, mobility=g.mobility_scaled,
        viscosity_liquid=g.viscosity_liquid_scaled, viscosity_ambient=g.viscosity_ambient_scaled,
        density_liquid=f.density_liquid / g.density_scale,
        density_ambient=f.density_ambient / g.density_scale,
        gravity=g.gravity_scaled if f.inertia else 0.0,
        contact_angle_deg=f.contact_angle_deg, axisymmetric=scene.geometry.kind == "axisymmetric",
        inertia=f.inertia, capillary_form=capillary_form or f.capillary_form)


@dataclass
class Problem:
    """A built fluid problem: the solver, its case and the initial phase field."""

    solver: FluidSolver
    case: FluidCase
    coeffs: forms.FluidCoefficients
    radius: float
    length: float
    body_radius: float | None = None  # drop / bubble: the initial radius and centre height
    body_centre: float | None = None


def meniscus_distance(x0, x1, radius: float, z_m: float, theta_deg: float):
    """Signed distance (positive in the liquid) to the equilibrium meniscus meeting the wall
    x[0] = `radius` at Young's angle θ at the height x[1] = `z_m`.

    The liquid (c = +1) fills x[1] < z_m and θ is measured through it. The equilibrium shape is a
    surface of constant curvature meeting the wall at θ: a sphere (tube) or a circle (channel)
    of radius ρ = R/|cos θ| centred on the axis, here taken with the contact line on the wall at
    z_m, where the mesh refines it. For θ < 90° the liquid climbs the wall: the centre lies above,
    x[1] = z_m + ρ sin θ, and the liquid is outside the circle, below its lower half. For
    θ > 90° the picture of 180° − θ is mirrored about z_m and the phases swapped: the centre
    lies below and the liquid inside. Above the centre's height (θ < 90°) the nearest
    point of the lower half is its rim, so the distance never changes sign far from the
    meniscus. At θ = 90° (|cos θ| below 1e-12) this is the flat meniscus, z_m − x[1], exactly.
    """
    cos_t = math.cos(math.radians(theta_deg))
    if abs(cos_t) < 1e-12:
        return z_m - x1
    rho = radius / abs(cos_t)
    rise = rho * math.sin(math.radians(theta_deg))  # centre height above (θ < 90°) z_m
    side = 1.0 if cos_t > 0.0 else -1.0
    w = side * (x1 - z_m)  # height above the contact line, mirrored for θ > 90°
    u = w - rise  # height above the centre
    # |x − centre| − ρ of the lower half (liquid outside, θ < 90° picture), written without
    # the cancellation of two large numbers near 90° (ρ² − rise² = R²)
    lower = (x0**2 - radius**2 + w * (w - 2.0 * rise)) / (np.hypot(x0, u) + rho)
    upper = -np.hypot(u, np.maximum(rho - np.abs(x0), 0.0))  # the rim, for points above
    return side * np.where(u <= 0.0, lower, upper)


def meniscus_profile(radius: float, z_m: float, theta_deg: float, eps: float):
    """c = tanh(d/(√2ε)) of the equilibrium meniscus (`meniscus_distance`), as a callable of x.

    A run at θ ≠ 90° started from the flat meniscus would first have to turn the interface at
    the wall by 90° − θ within one cell: that first step is far from the accepted state and the
    linearised step throws c far outside [−1, 1]. Started from the equilibrium shape, the
    wetting condition σ̃ε ∂_n c = −γ_fs′(c) holds at the wall from the start (∂_n d = cos θ
    there) and the first steps only relax the profile.
    """
    scale = math.sqrt(2.0) * eps
    return lambda x: np.tanh(meniscus_distance(x[0], x[1], radius, z_m, theta_deg) / scale)


def meniscus_depth(radius: float, theta_deg: float) -> float:
    """Contact line to apex height of the equilibrium meniscus: R(1 − sin θ)/|cos θ|."""
    t = math.radians(theta_deg)
    return radius * (1.0 - math.sin(t)) / max(abs(math.cos(t)), 1e-300)


def _warn_if_cap_leaves_band(scene: Scene, radius: float, theta_deg: float) -> None:
    """The tube mesh refines a band of half-width mesh.interface_band_over_ell about z_m; a cap
    deeper than that crosses cells coarser than the interface, where the step cannot hold c."""
    m = scene.mesh
    depth = meniscus_depth(radius, theta_deg)
    if not m.file and depth > m.interface_band_over_ell:
        LOG.warning("the equilibrium meniscus at θ = %g° reaches %.3g ℓ from z_m, beyond the "
                    "refined band (mesh.interface_band_over_ell = %g): set it ≥ %.3g",
                    theta_deg, depth, m.interface_band_over_ell, depth)


def build_problem(scene: Scene, comm: MPI.Comm, case: FluidCase | None = None,
                  mesh_and_tags=None) -> Problem:
    """Mesh (or use `mesh_and_tags` = (mesh, facet_tags)), boundaries, solver, initial state."""
    case = case or case_from_scene(scene)
    groups = derived_groups(scene)
    coeffs = coefficients_from_scene(scene)
    R, L = groups.radius_over_ell, groups.length_over_ell
    eps = coeffs.width
    t = scene.time
    newton = NewtonSettings(mode=case.newton_mode)
    petsc_opts = scene.petsc.get("fluid", {})
    factorisation = factorisation_from_scene(scene)
    if case.setup == "meniscus":
        if mesh_and_tags is None:
            from soft_wetting.mesh import tube_from_scene

            part = tube_from_scene(scene, comm, parts=("fluid",)).parts["fluid"]
            mesh_and_tags = (part.mesh, part.facet_tags)
        msh, ft = mesh_and_tags
        bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                         inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
        solver = FluidSolver(msh, coeffs, bnd, dt=t.dt_over_tau, newton=newton,
                             petsc_options=petsc_opts,
                             factorisation=factorisation, inflow_speed=groups.speed_ratio,
                             scheme=t.scheme,
                             inflow="pressure" if scene.forcing.inlet == "reservoir" else "flux")
        z_m = scene.geometry.meniscus_position * L
        _warn_if_cap_leaves_band(scene, R, coeffs.contact_angle_deg)
        solver.set_initial(meniscus_profile(R, z_m, coeffs.contact_angle_deg, eps))
    else:
        radius = case.drop_radius
        if case.setup == "drop":
            radius = radius if radius is not None else 0.5 * min(R, L)
            centre = case.drop_centre_height or 0.0
            phase = 1.0
        else:
            radius = radius if radius is not None else 0.25 * L / 2.0
            centre = case.drop_centre_height if case.drop_centre_height is not None else 0.25 * L
            phase = -1.0
        if mesh_and_tags is None:
            from soft_wetting.mesh import box

            size = scene.mesh.interface_size_over_ell  # a uniform box at the interface size
            part = box(R, L, size, kind=scene.geometry.kind, comm=comm).parts["box"]
            mesh_and_tags = (part.mesh, part.facet_tags)
        msh, ft = mesh_and_tags
        if case.setup == "drop":
            bnd = Boundaries(ft, wall=(FacetTag.BOTTOM,), axis=(FacetTag.LEFT,),
                             no_slip=(FacetTag.RIGHT, FacetTag.TOP), radius=R)
        else:
            bnd = Boundaries(ft, axis=(FacetTag.LEFT,), free_slip={int(FacetTag.RIGHT): 0},
                             no_slip=(FacetTag.BOTTOM, FacetTag.TOP), radius=R)
        solver = FluidSolver(msh, coeffs, bnd, dt=t.dt_over_tau, newton=newton,
                             petsc_options=petsc_opts,
                             factorisation=factorisation, scheme=t.scheme)
        solver.set_initial(lambda x: phase * np.tanh(
            (radius - np.hypot(x[0], x[1] - centre)) / (math.sqrt(2.0) * eps)))
        return Problem(solver=solver, case=case, coeffs=coeffs, radius=R, length=L,
                       body_radius=radius, body_centre=centre)
    return Problem(solver=solver, case=case, coeffs=coeffs, radius=R, length=L)
