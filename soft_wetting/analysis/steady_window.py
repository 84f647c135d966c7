"""Late-time means of a coupled run's metrics against the plane-strain model (MODEL §5.4, §8).

A run is "steady" over its last window of τ; the spread (min, max) and the drift of φ_iso over
that window say how steady. Rows after the phase field first overshot are dropped: from there
the meniscus has left its refined band (MODEL §12 resolution) and the numbers mean nothing.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from soft_wetting.io.rundir import read_metrics

OBSERVABLES = ("phi_iso_deg", "phi_force_deg", "phi_ridge_tip_deg", "ridge_height_over_ell",
               "ridge_lag_over_ell", "coupling_iterations", "wall_dz_at_cl_over_ell",
               "phi_ridge_tip_material_deg", "ridge_lag_material_over_ell", "v_cl")


def finite_stats(values: list[float]) -> tuple[float, float, float]:
    """Mean, min, max of the finite values (NaN for all three if there are none)."""
    v = [x for x in values if math.isfinite(x)]
    if not v:
        return math.nan, math.nan, math.nan
    return sum(v) / len(v), min(v), max(v)


def first_overshoot(rows: list[dict[str, float]]) -> int | None:
    """Index of the first row where |c| > 1.2 or c jumped by > 2 in one step, else None."""
    for i, r in enumerate(rows):
        if r["c_min"] < -1.2 or r["c_max"] > 1.2 or r["max_phase_change"] > 2.0:
            return i
    return None


def late_window(rows: list[dict[str, float]], window: float) -> list[dict[str, float]]:
    """The rows within ``window`` τ of the last one."""
    t_end = rows[-1]["t_over_tau"]
    return [r for r in rows if r["t_over_tau"] >= t_end - window]


def mean_speed(late: list[dict[str, float]]) -> float:
    """The mean contact-line speed over the rows, from z_cl (v_cl is noisy: cell hopping)."""
    return (late[-1]["z_cl"] - late[0]["z_cl"]) / max(late[-1]["t_over_tau"]
                                                      - late[0]["t_over_tau"], 1e-12)


def drift(values: list[float]) -> float:
    """Mean of the last third minus mean of the first third: is the motion steady?"""
    third = max(1, len(values) // 3)
    return finite_stats(values[-third:])[0] - finite_stats(values[:third])[0]


def relative(value: float, ref: float) -> float:
    """value / ref − 1, NaN where the reference is not positive (V̄ = 0: no relative error)."""
    return value / ref - 1.0 if ref > 0.0 else math.nan


def analyse_run(run: Path, window: float) -> dict[str, float]:
    """Late-time means of one run directory against the model at the run's own α_s, ε/ℓ."""
    from soft_wetting.analytic import ridge
    from soft_wetting.config import load_scene
    from soft_wetting.config.scales import derived_groups

    g = derived_groups(load_scene(run / "scene.toml"))
    summary = {"alpha_s": g.alpha_s, "eps_over_ell": g.eps_over_ell, "speed_ratio": g.speed_ratio}
    if (run / "summary.json").exists():
        summary.update(json.loads((run / "summary.json").read_text()))
    rows = read_metrics(run / "metrics.csv")
    bad = first_overshoot(rows)
    truncated = bad is not None
    t_cut = rows[bad]["t_over_tau"] if truncated else math.nan
    if truncated:
        rows = rows[:bad]
    t_end = rows[-1]["t_over_tau"]
    late = late_window(rows, window)
    alpha_s, eps, speed = summary["alpha_s"], summary["eps_over_ell"], summary["speed_ratio"]
    v_mean = mean_speed(late)
    out: dict[str, float] = {
        "run": run.name, "V_bar": speed, "alpha_s": alpha_s, "eps_over_ell": eps,
        "fluid_dofs": summary.get("fluid_dofs"), "solid_dofs": summary.get("solid_dofs"),
        "t_end_over_tau": t_end, "window_over_tau": window, "steps": summary.get("steps"),
        "wall_time_s": summary.get("loop_wall_time_s"), "V_measured": v_mean,
        "status": summary.get("status", "failed" if truncated else "running")
        + (f" (rows before the phase-field overshoot at t = {t_cut:.2f}τ)" if truncated else ""),
    }
    for key in OBSERVABLES:
        mean, lo, hi = finite_stats([r.get(key, math.nan) for r in late])
        out[f"{key}_mean"], out[f"{key}_min"], out[f"{key}_max"] = mean, lo, hi
    out["phi_iso_drift_deg"] = drift([r["phi_iso_deg"] for r in late])
    for label, V in (("Vbar", speed), ("Vmeas", max(v_mean, 0.0))):  # the model needs V ≥ 0
        out[f"phi_w_deg_at_{label}"] = math.degrees(float(ridge.interface_rotation(
            V, alpha_s, eps)))
        out[f"phi_tip_deg_at_{label}"] = math.degrees(float(ridge.rotation(V, alpha_s, eps)))
    ref_w, ref_tip = out["phi_w_deg_at_Vbar"], out["phi_tip_deg_at_Vbar"]
    out["err_iso_vs_phi_w"] = relative(out["phi_iso_deg_mean"], ref_w)
    out["err_force_vs_phi_w"] = relative(out["phi_force_deg_mean"], ref_w)
    out["err_tip_vs_H0"] = relative(out["phi_ridge_tip_deg_mean"], ref_tip)
    out["err_tip_material_vs_H0"] = relative(out["phi_ridge_tip_material_deg_mean"], ref_tip)
    out["err_iso_vs_phi_w_at_Vmeas"] = relative(out["phi_iso_deg_mean"],
                                                out["phi_w_deg_at_Vmeas"])
    out["err_tip_material_vs_H0_at_Vmeas"] = relative(out["phi_ridge_tip_material_deg_mean"],
                                                      out["phi_tip_deg_at_Vmeas"])
    xi = np.linspace(-1.0, 1.0, 2001)
    H_model = np.asarray(ridge.profile(xi, speed, alpha_s, eps, 1.0))
    out["ridge_height_model"] = float(H_model.max())
    out["ridge_lag_model"] = float(xi[np.argmax(H_model)])
    out["static_height_analytic"] = float(ridge.profile([0.0], 0.0, alpha_s, eps, 1.0)[0])
    return out
