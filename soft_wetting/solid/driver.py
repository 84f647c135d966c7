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

The solid has no error estimator, so ``time.adaptive`` is not used here (logged).
"""

from __future__ import annotations

import logging
import time
from typing import Any

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene
from soft_wetting.errors import SceneError
from soft_wetting.io.timeloop import StepResult, run_time_loop
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh

log = logging.getLogger(__name__)

PRESCRIBED = ("phase_field", "gaussian", "uniform", "none")


def solid_setup(scene: Scene) -> tuple[SolidParameters, LoadSpec, LayerMeshSpec]:
    """Scaled parameters, load and mesh of a solid-only scene (pure: no dolfinx objects)."""
    g = derived_groups(scene)
    if scene.forcing.load not in PRESCRIBED:
        raise SceneError(f"forcing.load = {scene.forcing.load!r}: a solid-only run needs a "
                         f"prescribed load, one of {PRESCRIBED}")
    kind = scene.geometry.kind
    params = SolidParameters(
        kind=kind,
        viscosity=1.0 if scene.solid.model == "kelvin_voigt" else 0.0,
        surface_tension=scene.solid.surface_tension / (scene.solid.shear_modulus * g.ell))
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


def analytic_not_applicable(alpha_s: float) -> str | None:
    """Why the plane-strain reference (MODEL §5.3) does not apply, or None if it does.

    Its layer kernel is written in q/α_s: a wall without surface tension (valid physics) has
    no reference, and the run reports that instead of failing after its time loop.
    """
    if not alpha_s > 0.0:
        return f"not applicable: α_s = {alpha_s:g} (solid.surface_tension = 0)"
    return None


def _analytic(load: LoadSpec, alpha_s: float, xi: np.ndarray) -> dict[str, Any] | None:
    """The plane-strain analytical ridge for a phase-field load, or None if not applicable."""
    if load.kind != "phase_field" or analytic_not_applicable(alpha_s):
        return None
    from soft_wetting.analytic import ridge

    V = abs(load.speed)
    return {"phi_rad": float(ridge.rotation(V, alpha_s, load.eps_over_ell, load.gamma_ratio)),
            "height_at_centre_over_ell": float(ridge.profile([0.0], V, alpha_s,
                                                             load.eps_over_ell,
                                                             load.gamma_ratio)[0]),
            "profile": ridge.profile(xi, V, alpha_s, load.eps_over_ell, load.gamma_ratio)}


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
    log.info("solid-only run: %s layer %.4g ℓ × %.4g ℓ, fine %.3g ℓ on s ∈ [%.4g, %.4g], "
             "load %s, V = %g", spec.kind, spec.length, spec.thickness, spec.h_fine,
             spec.fine_from, spec.fine_to, load.kind, load.speed)
    if scene.time.adaptive:
        log.info("the solid-only driver keeps Δt = %g τ (no error estimator for adaptivity)",
                 scene.time.dt_over_tau)
    summary: dict[str, Any] = {"driver": "solid_only", "ranks": comm.size,
                               "speed_ratio": load.speed, "alpha_s": groups.alpha_s,
                               "eps_over_ell": groups.eps_over_ell, "scheme": scene.time.scheme}
    profile_steady = None
    if load.kind in ("phase_field", "gaussian"):
        steady, profile_steady = _comoving(msh, tags, params, load, comm)
        summary.update(steady)
        log.info("co-moving steady ridge: φ = %.4f° H(0) = %.5f ℓ, lag %.4f ℓ",
                 steady["steady_phi_deg"], steady["steady_height_at_centre_over_ell"],
                 steady["steady_ridge_lag_over_ell"])

    model = KelvinVoigtLayer(msh, tags, params, load, scheme=scene.time.scheme,
                             petsc_options=dict(scene.petsc.get("solid", {})))
    summary["dofs"] = model.dofs_global()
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
    xi_lab = model.surface.s - load.centre(model.t)
    H_lab = model.surface.values(model.d_n)
    if spec.kind == "planar" or groups.radius_over_ell > 5 * groups.thickness_over_ell:
        ana = _analytic(load, groups.alpha_s, xi_lab)
    else:
        ana = None
    if ana is not None:
        summary["analytic_phi_rad"] = ana["phi_rad"]
        summary["analytic_height_at_centre_over_ell"] = ana["height_at_centre_over_ell"]
    elif load.kind == "phase_field" and analytic_not_applicable(groups.alpha_s):
        summary["analytic_reference"] = analytic_not_applicable(groups.alpha_s)
    summary["wall_time_s"] = time.perf_counter() - wall0
    if scene.output.figures:
        figures = rundir.draw(_profile_figure, rundir, xi_lab, H_lab, profile_steady, ana, load)
        if figures:
            summary["figures"] = figures
    model.destroy()
    rundir.write_summary(summary)
    return summary


def field_writers(model: KelvinVoigtLayer, rundir, comm):
    from dolfinx.io import VTXWriter

    return [VTXWriter(comm, rundir.fields_dir / "solid_displacement.bp",
                      [model.d_n, model.v_n], engine="BP4")]


def write_fields(writers, model: KelvinVoigtLayer) -> None:
    for w in writers:
        w.write(model.t)


def _profile_figure(rundir, xi, H, steady, ana, load: LoadSpec) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    window = np.abs(xi) <= 10
    ax.plot(xi[window], H[window], "o", ms=2.5, label="lab frame, final step")
    if steady is not None:
        sw = np.abs(steady[0]) <= 10
        ax.plot(steady[0][sw], steady[1][sw], "s", ms=2.0, mfc="none", label="co-moving steady")
    if ana is not None:
        ax.plot(xi[window], ana["profile"][window], "k-", lw=1, label="analytical (MODEL §5.3)")
    ax.set_xlabel("ξ / ℓ (load centre at 0)")
    ax.set_ylabel("H / ℓ")
    ax.set_title(f"solid ridge, V = {load.speed:g}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(rundir.figures_dir / "solid_profile.png", dpi=120)
    plt.close(fig)
