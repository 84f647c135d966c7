"""`soft-wetting analytic {curve,profile}`: the analytical φ(V) curve and ridge profiles as CSV+PNG.

Defaults are the paper's parameters (α_s = 0.038, ε/ℓ = 0.125, γ/γ_s = 1); `--scene SCENE` takes
them from a scene file; explicit flags override both.
"""

from __future__ import annotations

import argparse
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from soft_wetting.analytic.ridge import (
    PAPER_ALPHA_S,
    PAPER_EPS_OVER_ELL,
    TRACTION_KINDS,
    RidgeParameters,
    maximum_rotation,
    profile_result,
    rotation_curve,
)
from soft_wetting.reporting import LOG

DEFAULT_OUT = "results/analytic"
DEFAULT_SPEEDS = "0,0.3,1,3"


@dataclass(frozen=True, slots=True)
class Groups:
    alpha_s: float
    eps_over_ell: float
    gamma_ratio: float


def groups_from_scene(path: str) -> Groups:
    """α_s, ε/ℓ and γ/γ_s of a scene file (via soft_wetting.config)."""
    from soft_wetting.config import derived_groups, load_scene

    g = derived_groups(load_scene(path))
    return Groups(g.alpha_s, g.eps_over_ell, g.gamma_ratio)


def _groups(args: argparse.Namespace) -> Groups:
    base = (groups_from_scene(args.scene) if args.scene
            else Groups(PAPER_ALPHA_S, PAPER_EPS_OVER_ELL, 1.0))
    return Groups(args.alpha_s if args.alpha_s is not None else base.alpha_s,
                  args.eps_over_ell if args.eps_over_ell is not None else base.eps_over_ell,
                  args.gamma_ratio if args.gamma_ratio is not None else base.gamma_ratio)


def _params(groups: Groups, traction: str = "phase_field", thick_layer: bool = False
            ) -> RidgeParameters:
    return RidgeParameters(alpha_s=groups.alpha_s, eps_over_ell=groups.eps_over_ell,
                           gamma_ratio=groups.gamma_ratio, kind=traction,
                           thick_layer=thick_layer)


def _title(p: RidgeParameters, tex: bool = False) -> str:
    a, e, g = (r"$\alpha_s$", r"$\varepsilon/\ell$", r"$\gamma/\gamma_s$") if tex \
        else ("α_s", "ε/ℓ", "γ/γ_s")
    layer = "thick layer" if p.thick_layer else f"{a} = {p.alpha_s:.4g}"
    kind = "" if p.kind == "phase_field" else f", {p.kind} traction"
    return f"{layer}, {e} = {p.eps_over_ell:.4g}, {g} = {p.gamma_ratio:.4g}{kind}"


