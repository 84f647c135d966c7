"""The coupled run's figures: φ(t) and z_cl(t) with the model's levels, the v–φ phase portrait,
and ridge snapshots against the analytical moving ridge (drawn on rank 0 from metrics.csv)."""

from __future__ import annotations

import csv
import math
from typing import Any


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
