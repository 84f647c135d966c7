"""The paper's Figs. 1b–4 drawn from run directories: each function writes a PNG and a CSV of the
data it drew beside it, and returns a `Figure` (paths, notes, the stick-slip range of Fig. 4).

Pure numpy + matplotlib (Agg) over what a run leaves on disk: metrics.csv and scene.toml (the
regime comes from `analysis.regime.analyse_run`, recomputed so every run is judged by the current
rule), summary.json (dofs, ranks, wall time; optional) and ridge_profiles.csv (Fig. 1b only).

Regime colours (`regime_class`): stick-slip red; steady blue when V̄ is at or below the speed of
the analytical tip rotation's maximum at the run's α_s, ε/ℓ, γ/γ_s (V ≈ 0.86 at the paper's
parameters: the branch where the ridge keeps up with the line), steady orange above it ("fast":
the paper's regime where liquid dissipation damps the cycle); unsettled grey. A run without an
analytical model (α_s = 0) is compared with the thick-layer maximum.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from soft_wetting.errors import SceneError
from soft_wetting.io.rundir import read_metrics

MEASURES = ("phi_ridge_tip_deg", "phi_iso_deg", "phi_force_deg")
DEFAULT_MEASURE = "phi_ridge_tip_deg"
LABELS = {"phi_ridge_tip_deg": "ridge-tip rotation φ_tip [deg]",
          "phi_iso_deg": "isoline rotation φ_iso [deg]",
          "phi_force_deg": "force rotation φ_F [deg]"}
COLOURS = {"steady_slow": "tab:blue", "stick_slip": "tab:red", "steady_fast": "tab:orange",
           "unsettled": "0.5"}
CLASS_LABELS = {"steady_slow": "steady (slow)", "stick_slip": "stick-slip",
                "steady_fast": "steady (fast)", "unsettled": "unsettled"}


@dataclass
class Run:
    """What the figures need of one run directory."""

    path: Path
    rows: list[dict[str, float]]
    summary: dict[str, Any]
    regime: dict[str, Any]
    v_bar: float
    alpha_s: float
    eps_over_ell: float
    gamma_ratio: float

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def groups(self) -> tuple[float, float, float]:
        return (self.alpha_s, self.eps_over_ell, self.gamma_ratio)

    def column(self, key: str) -> np.ndarray:
        return np.array([r.get(key, math.nan) for r in self.rows], dtype=float)

    def stat(self, key: str) -> float:
        return _float(self.regime.get(key))


@dataclass
class Figure:
    png: Path
    csv: Path
    notes: list[str] = field(default_factory=list)
    stick_slip_range: tuple[float, float] | None = None  # Fig. 4: the shaded V̄ range
    model_groups: list[tuple[float, float, float]] = field(default_factory=list)  # Fig. 4


def _float(x: Any) -> float:
    """summary.json writes NaN and inf as strings; anything not a number is NaN."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def load_run(path: str | Path) -> Run:
    """Read a run directory; SceneError (exit status 2) naming the path when it is not one."""
    from soft_wetting.analysis.regime import analyse_run
    from soft_wetting.config import derived_groups, load_scene

    path = Path(path)
    for name in ("metrics.csv", "scene.toml"):
        if not (path / name).is_file():
            raise SceneError(f"{path}: not a run directory ({name} missing; expected what "
                             "`soft-wetting run` writes: scene.toml and metrics.csv)")
    summary_path = path / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    g = derived_groups(load_scene(path / "scene.toml"))
    rows = read_metrics(path / "metrics.csv")
    return Run(path, rows, summary, _with_stats(analyse_run(path), rows), g.speed_ratio,
               g.alpha_s, g.eps_over_ell, g.gamma_ratio)


def _with_stats(regime: dict[str, Any], rows: list[dict[str, float]]) -> dict[str, Any]:
    """The regime with min/mean/max of every signal: a record too short for the classifier's
    grid comes without them; Fig. 4 then shows the last half of the record, as `classify` does
    for unsettled records (mean weighted by time, like its window means)."""
    out = dict(regime)
    t = np.array([r.get("t_over_tau", math.nan) for r in rows], dtype=float)
    for key in ("v_cl", *MEASURES):
        if math.isfinite(_float(out.get(f"{key}_mean"))):
            continue
        x = np.array([r.get(key, math.nan) for r in rows], dtype=float)
        ok = np.isfinite(t) & np.isfinite(x)
        if ok.sum() < 2:
            continue
        tk, xk = t[ok], x[ok]
        half = tk >= tk[0] + 0.5 * (tk[-1] - tk[0])
        tk, xk = tk[half], xk[half]
        span = tk[-1] - tk[0]
        mean = float(np.sum(0.5 * (xk[1:] + xk[:-1]) * np.diff(tk)) / span) if span > 0 \
            else float(np.mean(xk))
        out.update({f"{key}_min": float(xk.min()), f"{key}_mean": mean,
                    f"{key}_max": float(xk.max())})
    return out


