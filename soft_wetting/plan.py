"""The physics plan: a pure function from a scene to the modules a run builds.

"Simulate only the effects a scene calls for": a rigid wall builds no solid module, no coupler and
no mesh motion; a prescribed traction builds no fluid; elastic and Kelvin-Voigt are one module with
another constitutive law; inertia, gravity and solid surface tension are switches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from soft_wetting.config.schema import Scene

PRESCRIBED_LOADS = ("phase_field", "gaussian", "uniform")


@dataclass(frozen=True, slots=True)
class PhysicsPlan:
    fluid: str  # none | single_phase | two_phase
    inertia: bool
    gravity: bool
    solid: str  # none | rigid | elastic | kelvin_voigt  (rigid: a wall condition, no module)
    solid_surface_tension: bool
    load: str  # fluid | phase_field | gaussian | uniform | none
    coupler: bool
    mesh_motion: bool
    geometry: str  # axisymmetric | planar
    observables: tuple[str, ...]
    frame: str = "lab"  # lab | translating (coupled runs only)
    inlet: str = "flux"  # flux | reservoir (a meniscus in a tube)
    time_scheme: str = "backward_euler"  # backward_euler | bdf2 (time.scheme)

    @property
    def builds_fluid(self) -> bool:
        return self.fluid != "none"

    @property
    def builds_solid(self) -> bool:
        return self.solid in ("elastic", "kelvin_voigt")

    @property
    def kind(self) -> str:
        """Which driver runs the scene: coupled, fluid_only, solid_only or nothing."""
        if self.coupler:
            return "coupled"
        if self.builds_fluid:
            return "fluid_only"
        if self.builds_solid:
            return "solid_only"
        return "nothing"

    def describe(self) -> list[str]:
        fluid = {"none": "none", "single_phase": "single-phase", "two_phase": "two-phase (CH)"}
        flow = "Navier-Stokes" if self.inertia else "Stokes"
        lines = [
            f"driver        : {self.kind}",
            f"geometry      : {self.geometry}",
            "fluid module  : " + (f"{fluid[self.fluid]} {flow}"
                                  + (" + gravity" if self.gravity else "")
                                  if self.builds_fluid else "not built"),
            "solid module  : " + (f"{self.solid}" + (" + surface tension"
                                                     if self.solid_surface_tension else "")
                                  if self.builds_solid else f"not built ({self.solid} wall)"),
            f"solid load    : {self.load}",
            f"coupler       : {'Dirichlet-Neumann' if self.coupler else 'not built'}",
            f"mesh motion   : {'ALE harmonic extension' if self.mesh_motion else 'not built'}",
            f"frame         : {self.frame}",
            f"inlet         : {self.inlet}",
            f"time scheme   : {self._scheme_line()}",
            f"observables   : {', '.join(self.observables)}",
        ]
        return lines

    def _scheme_line(self) -> str:
        if self.time_scheme == "backward_euler":
            return "backward Euler"
        rates = [name for name, built in (("phase field", self.fluid == "two_phase"),
                                          ("solid", self.solid == "kelvin_voigt")) if built]
        return "BDF2 (variable step, first step BE) for " + (" and ".join(rates) or "nothing")


def physics_plan(scene: Scene) -> PhysicsPlan:
    f, s, fo = scene.fluid, scene.solid, scene.forcing
    fluid = f.model
    deformable = s.model in ("elastic", "kelvin_voigt")
    solid = s.model if (deformable or fluid != "none") else "none"
    coupler = fluid != "none" and deformable and fo.load == "fluid"
    obs: list[str] = []
    if fluid == "two_phase":
        obs += ["contact_line_position", "contact_line_velocity", "phi_isoline", "phi_force",
                "meniscus_apex", "laplace_pressure", "max_spurious_velocity", "mass_drift"]
    elif fluid == "single_phase":
        obs += ["flux", "max_velocity"]
    if deformable and (coupler or fo.load in PRESCRIBED_LOADS):
        obs += ["ridge_height", "ridge_lag", "phi_ridge_tip", "surface_profile"]
    if coupler:
        obs += ["coupling_iterations", "coupling_residual"]
    if fo.inlet == "reservoir":
        obs += ["reservoir_lag", "inlet_pressure"]
    return PhysicsPlan(
        fluid=fluid,
        inertia=f.inertia and fluid != "none",
        gravity=f.gravity > 0 and f.inertia and fluid != "none",
        solid=solid,
        solid_surface_tension=deformable and s.surface_tension > 0,
        load=fo.load if deformable else "none",
        coupler=coupler,
        mesh_motion=coupler,
        geometry=scene.geometry.kind,
        observables=tuple(obs),
        frame=scene.frame.kind if coupler else "lab",
        inlet=_inlet(scene),
        time_scheme=scene.time.scheme,
    )


def _inlet(scene: Scene) -> str:
    """The inlet line: the imposed profile, or the reservoir with its spring and damper."""
    fo = scene.forcing
    if fo.inlet != "reservoir":
        return "flux"
    from soft_wetting.config.scales import derived_groups
    from soft_wetting.fluid.reservoir import (
        START_ENDS_AT,
        START_ENDS_AT_CONTACT_LINE,
        column_damping_time,
        scene_fill_time,
        stiffness,
    )

    g = derived_groups(scene)
    axi = scene.geometry.kind == "axisymmetric"
    k = stiffness(g.radius_over_ell, fo.reservoir_radius_over_ell, g.gamma_ratio, axi)
    damping = column_damping_time(g.radius_over_ell, g.length_over_ell, g.eta_ratio, k, axi)
    start = (f"; starts stiff, as across {fo.reservoir_start_radius_over_ell:g} ℓ, until the "
             f"inflow reaches {START_ENDS_AT:g} V̄ and v_cl {START_ENDS_AT_CONTACT_LINE:g} V̄"
             if fo.reservoir_start_radius_over_ell > 0 else "")
    fill = scene_fill_time(scene)
    filling = f"; fills over ≈ {fill:.3g} τ" if fill is not None and math.isfinite(fill) else ""
    return (f"reservoir (a meniscus across R_eff = {fo.reservoir_radius_over_ell:g} ℓ; "
            f"p_in = {k:.4g}·lag; the tube's flow resistance damps it over {damping:.3g} τ"
            f"{start}{filling})")
