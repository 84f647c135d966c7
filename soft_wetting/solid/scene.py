"""The solid's scene adapter: a `Scene` → the wall's `SolidParameters`, a prescribed load and the
layer mesh it needs, in scaled units (ℓ, τ, G0). Pure: no dolfinx objects.

The coupled run's wall and the solid-only layer take their parameters from the same function, so
that the two cannot drift apart.
"""

from __future__ import annotations

from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene
from soft_wetting.errors import SceneError
from soft_wetting.factor_reuse import FactorisationSettings
from soft_wetting.solid.kelvin_voigt import LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec

PRESCRIBED = ("phase_field", "gaussian", "uniform", "none")


def solid_parameters(scene: Scene, *, wall: bool = False) -> SolidParameters:
    """The scene's solid in scaled units.

    ``wall``: the tube's or channel's wall of a coupled run (free surface facing along the wall,
    loaded by the fluid's wall force as ``solid.interface_load`` says); otherwise the solid-only
    layer (free surface on top).
    """
    g = derived_groups(scene)
    extra = ({"orientation": "wall", "load_direction": scene.solid.interface_load} if wall
             else {})
    return SolidParameters(
        kind=scene.geometry.kind,
        viscosity=1.0 if scene.solid.model == "kelvin_voigt" else 0.0,
        surface_tension=scene.solid.surface_tension / (scene.solid.shear_modulus * g.ell),
        **extra)


def factorisation_from_scene(scene: Scene) -> FactorisationSettings:
    """The scene's [solver] solid_* keys: fresh factors for every new matrix, or reused ones."""
    s = scene.solver
    return FactorisationSettings(mode=s.solid_factorisation, max_krylov=s.solid_refactor_krylov,
                                 dt_ratio=s.solid_refactor_dt_ratio, rtol=s.solid_krylov_rtol)


def solid_setup(scene: Scene) -> tuple[SolidParameters, LoadSpec, LayerMeshSpec]:
    """Scaled parameters, load and mesh of a solid-only scene."""
    g = derived_groups(scene)
    if scene.forcing.load not in PRESCRIBED:
        raise SceneError(f"forcing.load = {scene.forcing.load!r}: a solid-only run needs a "
                         f"prescribed load, one of {PRESCRIBED}")
    kind = scene.geometry.kind
    params = solid_parameters(scene)
    length, thickness = g.length_over_ell, g.thickness_over_ell
    start = scene.geometry.meniscus_position * length
    speed = g.speed_ratio
    t_end = scene.time.end_time_over_tau
    end_centre = start + speed * t_end
    margin = min(2.0 * thickness, 0.25 * length)
    if not margin <= end_centre <= length - margin:
        raise SceneError(
            f"the load centre reaches s = {end_centre:.4g} ℓ at t = {t_end:g} τ "
            f"(start {start:.4g} ℓ + speed_ratio {speed:g} × end_time_over_tau); it must stay "
            f"{margin:.3g} ℓ away from the layer ends 0 and geometry.length = {length:.4g} ℓ: "
            "lengthen the layer, move geometry.meniscus_position or shorten "
            "time.end_time_over_tau")
    load = LoadSpec(kind=scene.forcing.load, start=start, speed=speed,
                    eps_over_ell=g.eps_over_ell, gamma_ratio=g.gamma_ratio,
                    width=scene.forcing.load_width / g.ell,
                    pressure=scene.forcing.load_pressure / scene.solid.shear_modulus,
                    start_time=scene.forcing.load_start_time_over_tau)
    width = max(load.eps_over_ell if load.kind == "phase_field" else load.width, 0.0)
    fine_lo, fine_hi = sorted((start, end_centre))
    m = scene.mesh
    spec = LayerMeshSpec(kind=kind, thickness=thickness, length=length, radius=g.radius_over_ell,
                         fine_from=fine_lo - max(m.refine_radius_over_ell, 8 * width),
                         fine_to=fine_hi + max(m.refine_radius_over_ell, 8 * width),
                         h_fine=m.contact_line_size_over_ell, h_coarse=m.bulk_size_over_ell,
                         depth_fine=min(m.refine_radius_over_ell, thickness), growth=1.2)
    return params, load, spec