def load_runs(paths) -> list[Run]:
    """All runs, sorted by V̄ (the order of the legends and of the Fig. 4 table)."""
    runs = [load_run(p) for p in paths]
    if not runs:
        raise SceneError("no run directory given (at least one RUN_DIR is needed)")
    return sorted(runs, key=lambda r: (r.v_bar, r.name))


def _model_params(groups: tuple[float, float, float]):
    from soft_wetting.analytic.ridge import RidgeParameters

    a, e, gr = groups
    if a > 0:
        return RidgeParameters(alpha_s=a, eps_over_ell=e, gamma_ratio=gr)
    return RidgeParameters(eps_over_ell=e, gamma_ratio=gr, thick_layer=True)


@lru_cache(maxsize=32)
def analytic_peak_speed(groups: tuple[float, float, float]) -> float:
    """The V of the analytical tip rotation's maximum (−H′(0)) at (α_s, ε/ℓ, γ/γ_s)."""
    from soft_wetting.analytic.ridge import maximum_rotation

    return maximum_rotation(_model_params(groups), "tip", (1e-2, 1e2))[0]


def regime_class(run: Run) -> str:
    """steady_slow, stick_slip, steady_fast or unsettled: the colour key (module docstring)."""
    regime = run.regime.get("regime")
    if regime == "steady":
        return "steady_fast" if run.v_bar > analytic_peak_speed(run.groups) else "steady_slow"
    return "stick_slip" if regime == "stick_slip" else "unsettled"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, res: Figure, header: list[str], rows) -> Figure:
    """Write a figure's PNG and the CSV of its data (the paths in `res`); return `res`."""
    fig.savefig(res.png, dpi=120)
    plt.close(fig)
    _write_csv(res.csv, header, rows)
    return res


