"""The solid-only run: a prescribed traction on the Kelvin–Voigt layer (`soft-wetting run SCENE`).

What a run does, in scaled units (ℓ, τ, G0):

1. builds the graded layer mesh (`layer_mesh`), fine (``mesh.contact_line_size_over_ell``) along
   the whole path of the load centre, s_c(t) = s₀ + V t, s₀ = ``geometry.meniscus_position`` · L;
2. if the load moves at constant speed (or is static), solves the **co-moving steady ridge** once
   — the cheap steady answer, written to ``summary.json`` as ``steady_*``;
3. steps the lab frame from rest (``time.scheme``, fixed ``time.dt_over_tau``) to
   ``time.end_time_over_tau`` (or earlier, ``time.stop_rule = "steady"``, once H(0) and the
   ridge height change by less than ``time.steady_tolerance`` ℓ per τ), one ``metrics.csv`` row
   per step, VTX fields every ``output.fields_every`` steps;
4. draws the final and the co-moving profiles against the analytical plane-strain model.

With ``solid.kinematics = "finite"`` the lab-frame layer is `finite_strain.FiniteStrainLayer`
(Newton per step) and step 2 is skipped (the co-moving solve is the linear model's).

The solid has no error estimator, so ``time.adaptive`` is not used here (logged).
"""

from __future__ import annotations

import time
from typing import Any

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.analytic.reference import moving_ridge, not_applicable
from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene
from soft_wetting.io.summary import run_summary
from soft_wetting.io.timeloop import StepResult, run_time_loop
from soft_wetting.reporting import LOG
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec
from soft_wetting.solid.layer_mesh import build_layer_mesh
from soft_wetting.solid.output import field_writers, profile_figure, write_fields
from soft_wetting.solid.scene import solid_setup


def _comoving(msh, tags, params, load, comm) -> tuple[dict[str, Any], Any]:
    from soft_wetting.solid.comoving import ComovingRidge

    t0 = time.perf_counter()
    model = ComovingRidge(msh, tags, params, load)
    obs = model.solve()
    xi, H = model.profile()
    out = {f"steady_{k}": v for k, v in obs.as_metrics().items()}
    out["steady_wall_time_s"] = time.perf_counter() - t0
    out["steady_dofs"] = model.dofs_global()
    model.destroy()
    return out, (xi, H)


class LabFrameSolid:
    """The lab-frame layer as a `Stepper` of the shared time loop (checkpoints, restart, stops).

    The solid has no error estimator: every step reports a neutral difficulty, so the loop keeps
    Δt = ``time.dt_over_tau`` (the lab frame's accuracy is set by VΔt, docs/solid.md).
    """

    def __init__(self, model: KelvinVoigtLayer, load: LoadSpec, comm, writers=None):
        self.model, self.load, self.comm, self.writers = model, load, comm, writers

    def try_step(self, t: float, dt: float) -> StepResult:
        self.model.set_time_step(dt)
        self.model.solve()
        return StepResult(difficulty=0.75)

    def accept(self) -> None:
        self.model.advance()

    def observables(self) -> dict[str, float]:
        local_max = float(np.max(np.abs(self.model.d_n.x.array), initial=0.0))
        return {"load_centre_over_ell": self.load.centre(self.model.t),
                **self.model.observables().as_metrics(),
                "max_displacement_over_ell": self.comm.allreduce(local_max, op=MPI.MAX)}

    def save_state(self) -> dict[str, Any]:
        return self.model.save_state()

    def restore_state(self, state: dict[str, Any]) -> None:
        self.model.restore_state(state)

    def write_fields(self, t: float) -> None:
        if self.writers:
            write_fields(self.writers, self.model)

    def close(self) -> None:
        for w in self.writers or ():
            w.close()


def run(scene: Scene, rundir, comm, restart: bool = False) -> dict[str, Any]:
    """Run a solid-only scene into ``rundir`` (a `RunDirectory`); returns the summary."""
    wall0 = time.perf_counter()
    params, load, spec = solid_setup(scene)
    groups = derived_groups(scene)
    msh, tags = build_layer_mesh(spec, comm)
    LOG.info("solid-only run: %s layer %.4g ℓ × %.4g ℓ, fine %.3g ℓ on s ∈ [%.4g, %.4g], "
             "load %s, V = %g", spec.kind, spec.length, spec.thickness, spec.h_fine,
             spec.fine_from, spec.fine_to, load.kind, load.speed)
    if scene.time.adaptive:
        LOG.info("the solid-only driver keeps Δt = %g τ (no error estimator for adaptivity)",
                 scene.time.dt_over_tau)
    summary = {**run_summary(scene, "solid_only", comm), "scheme": scene.time.scheme}
    profile_steady = None
    finite = scene.solid.kinematics == "finite"
    if load.kind in ("phase_field", "gaussian") and not finite:
        steady, profile_steady = _comoving(msh, tags, params, load, comm)
        summary.update(steady)
        LOG.info("co-moving steady ridge: φ = %.4f° H(0) = %.5f ℓ, lag %.4f ℓ",
                 steady["steady_phi_deg"], steady["steady_height_at_centre_over_ell"],
                 steady["steady_ridge_lag_over_ell"])

    if finite:
        from soft_wetting.solid.finite_strain import FiniteStrainLayer

        LOG.info("finite-strain wall: no co-moving steady solve (it is the linear model's)")
        layer_class = FiniteStrainLayer
    else:
        layer_class = KelvinVoigtLayer
    model = layer_class(msh, tags, params, load, scheme=scene.time.scheme,
                        petsc_options=dict(scene.petsc.get("solid", {})))
    summary["dofs"] = model.dofs_global()
    summary["kinematics"] = scene.solid.kinematics
    stepper = LabFrameSolid(model, load, comm,
                            field_writers(model, rundir, comm)
                            if scene.output.fields_every > 0 else None)
    try:
        loop = run_time_loop(stepper, scene, rundir, comm, restart=restart,
                             steady_keys=("height_at_centre_over_ell", "phi_rad"),
                             log_keys=("phi_deg", "height_at_centre_over_ell",
                                       "ridge_height_over_ell"))
    finally:
        stepper.close()
    status = loop["status"]
    obs = model.observables()
    summary.update({f"final_{k}": v for k, v in obs.as_metrics().items()})
    summary.update({"final_t_over_tau": model.t, "steps": model.steps, "status": status,
                    "factorisations": model.solver.factorisations})
    if finite:
        summary["newton_iterations"] = model.newton_total
    xi_lab = model.surface.s - load.centre(model.t)
    H_lab = model.surface.values(model.d_n)
    if spec.kind == "planar" or groups.radius_over_ell > 5 * groups.thickness_over_ell:
        ana = (moving_ridge(load.speed, groups.alpha_s, load.eps_over_ell, load.gamma_ratio,
                            xi_lab) if load.kind == "phase_field" else None)
    else:
        ana = None
    if ana is not None:
        summary["analytic_phi_rad"] = ana["phi_rad"]
        summary["analytic_height_at_centre_over_ell"] = ana["height_at_centre_over_ell"]
    elif load.kind == "phase_field" and not_applicable(groups.alpha_s):
        summary["analytic_reference"] = not_applicable(groups.alpha_s)
    summary["wall_time_s"] = time.perf_counter() - wall0
    if scene.output.figures:
        figures = rundir.draw(profile_figure, rundir, xi_lab, H_lab, profile_steady, ana, load)
        if figures:
            summary["figures"] = figures
    model.destroy()
    rundir.write_summary(summary)
    return summary

