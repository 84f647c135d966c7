"""Print what `make demo` produced: each run's final observables beside the analytical model.

Usage: python demos/summarize.py RESULTS_DIR
"""

import json
import sys
from pathlib import Path


def main(root: str) -> int:
    runs = sorted(Path(root).glob("*/summary.json"))
    if not runs:
        print(f"no run summaries under {root}", file=sys.stderr)
        return 1
    for path in runs:
        s = json.loads(path.read_text())
        final = s.get("final", {})
        print(f"\nrun {path.parent}  ({s.get('driver', '?')}, {s.get('status', '?')}, "
              f"{s.get('steps', '?')} steps, {s.get('ranks', '?')} ranks, "
              f"{s.get('wall_time_s', float('nan')):.0f} s)")
        if "analytic_phi_w_deg" in s:
            print(f"  V̄ = {s['speed_ratio']:.3g}, α_s = {s['alpha_s']:.3g}, "
                  f"ε/ℓ = {s['eps_over_ell']:.3g}; t = {s['t_over_tau']:.3g} τ")
            rows = [("isoline rotation φ_iso [deg]", final.get("phi_iso_deg"),
                     s["analytic_phi_w_deg"], "φ_w"),
                    ("force rotation φ_F [deg]", final.get("phi_force_deg"),
                     s["analytic_phi_w_deg"], "φ_w"),
                    ("ridge-tip rotation [deg]", final.get("phi_ridge_tip_deg"),
                     s["analytic_phi_tip_deg"], "−H′(0)"),
                    ("ridge height / ℓ", final.get("ridge_height_over_ell"),
                     s["analytic_static_height_over_ell"], "static H(0)")]
            regime = s.get("regime", {})
            if regime:
                print(f"  motion: {regime.get('regime', '?')} ({regime.get('reason', '')})")
            for label, sim, ana, name in rows:
                if sim is not None:
                    print(f"  {label:30s} {sim:9.4f}   plane-strain model {name}: {ana:.4f}"
                          f"   ({100 * (sim / ana - 1):+.0f} %)")
            if path.parent.name.startswith("demo-"):  # the make-demo scene (its name)
                print("  The model is the plane-strain limit (R ≫ h_s, a fine mesh, a long tube); "
                      "the offsets above\n  are the demo tube's: R = h_s = 5ℓ, 0.12ℓ ≈ ε at the "
                      "contact line, clamped ends 10ℓ from\n  the meniscus. The validation scene "
                      "(R = 10ℓ, 0.1ℓ, 30ℓ tube) is within 6.2 % at V̄ = 0.3\n  "
                      "(docs/coupled.md, 'Rung 1 with the reference-normal load').")
        figures = sorted((path.parent / "figures").glob("*.png"))
        for fig in figures:
            print(f"  figure: {fig}")
    analytic = Path(root) / "analytic"
    for fig in sorted(analytic.glob("*.png")):
        print(f"analytic figure: {fig}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1] if len(sys.argv) > 1 else "results/demo"))