def _write_csv(path: Path, header: list[str], rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow([f"{x:.10g}" if isinstance(x, float) else x for x in row])


def _check_measure(measure: str) -> None:
    if measure not in MEASURES:
        raise SceneError(f"rotation measure {measure!r} is not one of {', '.join(MEASURES)}")


def _label(run: Run) -> str:
    return f"V̄ = {run.v_bar:.3g} ({CLASS_LABELS[regime_class(run)]})"


def _window(run: Run, t: np.ndarray) -> np.ndarray:
    """True inside the regime's settled window (none when the run is not settled)."""
    if run.regime.get("regime") not in ("steady", "stick_slip"):
        return np.zeros(t.shape, dtype=bool)
    a, b = run.stat("window_start_over_tau"), run.stat("window_end_over_tau")
    if not (math.isfinite(a) and math.isfinite(b)):
        return np.zeros(t.shape, dtype=bool)
    return (t >= a - 1e-12) & (t <= b + 1e-12)


def _log_ticks(axis) -> None:
    """A log axis labelled 1-2-5 (1-2-3-5-7 within a decade, powers of ten over more than three
    decades) in plain numbers: matplotlib's
    default labels every minor tick as a×10ⁿ on a range narrower than a decade, and they
    overlap; and its mathtext labels cost seconds to typeset the first time."""
    from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

    axis.axes.set_xscale("log")
    lo, hi = axis.get_view_interval()
    decades = math.log10(hi / lo) if lo > 0 and hi > lo else 1.0
    # 1-2-3-5-7 within a decade, 1-2-5 over up to three, powers of ten beyond (a slip phase's
    # v_cl near zero stretches the axis over five decades and its 1-2-5 labels overlap)
    subs = (1.0, 2.0, 3.0, 5.0, 7.0) if decades < 1 else (1.0, 2.0, 5.0) if decades <= 3 \
        else (1.0,)
    axis.set_major_locator(LogLocator(base=10, subs=subs))
    axis.set_major_formatter(FormatStrFormatter("%.3g"))
    axis.set_minor_formatter(NullFormatter())


def _panels(plt, n: int, height: float = 1.8, cols: int = 1):
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols if cols > 1 else 6.5,
                                                  0.9 + height * rows), squeeze=False,
                             layout="constrained")
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def fig2_phi_vs_position(runs: list[Run], out_dir: str | Path,
                         measure: str = DEFAULT_MEASURE) -> Figure:
    """Fig. 2: φ against the contact-line position z_cl (lab frame, ℓ), one panel per run (their
    travels differ by orders of magnitude), coloured by regime, the settled window bold."""
    _check_measure(measure)
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = _panels(plt, len(runs))
    table, notes = [], []
    for ax, run in zip(axes, runs, strict=True):
        t, z, phi = run.column("t_over_tau"), run.column("z_cl"), run.column(measure)
        ok = np.isfinite(z) & np.isfinite(phi)
        if not ok.any():
            notes.append(f"{run.path}: no finite z_cl and {measure}")
        inside = _window(run, t) & ok
        cls = regime_class(run)
        colour = COLOURS[cls]
        ax.plot(z[ok], phi[ok], color=colour, lw=0.8, alpha=0.35)
        ax.plot(np.where(inside, z, np.nan), np.where(inside, phi, np.nan), color=colour, lw=1.6)
        ax.set_title(f"{run.name}: {_label(run)}", fontsize=8, loc="left")
        ax.set_ylabel("φ [deg]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        table += [(run.name, run.v_bar, cls, ti, zi, pi, int(w))
                  for ti, zi, pi, w in zip(t[ok], z[ok], phi[ok], inside[ok], strict=True)]
    axes[-1].set_xlabel("contact-line position z_cl / ℓ (lab frame)")
    fig.suptitle(f"Fig. 2: {LABELS[measure]} against position (faint: transient)", fontsize=9)
    return _save(plt, fig, Figure(out / "fig2_phi_vs_position.png",
                                  out / "fig2_phi_vs_position.csv", notes),
                 ["run", "V_bar", "regime_class", "t_over_tau", "z_cl_over_ell", measure,
                  "in_settled_window"], table)


def fig3_phase_portraits(runs: list[Run], out_dir: str | Path,
                         measure: str = DEFAULT_MEASURE) -> Figure:
    """Fig. 3: phase portraits φ against v_cl/V̄ (log axis), one panel per run; the transient
    faint, the regime's settled window bold. Rows with v_cl ≤ 0 cannot be drawn on the log
    axis; the returned notes count them."""
    _check_measure(measure)
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = _panels(plt, len(runs), height=2.6, cols=min(3, len(runs)))
    table, notes = [], []
    for ax, run in zip(axes, runs, strict=True):
        t, phi = run.column("t_over_tau"), run.column(measure)
        v = run.column("v_cl") / run.v_bar if run.v_bar > 0 else np.full_like(t, math.nan)
        finite = np.isfinite(v) & np.isfinite(phi)
        ok = finite & (v > 0)
        if (finite & ~ok).any():
            notes.append(f"{run.path}: {int((finite & ~ok).sum())} rows with v_cl ≤ 0 not drawn")
        inside = _window(run, t) & ok
        cls = regime_class(run)
        colour = COLOURS[cls]
        ax.plot(v[ok], phi[ok], color=colour, lw=0.7, alpha=0.45)
        ax.plot(np.where(inside, v, np.nan), np.where(inside, phi, np.nan), color=colour, lw=1.6)
        _log_ticks(ax.xaxis)
        ax.set_title(f"{run.name}\n{_label(run)}", fontsize=7)
        ax.set_xlabel("v_cl / V̄", fontsize=8)
        ax.set_ylabel("φ [deg]", fontsize=8)
        ax.tick_params(labelsize=7, which="both")
        ax.grid(True, which="both", alpha=0.3)
        table += [(run.name, run.v_bar, cls, ti, vi, pi, int(w))
                  for ti, vi, pi, w in zip(t[ok], v[ok], phi[ok], inside[ok], strict=True)]
    fig.suptitle(f"Fig. 3: phase portraits, {LABELS[measure]} (faint: transient)", fontsize=9)
    return _save(plt, fig, Figure(out / "fig3_phase_portraits.png",
                                  out / "fig3_phase_portraits.csv", notes),
                 ["run", "V_bar", "regime_class", "t_over_tau", "v_cl_over_V_bar", measure,
                  "in_settled_window"], table)


