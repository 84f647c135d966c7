"""The coupled soft-wetting run: `soft-wetting run SCENE` when the physics plan says "coupled".

Builds `CoupledSoftWetting`, hands it to the shared time loop (retries, adaptive Δt, checkpoints,
restart, STOP file, wall-time limit), then draws φ(t), z_cl(t) and the v–φ phase portrait and
writes the summary with the analytical rotations at the run's own V̄, α_s and ε/ℓ and the
regime of the run (`analysis.regime`: steady, stick-slip or unsettled, with its statistics).
"""

from __future__ import annotations

from typing import Any

from soft_wetting.analysis import regime
from soft_wetting.analysis.steady_window import read_metrics
from soft_wetting.analytic.reference import coupled_rotations
from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene
from soft_wetting.coupling.output import draw_figures
from soft_wetting.coupling.report import time_breakdown
from soft_wetting.coupling.system import CoupledSoftWetting
from soft_wetting.io.summary import run_summary
from soft_wetting.io.timeloop import run_time_loop
from soft_wetting.parallel import collective
from soft_wetting.reporting import LOG

STEADY_KEYS = ("v_cl", "phi_iso_deg", "ridge_height_over_ell")
LOG_KEYS = ("coupling_iterations", "coupling_residual", "z_cl", "v_cl", "phi_iso_deg",
            "phi_force_deg", "phi_ridge_tip_deg", "ridge_height_over_ell", "mesh_quality")


def analytic_reference(scene: Scene) -> dict[str, Any]:
    """The plane-strain model's rotations at the scene's V̄, α_s, ε/ℓ (MODEL §5.4), degrees.

    At α_s = 0 (no solid surface tension, valid physics) the model has no answer: the summary
    says so (``analytic_reference``) and the figures leave out its lines.
    """
    g = derived_groups(scene)
    return coupled_rotations(g.speed_ratio, g.alpha_s, g.eps_over_ell, g.gamma_ratio)


def run(scene: Scene, rundir, comm, restart: bool = False,
        extra_observables: tuple = ()) -> dict[str, Any]:
    """Run a coupled scene into ``rundir``; `extra_observables` add metrics columns
    (`CoupledSoftWetting`)."""
    g = derived_groups(scene)
    system = CoupledSoftWetting(scene, comm, extra_observables=extra_observables)
    LOG.info("coupled run: V̄ = %.4g, α_s = %.4g, ε/ℓ = %.4g, η/η_s = %.3g, %s", g.speed_ratio,
             g.alpha_s, g.eps_over_ell, g.eta_ratio,
             ", ".join(f"{k} = {v}" for k, v in system.dofs().items()))
    if scene.output.fields_every > 0:
        system.open_writers(rundir)
    try:
        loop = run_time_loop(system, scene, rundir, comm, restart=restart,
                             steady_keys=STEADY_KEYS, log_keys=LOG_KEYS,
                             classify=regime.classifier(scene, regime.SIGNALS))
    finally:
        system.close()
    summary = {**run_summary(scene, "coupled", comm, loop), **system.dofs()}
    # rank 0's clock: the ranks wait for each other in every solve, so their totals agree
    summary["time_breakdown_s"] = time_breakdown(system.timings, loop["loop_seconds"],
                                                 loop["loop_wall_time_s"])
    summary.update(analytic_reference(scene))
    with collective(comm, "classifying the run's regime"):  # docs/regimes.md
        if rundir.is_root:
            summary["regime"] = regime.classify_for_scene(
                read_metrics(rundir.path / "metrics.csv"), scene)
    if scene.output.figures:
        figures = rundir.draw(draw_figures, rundir, summary)
        if figures:
            summary["figures"] = figures
    rundir.write_summary(summary)
    return summary