def write_curve(params: RidgeParameters, v_min: float, v_max: float, n: int, out_dir: Path
                ) -> dict:
    """Write phi_curve.csv and phi_curve.png; return V_max and φ_max of both rotations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not 0.0 < v_min < v_max or n < 2:
        raise ValueError("need 0 < v_min < v_max and n ≥ 2")
    out_dir.mkdir(parents=True, exist_ok=True)
    speeds = np.geomspace(v_min, v_max, n)
    curve = rotation_curve(speeds, params)
    csv_path = out_dir / "phi_curve.csv"
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["V", "phi_rad", "phi_exact_rad", "phi_w_rad"])
        for row in zip(curve.V, curve.phi, curve.phi_exact, curve.phi_w, strict=True):
            w.writerow([f"{x:.10g}" for x in row])

    summary: dict = {"curve_csv": str(csv_path),
                     "max_quadrature_error_rad": float(max(curve.phi_error.max(),
                                                           curve.phi_w_error.max()))}
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    ax.semilogx(curve.V, np.degrees(curve.phi), "k-", label=r"tip $-H'(0)$")
    ax.semilogx(curve.V, np.degrees(curve.phi_exact), "k:", label=r"tip, $\arctan(-H'(0))$")
    ax.semilogx(curve.V, np.degrees(curve.phi_w), "C0-", label=r"interface $\phi_w$")
    for which, style, key in (("tip", "ko", "tip"), ("interface", "C0o", "interface")):
        try:
            v_peak, phi_peak = maximum_rotation(params, which, (v_min, v_max))
        except ValueError:
            LOG.warning("the %s rotation has no interior maximum in [%g, %g]", which, v_min, v_max)
            continue
        ax.plot([v_peak], [math.degrees(phi_peak)], style)
        ax.annotate(f"max {math.degrees(phi_peak):.2f}° at V = {v_peak:.3f}",
                    (v_peak, math.degrees(phi_peak)), textcoords="offset points",
                    xytext=(8, 4 if key == "tip" else -12), fontsize=8)
        summary[f"V_max_{key}"] = v_peak
        summary[f"phi_max_{key}_deg"] = math.degrees(phi_peak)
    ax.set_xlabel(r"$V = v/v_\ell$")
    ax.set_ylabel(r"rotation $\phi$ [deg]")
    ax.set_title(_title(params, tex=True), fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    png_path = out_dir / "phi_curve.png"
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    summary["curve_png"] = str(png_path)
    return summary


def write_profiles(params: RidgeParameters, speeds: list[float], xi_min: float, xi_max: float,
                   n: int, out_dir: Path) -> dict:
    """Write profiles.csv (long format) and profiles.png; return H(0) per speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not xi_min < xi_max or n < 2 or not speeds:
        raise ValueError("need xi_min < xi_max, n ≥ 2 and at least one speed")
    out_dir.mkdir(parents=True, exist_ok=True)
    xi = np.linspace(xi_min, xi_max, n)
    res = profile_result(xi, speeds, params)
    csv_path = out_dir / "profiles.csv"
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["V", "xi_over_ell", "H_over_ell"])
        for v, row in zip(speeds, res.value, strict=True):
            for x, h in zip(xi, row, strict=True):
                w.writerow([f"{v:.10g}", f"{x:.10g}", f"{h:.10g}"])

    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    ax.axvspan(xi_min, 0.0, color="0.85", alpha=0.4, label="liquid")
    for i, (v, row) in enumerate(zip(speeds, res.value, strict=True)):
        ax.plot(xi, row, color=f"C{i}", label=f"V = {v:g}")
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set_xlabel(r"$\xi/\ell$ (contact line at 0, moving toward $+\xi$)")
    ax.set_ylabel(r"$H/\ell$")
    suffix = " (H − H(0))" if params.thick_layer else ""
    ax.set_title(_title(params, tex=True) + suffix, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    png_path = out_dir / "profiles.png"
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    i0 = int(np.argmin(np.abs(xi)))
    return {"profiles_csv": str(csv_path), "profiles_png": str(png_path),
            "H0_over_ell": {float(v): float(row[i0]) for v, row in zip(speeds, res.value,
                                                                       strict=True)},
            "max_quadrature_error": float(res.error.max())}


def demo_outputs(alpha_s: float, eps_over_ell: float, gamma_ratio: float,
                 out_dir: str | Path) -> dict:
    """Write the φ(V) curve and the profiles at V = 0, 0.3, 1, 3 for `make demo`.

    Returns {"V_max", "phi_max_deg" (tip rotation −H′(0)), "V_max_w", "phi_w_max_deg",
    "H0_static_over_ell", "files"}.
    """
    out = Path(out_dir)
    p = _params(Groups(alpha_s, eps_over_ell, gamma_ratio))
    c = write_curve(p, 1e-2, 1e2, 200, out)
    speeds = [float(s) for s in DEFAULT_SPEEDS.split(",")]
    pr = write_profiles(p, speeds, -5.0, 5.0, 801, out)
    return {"V_max": c.get("V_max_tip"), "phi_max_deg": c.get("phi_max_tip_deg"),
            "V_max_w": c.get("V_max_interface"), "phi_w_max_deg": c.get("phi_max_interface_deg"),
            "H0_static_over_ell": pr["H0_over_ell"][0.0],
            "files": [c["curve_csv"], c["curve_png"], pr["profiles_csv"], pr["profiles_png"]]}


def run_curve(args: argparse.Namespace) -> int:
    params = _params(_groups(args), args.traction, args.thick_layer)
    s = write_curve(params, args.v_min, args.v_max, args.n, Path(args.out))
    print(f"wrote {s['curve_csv']} and {s['curve_png']} ({_title(params)})")
    for key, name in (("tip", "tip rotation -H'(0)"), ("interface", "interface rotation phi_w")):
        if f"V_max_{key}" in s:
            print(f"max of {name}: {s[f'phi_max_{key}_deg']:.3f} deg "
                  f"at V = {s[f'V_max_{key}']:.4f}")
        else:
            print(f"{name}: no interior maximum in [{args.v_min:g}, {args.v_max:g}]")
    print(f"largest quadrature error estimate: {s['max_quadrature_error_rad']:.1e} rad")
    return 0


def _speeds(text: str) -> list[float]:
    try:
        speeds = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        msg = f"--V expects comma-separated numbers, got {text!r}"
        raise argparse.ArgumentTypeError(msg) from None
    if not speeds or any(not math.isfinite(v) or v < 0.0 for v in speeds):
        raise argparse.ArgumentTypeError("--V needs at least one finite speed ≥ 0")
    return speeds


def run_profile(args: argparse.Namespace) -> int:
    params = _params(_groups(args), args.traction, args.thick_layer)
    s = write_profiles(params, args.V, args.xi_min, args.xi_max, args.n, Path(args.out))
    print(f"wrote {s['profiles_csv']} and {s['profiles_png']} ({_title(params)})")
    for v, h0 in s["H0_over_ell"].items():
        print(f"V = {v:g}: H(0)/ell = {h0:.5f}")
    print(f"largest quadrature error estimate: {s['max_quadrature_error']:.1e} ell")
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", metavar="SCENE", help="take α_s, ε/ℓ, γ/γ_s from this scene file")
    p.add_argument("--alpha-s", type=float, help=f"γ_s/(G0 h_s) (default {PAPER_ALPHA_S})")
    p.add_argument("--eps-over-ell", type=float,
                   help=f"interface width ε/ℓ (default {PAPER_EPS_OVER_ELL})")
    p.add_argument("--gamma-ratio", type=float, help="γ/γ_s (default 1)")
    p.add_argument("--traction", choices=TRACTION_KINDS, default="phase_field",
                   help="traction profile (default: phase_field, MODEL §5.1)")
    p.add_argument("--thick-layer", action="store_true", help="half space: K ≡ 1")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output directory (default {DEFAULT_OUT})")


def register(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add `analytic curve` and `analytic profile` to the top-level subparsers."""
    parser = subparsers.add_parser("analytic", help="analytical ridge model (MODEL §5)",
                                   description=__doc__)
    sub = parser.add_subparsers(dest="analytic_command", required=True)

    curve = sub.add_parser("curve", help="rotation φ(V): phi_curve.csv and phi_curve.png")
    _common(curve)
    curve.add_argument("--v-min", type=float, default=1e-2, help="smallest V (default 0.01)")
    curve.add_argument("--v-max", type=float, default=1e2, help="largest V (default 100)")
    curve.add_argument("--n", type=int, default=200, help="log-spaced speeds (default 200)")
    curve.set_defaults(func=run_curve)

    prof = sub.add_parser("profile", help="ridge profiles H(ξ): profiles.csv and profiles.png")
    _common(prof)
    prof.add_argument("--V", type=_speeds, default=_speeds(DEFAULT_SPEEDS),
                      help=f"comma-separated speeds V = v/v_ℓ (default {DEFAULT_SPEEDS})")
    prof.add_argument("--xi-min", type=float, default=-5.0, help="ξ/ℓ start (default −5)")
    prof.add_argument("--xi-max", type=float, default=5.0, help="ξ/ℓ end (default 5)")
    prof.add_argument("--n", type=int, default=801, help="points in ξ (default 801)")
    prof.set_defaults(func=run_profile)
    return parser
