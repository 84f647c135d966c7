"""Scales and dimensionless groups of a scene (MODEL.md §2).

Scales: length ℓ = γ_s/G0, time τ = η_s/G0, velocity v_ℓ = ℓ/τ = γ_s/η_s, stress G0. For a solid
without surface tension (γ_s = 0) the liquid's γ takes its place, so the scales stay finite.
Viscosity scales as G0 τ = η_s, mobility as ℓ²/η_s, density as G0 τ²/ℓ², acceleration as ℓ/τ².
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from soft_wetting.config.schema import Scene


@dataclass(frozen=True, slots=True)
class DerivedGroups:
    ell: float  # m
    tau: float  # s
    v_ell: float  # m/s
    stress: float  # Pa (= G0)
    speed: float  # mean contact-line speed v̄, m/s
    speed_ratio: float  # V̄ = v̄/v_ℓ
    flux: float  # m^3/s (axisymmetric: πR²v̄; planar: per unit depth 2R v̄ for the full channel)
    alpha_s: float  # γ_s/(G0 h_s)
    eps_over_ell: float
    gamma_ratio: float  # γ/γ_s
    eta_ratio: float  # η_liquid/η_s
    capillary_number: float  # η v̄/γ
    radius_over_ell: float
    thickness_over_ell: float
    length_over_ell: float
    mobility: float  # M, m^2/(Pa s)
    mobility_scaled: float  # M η_s/ℓ²
    diffusion_length_over_ell: float  # sqrt(M η)/ℓ
    viscosity_liquid_scaled: float  # η_liquid/η_s
    viscosity_ambient_scaled: float
    density_scale: float  # kg/m^3: ρ* = ρ/density_scale
    gravity_scaled: float  # g τ²/ℓ

    def as_dict(self) -> dict:
        return asdict(self)


def derived_groups(scene: Scene) -> DerivedGroups:
    f, s, g, fo = scene.fluid, scene.solid, scene.geometry, scene.forcing
    gamma_s = s.surface_tension if s.surface_tension > 0 else f.surface_tension
    ell = gamma_s / s.shear_modulus
    tau = s.viscosity / s.shear_modulus
    v_ell = ell / tau
    area = math.pi * g.radius**2 if g.kind == "axisymmetric" else 2 * g.radius
    if fo.speed is not None:
        speed = fo.speed
    elif fo.flux is not None:
        speed = fo.flux / area
    else:
        speed = (fo.speed_ratio if fo.speed_ratio is not None else 0.0) * v_ell
    eta = f.viscosity_liquid
    mobility = f.mobility if f.mobility is not None else f.interface_width**2 / eta
    return DerivedGroups(
        ell=ell, tau=tau, v_ell=v_ell, stress=s.shear_modulus,
        speed=speed, speed_ratio=speed / v_ell, flux=speed * area,
        alpha_s=s.surface_tension / (s.shear_modulus * g.wall_thickness),
        eps_over_ell=f.interface_width / ell,
        gamma_ratio=f.surface_tension / gamma_s,
        eta_ratio=eta / s.viscosity,
        capillary_number=eta * speed / f.surface_tension,
        radius_over_ell=g.radius / ell,
        thickness_over_ell=g.wall_thickness / ell,
        length_over_ell=g.length / ell,
        mobility=mobility,
        mobility_scaled=mobility * s.viscosity / ell**2,
        diffusion_length_over_ell=math.sqrt(mobility * eta) / ell,
        viscosity_liquid_scaled=eta / s.viscosity,
        viscosity_ambient_scaled=f.viscosity_ambient / s.viscosity,
        density_scale=s.shear_modulus * tau**2 / ell**2,
        gravity_scaled=f.gravity * tau**2 / ell,
    )
