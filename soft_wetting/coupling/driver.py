"""The coupled soft-wetting run: `soft-wetting run SCENE` when the physics plan says "coupled".

Builds `CoupledSoftWetting`, hands it to the shared time loop (retries, adaptive Δt, checkpoints,
restart, STOP file, wall-time limit), then draws φ(t), z_cl(t) and the v–φ phase portrait and
writes the summary with the analytical rotations at the run's own V̄, α_s and ε/ℓ.
"""

from __future__ import annotations

import csv
import logging
import math
from typing import Any

from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene
from soft_wetting.coupling.system import CoupledSoftWetting
from soft_wetting.io.timeloop import run_time_loop

LOG = logging.getLogger("soft_wetting")
STEADY_KEYS = ("v_cl", "phi_iso_deg", "ridge_height_over_ell")
LOG_KEYS = ("coupling_iterations", "coupling_residual", "z_cl", "v_cl", "phi_iso_deg",
            "phi_force_deg", "phi_ridge_tip_deg", "ridge_height_over_ell", "mesh_quality")


def analytic_reference(scene: Scene) -> dict[str, Any]:
    """The plane-strain model's rotations at the scene's V̄, α_s, ε/ℓ (MODEL §5.4), degrees.

    At α_s = 0 (no solid surface tension, valid physics) the model has no answer: the summary
    says so (``analytic_reference``) and the figures leave out its lines.
    """
    from soft_wetting.analytic import ridge
    from soft_wetting.solid.driver import analytic_not_applicable

    g = derived_groups(scene)
    why = analytic_not_applicable(g.alpha_s)
    if why:
        return {"analytic_reference": why}
    args = (g.speed_ratio, g.alpha_s, g.eps_over_ell, g.gamma_ratio)
    return {"analytic_phi_tip_deg": math.degrees(float(ridge.rotation(*args))),
            "analytic_phi_w_deg": math.degrees(float(ridge.interface_rotation(*args))),
            "analytic_static_height_over_ell": float(
                ridge.profile([0.0], 0.0, g.alpha_s, g.eps_over_ell, g.gamma_ratio)[0])}


def run(scene: Scene, rundir, comm, restart: bool = False) -> dict[str, Any]:
    g = derived_groups(scene)
    system = CoupledSoftWetting(scene, comm)
    LOG.info("coupled run: V̄ = %.4g, α_s = %.4g, ε/ℓ = %.4g, η/η_s = %.3g, %s", g.speed_ratio,
             g.alpha_s, g.eps_over_ell, g.eta_ratio,
             ", ".join(f"{k} = {v}" for k, v in system.dofs().items()))
    if scene.output.fields_every > 0:
        system.open_writers(rundir)
    try:
        loop = run_time_loop(system, scene, rundir, comm, restart=restart,
                             steady_keys=STEADY_KEYS, log_keys=LOG_KEYS)
    finally:
        system.close()
    summary: dict[str, Any] = {"driver": "coupled", **loop, **system.dofs(),
                               "speed_ratio": g.speed_ratio, "alpha_s": g.alpha_s,
                               "eps_over_ell": g.eps_over_ell, "eta_ratio": g.eta_ratio,
                               "capillary_number": g.capillary_number,
                               "scales": {"ell_m": g.ell, "tau_s": g.tau,
                                          "v_ell_m_per_s": g.v_ell}}
    summary.update(analytic_reference(scene))
    if scene.output.figures:
        figures = rundir.draw(draw_figures, rundir, summary)
        if figures:
            summary["figures"] = figures
    rundir.write_summary(summary)
    return summary


def draw_figures(rundir, summary: dict[str, Any]) -> None:
    """φ(t) with the analytical levels, z_cl(t), and the v–φ phase portrait (log axes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(rundir.path / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    col = {k: [float(r[k]) for r in rows] for k in rows[0]}
    t = col["t_over_tau"]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
    for key, label in (("phi_iso_deg", "isoline φ_iso"), ("phi_force_deg", "force φ_F"),
                       ("phi_ridge_tip_deg", "ridge tip −H′")):
        if key in col:
            ax1.plot(t, col[key], label=label)
    if "analytic_phi_w_deg" in summary:
        ax1.axhline(summary["analytic_phi_w_deg"], color="k", ls="--", lw=0.8,
                    label="analytic φ_w")
        ax1.axhline(summary["analytic_phi_tip_deg"], color="k", ls=":", lw=0.8,
                    label="analytic −H′(0)")
    ax1.set_ylabel("rotation [deg]")
    ax1.legend(fontsize=7)
    ax2.plot(t, col["z_cl"])
    ax2.set_ylabel("z_cl / ℓ")
    ax2.set_xlabel("t / τ")
    fig.tight_layout()
    fig.savefig(rundir.figures_dir / "rotation_and_contact_line.png", dpi=120)
    plt.close(fig)
    _profile_figure(rundir, summary, plt)
    pairs = [(v, p) for v, p in zip(col["v_cl"], col["phi_iso_deg"], strict=True)
             if v > 0 and p > 0 and math.isfinite(v) and math.isfinite(p)]
    if pairs:
        fig, ax = plt.subplots(figsize=(4.5, 4))
        ax.loglog([v for v, _ in pairs], [p for _, p in pairs], ".-", ms=3)
        from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

        for axis in (ax.xaxis, ax.yaxis):  # ranges narrower than a decade: label 1-2-5 ticks
            axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            axis.set_major_formatter(FormatStrFormatter("%.3g"))
            axis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("v_cl / v_ℓ")
        ax.set_ylabel("φ_iso [deg]")
        ax.set_title("phase portrait (paper Fig. 3)")
        fig.tight_layout()
        fig.savefig(rundir.figures_dir / "phase_portrait.png", dpi=120)
        plt.close(fig)


def _profile_figure(rundir, summary: dict[str, Any], plt) -> None:
    """Ridge snapshots around the contact line against the analytical moving ridge."""
    path = rundir.path / "ridge_profiles.csv"
    if not path.exists():
        return
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    import numpy as np

    from soft_wetting.analytic import ridge

    times = sorted({float(r["t_over_tau"]) for r in rows})
    fig, ax = plt.subplots(figsize=(6, 4))
    for t in sorted(set(times[:: max(1, len(times) // 6)]) | {times[-1]}):
        sel = [r for r in rows if float(r["t_over_tau"]) == t]
        xi = np.array([float(r["z_minus_z_cl_over_ell"]) for r in sel])
        ax.plot(xi, [float(r["H_over_ell"]) for r in sel], lw=1, label=f"t = {t:.2f} τ")
    xi = np.linspace(-6, 6, 241)
    if "analytic_reference" not in summary:  # α_s = 0: no plane-strain model to compare with
        ax.plot(xi, ridge.profile(xi, summary["speed_ratio"], summary["alpha_s"],
                                  summary["eps_over_ell"]), "k--", lw=1,
                label=f"plane-strain model, V = {summary['speed_ratio']:.3g}")
    ax.set_xlim(-6, 6)
    ax.set_xlabel("(z − z_cl) / ℓ   (liquid at < 0)")
    ax.set_ylabel("H / ℓ")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(rundir.figures_dir / "ridge_profiles.png", dpi=120)
    plt.close(fig)
