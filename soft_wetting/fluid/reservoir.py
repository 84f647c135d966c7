"""A compliant inlet: the flux is imposed on a reservoir whose pressure drives the tube.

Why (MODEL §13, "the meniscus must be a soft spring"): stick-slip needs a meniscus that can store
the imposed flux while the contact line sticks. A meniscus across a tube of radius R stores the
volume V = m(R)·φ per rotation φ (axisymmetric, in the forms' r-weighted measure with 2π dropped:
m = R³/8; planar half-channel: m = R²/3), so with the contact line pinned its rotation grows at
dφ/dt = (V̄ − v_cl)·A(R)/m(R) = 4(V̄ − v_cl)/R (A = ∫w ds over the cross-section: R²/2 or R).
A wide tube makes that spring soft but costs its whole meniscus in cells. Here a narrow tube of
radius R_s is fed from a reservoir whose stored volume S = C·p_in raises its pressure; the
narrow meniscus then rotates by Δp = kγφ/R_s (k = 2 axisymmetric, 1 planar: the flat meniscus's
Laplace pressure, linearised about 90°). The compliance C is chosen so that the narrow tube and
its reservoir rotate exactly as a meniscus across a tube of radius R_eff would:

    C·kγ/R_s + m(R_s) = m(R_eff)·A(R_s)/A(R_eff).

In terms of the lag L = S/A(R_s) (how far the contact line is behind the imposed flux, counted
in the narrow tube's lengths) p_in = K·L with K = 8γ/(R_s(R_eff − R_s)) axisymmetric and
3γ/(R_s(R_eff − R_s)) planar, and dL/dt = V̄ − U_lab with U_lab the lab mean speed through the
inlet. What this leaves out: the wide tube's pressure on the wall is kγφ/R_eff, the narrow
one's kγφ/R_s (the narrow tube's own, as with the imposed flux), and the wide meniscus's
viscous relaxation (it is quasi-static at the paper's η/η_s).

The tube's own flow resistance sits in series with this spring: Poiseuille's pressure drop over
the whole column of length L_tube (both fluids, here of equal viscosity η) is c_P·η·L_tube·U/R_s²
(c_P = 8 axisymmetric, 3 planar), so the lag relaxes through it over

    T_column = c_P·η·L_tube/(R_s²·K),

A wide tube fed at an imposed flux has no such damper: its spring is the meniscus itself,
downstream of the column, and the flux reaches it whatever the column's pressure drop. Here the
spring sits upstream of the column. T_column must stay short against the stick phases it would
smooth out (`column_damping_time`; validate prints it).

The update is explicit in p_in (p_in of a step from the accepted lag; the lag from the step's
inflow once accepted), which keeps every step linear; it is stable while the reservoir is
softer than the narrow meniscus (R_eff > 2R_s) and Δt ≪ R_eff/(dv_cl/dφ).
"""

from __future__ import annotations

import math


def stiffness(radius: float, equivalent_radius: float, surface_tension: float,
              axisymmetric: bool) -> float:
    """K of p_in = K·L (module docstring): the narrow tube of `radius` rotating as a meniscus across
    `equivalent_radius` would."""
    if not equivalent_radius > radius > 0:
        raise ValueError(f"the equivalent radius {equivalent_radius:g} must exceed the tube "
                         f"radius {radius:g} > 0")
    k = 8.0 if axisymmetric else 3.0
    return k * surface_tension / (radius * (equivalent_radius - radius))


def column_damping_time(radius: float, length: float, viscosity: float, stiffness_: float,
                        axisymmetric: bool) -> float:
    """T_column (τ) of the module docstring: the tube's Poiseuille resistance times the
    reservoir's compliance."""
    c_p = 8.0 if axisymmetric else 3.0
    return c_p * viscosity * length / (radius**2 * stiffness_)


class Reservoir:
    """The lag L of the contact line behind the imposed flux, and the inlet pressure K·L it makes.

    ``mean_speed``: V̄, the imposed flux over the narrow tube's cross-section. ``stiffness``: K.
    """

    def __init__(self, mean_speed: float, stiffness: float):
        if not (math.isfinite(stiffness) and stiffness > 0):
            raise ValueError(f"reservoir stiffness must be positive and finite, got {stiffness}")
        self.mean_speed = float(mean_speed)
        self.stiffness = float(stiffness)
        self._lag = 0.0

    @property
    def lag(self) -> float:
        """L of the accepted state (ℓ): the volume stored in the reservoir over A(R_s)."""
        return self._lag

    @property
    def pressure(self) -> float:
        """p_in for the next step: K·L of the accepted state."""
        return self.stiffness * self._lag

    def accepted(self, dt: float, lab_inflow_speed: float) -> None:
        """Book an accepted step of Δt whose lab mean inflow speed was `lab_inflow_speed`."""
        if not math.isfinite(lab_inflow_speed):
            raise ValueError(f"the inflow speed is {lab_inflow_speed}")
        self._lag += dt * (self.mean_speed - lab_inflow_speed)

    def state(self) -> dict:
        return {"lag": self._lag}

    def restore(self, state: dict) -> None:
        self._lag = float(state["lag"])


def reservoir_from_scene(scene) -> Reservoir | None:
    """The scene's reservoir (`forcing.inlet = "reservoir"`), None for an imposed inflow profile."""
    if scene.forcing.inlet != "reservoir":
        return None
    from soft_wetting.config.scales import derived_groups

    groups = derived_groups(scene)
    k = stiffness(groups.radius_over_ell, scene.forcing.reservoir_radius_over_ell,
                  groups.gamma_ratio, scene.geometry.kind == "axisymmetric")
    return Reservoir(groups.speed_ratio, k)