SPEED_COLUMNS = (["run", "V_bar", "alpha_s", "eps_over_ell", "regime", "regime_class"]
                 + [f"{m}_{s}" for m in MEASURES for s in ("min", "mean", "max")]
                 + ["v_cl_min", "v_cl_max", "period_over_tau", "cycles", "t_end_over_tau",
                    "loop_wall_time_s", "wall_time_s", "ranks", "fluid_dofs", "solid_dofs"])


def speed_table(runs: list[Run]) -> list[list[Any]]:
    """The rows of the Fig. 4 table (`SPEED_COLUMNS`): the points and what each run cost."""
    rows = []
    for r in runs:
        stats = [r.stat(f"{m}_{s}") for m in MEASURES for s in ("min", "mean", "max")]
        cost = [_float(r.summary.get(k)) for k in ("loop_wall_time_s", "wall_time_s")]
        size = [r.summary.get(k, "") for k in ("ranks", "fluid_dofs", "solid_dofs")]
        rows.append([r.name, r.v_bar, r.alpha_s, r.eps_over_ell, r.regime.get("regime", ""),
                     regime_class(r), *stats, r.stat("v_cl_min"), r.stat("v_cl_max"),
                     r.stat("period_over_tau"), r.regime.get("cycles", ""),
                     r.stat("t_end_over_tau"), *cost, *size])
    return rows


def stick_slip_range(runs: list[Run]) -> tuple[float, float] | None:
    """The smallest and largest V̄ of the stick-slip runs (None when there is none)."""
    speeds = [r.v_bar for r in runs if r.regime.get("regime") == "stick_slip"]
    return (min(speeds), max(speeds)) if speeds else None


