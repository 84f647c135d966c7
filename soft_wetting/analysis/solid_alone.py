"""The solid module alone under the ideal moving traction T(z − z_m − V̄t) of MODEL §5.1.

Stepped like a coupled run (its mesh, Δt and end time), its ridge-tip slope at the load centre
against −H′(0) is the solid's own discretisation error; what a coupled run adds beyond it comes
from the fluid's traction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class SolidAlone:
    """Ridge of the solid alone at the end time, beside the model's tip rotation."""

    speed_ratio: float
    t: float
    tip_deg: float
    model_deg: float
    ridge_height: float
    ridge_lag: float

    @property
    def relative_error(self) -> float:
        """tip / model − 1; NaN at rest, where the model's rotation is zero."""
        return self.tip_deg / self.model_deg - 1.0 if self.model_deg != 0.0 else math.nan


def solid_alone(scene, comm) -> SolidAlone:
    """Build the scene's solid part alone, step it to the scene's end time under T, report."""
    from soft_wetting.analytic import ridge
    from soft_wetting.config.scales import derived_groups
    from soft_wetting.mesh import tube_from_scene
    from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec
    from soft_wetting.solid.scene import solid_parameters

    g = derived_groups(scene)
    part = tube_from_scene(scene, comm).parts["solid"]
    start = scene.geometry.meniscus_position * scene.geometry.length / g.ell
    layer = KelvinVoigtLayer(part.mesh, part.facet_tags, solid_parameters(scene, wall=True),
                             load=LoadSpec(kind="phase_field", start=start,
                                           speed=g.speed_ratio, eps_over_ell=g.eps_over_ell))
    try:
        dt = scene.time.dt_over_tau
        for _ in range(round(scene.time.end_time_over_tau / dt)):
            layer.step(dt)
        obs = layer.observables()
        return SolidAlone(
            speed_ratio=g.speed_ratio, t=layer.t, tip_deg=math.degrees(obs.phi_rad),
            model_deg=math.degrees(float(ridge.rotation(g.speed_ratio, g.alpha_s,
                                                        g.eps_over_ell))),
            ridge_height=obs.ridge_height, ridge_lag=obs.ridge_lag)
    finally:
        layer.destroy()