def fig4_phi_vs_speed(runs: list[Run], out_dir: str | Path, measure: str = DEFAULT_MEASURE,
                      n_curve: int = 120) -> Figure:
    """Fig. 4: φ_min, φ_mean, φ_max of each run (over its settled window; an unsettled run's
    over the last half of its record, grey) against V̄ (log), with
    the analytical −H′(0) and φ_w per distinct (α_s, ε/ℓ, γ/γ_s), and the V̄ range of the
    stick-slip runs shaded (a single stick-slip speed is drawn as a narrow band around it).
    The CSV is the table of all points (`speed_table`), every rotation measure."""
    from soft_wetting.analytic.ridge import rotation_curve

    _check_measure(measure)
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    speeds = np.array([r.v_bar for r in runs if r.v_bar > 0])
    lo, hi = (speeds.min() / 2, speeds.max() * 2) if speeds.size else (0.05, 60.0)
    v = np.geomspace(lo, hi, n_curve)
    all_groups = sorted({r.groups for r in runs})
    for i, groups in enumerate(all_groups):
        curve = rotation_curve(v, _model_params(groups))
        tag = f" (α_s = {groups[0]:.3g}, ε/ℓ = {groups[1]:.3g}, γ/γ_s = {groups[2]:.3g})"
        ls = ("-", "--", "-.", ":")[i % 4]
        ax.plot(v, np.degrees(curve.phi), color="k", ls=ls, lw=1, label=f"model −H′(0){tag}")
        ax.plot(v, np.degrees(curve.phi_w), color="tab:green", ls=ls, lw=1,
                label=f"model φ_w{tag}")
    shaded = stick_slip_range(runs)
    notes = []
    if shaded is None:
        notes.append("no stick-slip run: nothing shaded")
    else:
        a, b = shaded if shaded[1] > shaded[0] else (shaded[0] / 1.08, shaded[1] * 1.08)
        ax.axvspan(a, b, color="tab:red", alpha=0.12, label="stick-slip runs' V̄ range")
    seen = set()
    for r in runs:
        cls = regime_class(r)
        lo_, mean, hi_ = (r.stat(f"{measure}_{s}") for s in ("min", "mean", "max"))
        first = cls not in seen
        seen.add(cls)
        ax.plot([r.v_bar] * 2, [lo_, hi_], color=COLOURS[cls], lw=0.8)
        ax.plot([r.v_bar], [mean], "o", color=COLOURS[cls], ms=5,
                label=CLASS_LABELS[cls] + " (mean)" if first else None)
        ax.plot([r.v_bar], [lo_], "v", color=COLOURS[cls], ms=4)
        ax.plot([r.v_bar], [hi_], "^", color=COLOURS[cls], ms=4)
    _log_ticks(ax.xaxis)
    ax.set_xlabel("V̄ = v̄ / v_ℓ")
    ax.set_ylabel(LABELS[measure])
    title = f"Fig. 4: min (▼), mean (●), max (▲) over the settled window; {len(runs)} runs"
    ax.set_title(title + ("\nno stick-slip run: nothing shaded" if shaded is None else ""),
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    # below the axes: inside, it hid points (the paper channel's V̄ = 10, the φ_iso maxima)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    fig.tight_layout()
    return _save(plt, fig, Figure(out / "fig4_phi_vs_speed.png", out / "fig4_phi_vs_speed.csv",
                                  notes, shaded, all_groups), SPEED_COLUMNS, speed_table(runs))


def fig1b_ridge_profiles(runs: list[Run], out_dir: str | Path, xi_range=(-6.0, 6.0)) -> Figure:
    """Fig. 1b: the last ridge profile H(ξ) of each run (symbols) against the analytical moving
    ridge `ridge.profile` at its V̄ (lines, same colour). Runs without ridge_profiles.csv are
    skipped with a note; the CSV holds the model at the simulation's ξ for a direct comparison."""
    from soft_wetting.analysis.ridge_profile import last_profile
    from soft_wetting.analytic.ridge import profile

    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.axvspan(xi_range[0], 0.0, color="0.85", alpha=0.4)
    table, notes, drawn = [], [], 0
    line = np.linspace(*xi_range, 241)
    for r in runs:
        prof = last_profile(r.path / "ridge_profiles.csv")
        if prof is None:
            notes.append(f"{r.path}: no ridge_profiles.csv, skipped")
            continue
        t, xi, h = prof
        colour = f"C{drawn % 10}"
        drawn += 1
        sel = (xi >= xi_range[0]) & (xi <= xi_range[1])
        ax.plot(xi[sel], h[sel], "o", ms=3, mfc="none", color=colour,
                label=f"{r.name}: V̄ = {r.v_bar:.3g}, t = {t:.3g} τ")
        if r.alpha_s > 0:
            ax.plot(line, profile(line, r.v_bar, *r.groups), "-", lw=1, color=colour)
            model = profile(xi, r.v_bar, *r.groups)
        else:
            notes.append(f"{r.path}: α_s = 0, no analytical profile")
            model = np.full_like(xi, math.nan)
        table += [(r.name, r.v_bar, t, x, hs, hm) for x, hs, hm in zip(xi, h, model,
                                                                     strict=True)]
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set_xlim(*xi_range)
    ax.set_xlabel("ξ / ℓ = (z − z_cl) / ℓ   (liquid at ξ < 0)")
    ax.set_ylabel("H / ℓ")
    title = "Fig. 1b: ridge profiles, simulation (symbols) and plane-strain model (lines)"
    ax.set_title(title + ("" if drawn else "\nno run has ridge_profiles.csv"), fontsize=9)
    ax.grid(True, alpha=0.3)
    if drawn:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(plt, fig, Figure(out / "fig1b_ridge_profiles.png",
                                  out / "fig1b_ridge_profiles.csv", notes),
                 ["run", "V_bar", "t_over_tau", "xi_over_ell", "H_over_ell",
                  "H_model_over_ell"], table)


FIGURES = {"fig1b": fig1b_ridge_profiles, "fig2": fig2_phi_vs_position,
           "fig3": fig3_phase_portraits, "fig4": fig4_phi_vs_speed}


def parse_args(figure: str, argv: list[str] | None = None, doc: str = ""):
    """The arguments of the `demos/paper/` scripts: RUN_DIR ... --out DIR [--measure M]."""
    import argparse

    parser = argparse.ArgumentParser(description=doc)
    parser.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    parser.add_argument("--out", default="docs/figures/paper", help="output directory")
    if figure != "fig1b":
        parser.add_argument("--measure", choices=MEASURES, default=DEFAULT_MEASURE,
                            help=f"rotation measure (default {DEFAULT_MEASURE})")
    return parser.parse_args(argv)


def make_figure(figure: str, args) -> Figure:
    """Read the runs of `parse_args`'s result and draw `figure` (a key of `FIGURES`)."""
    runs = load_runs(args.run_dirs)
    kwargs = {"measure": args.measure} if figure != "fig1b" else {}
    return FIGURES[figure](runs, args.out, **kwargs)
