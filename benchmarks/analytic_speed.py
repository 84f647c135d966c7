"""Speed and accuracy of the analytical ridge model (issue 3) for several quadrature settings.

Two tasks, each timed (best of --repeat) on one core:
- curve: the 200-point φ(V) curve, V log-spaced in [0.01, 100], all three rotations;
- profile: 4 speeds (0, 0.3, 1, 3) × 801 points on ξ/ℓ ∈ [−5, 5].
For each setting it prints the wall time, the quadrature's own error estimate (max over the task)
and the actual error against the finest setting, and writes benchmarks/results/analytic_speed.csv.

    .venv/bin/python benchmarks/analytic_speed.py
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from soft_wetting.analytic.quadrature import QuadratureSettings  # noqa: E402
from soft_wetting.analytic.ridge import RidgeParameters, profile_result, rotation_curve  # noqa: E402

SETTINGS = [  # (points per panel, panels per decade, tail tolerance, phase per panel)
    (4, 2, 1e-8, 12.0),
    (6, 3, 1e-10, 8.0),
    (8, 4, 1e-12, 8.0),
    (12, 6, 1e-14, 6.0),
    (16, 6, 1e-16, 6.0),  # the default
    (24, 8, 1e-18, 4.0),  # reference
]
SPEEDS = np.geomspace(1e-2, 1e2, 200)
PROFILE_SPEEDS = [0.0, 0.3, 1.0, 3.0]
XI = np.linspace(-5.0, 5.0, 801)


def best_time(fn, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "analytic_speed.csv"))
    args = ap.parse_args()

    rows = []
    for n, per_decade, tail, phase in SETTINGS:
        q = QuadratureSettings(points_per_panel=n, panels_per_decade=per_decade,
                               tail_tolerance=tail, phase_per_panel=phase)
        p = RidgeParameters(quadrature=q)
        t_curve, curve = best_time(lambda p=p: rotation_curve(SPEEDS, p), args.repeat)
        t_prof, prof = best_time(lambda p=p: profile_result(XI, PROFILE_SPEEDS, p), args.repeat)
        rows.append(dict(points_per_panel=n, panels_per_decade=per_decade, tail_tolerance=tail,
                         phase_per_panel=phase, curve_time_s=t_curve,
                         curve_evaluations=curve.evaluations,
                         curve_error_estimate_rad=float(max(curve.phi_error.max(),
                                                            curve.phi_w_error.max())),
                         profile_time_s=t_prof, profile_evaluations=prof.evaluations,
                         profile_error_estimate=float(prof.error.max()),
                         _curve=np.concatenate([curve.phi, curve.phi_w]), _prof=prof.value))
    ref = rows[-1]
    for r in rows:
        r["curve_actual_error_rad"] = float(np.abs(r.pop("_curve") - ref["_curve"]).max()) \
            if r is not ref else 0.0
        r["profile_actual_error"] = float(np.abs(r.pop("_prof") - ref["_prof"]).max()) \
            if r is not ref else 0.0
    ref.pop("_curve", None)
    ref.pop("_prof", None)

    print("n/panel  panels/dec  tail    | curve: time [s]  est. err [rad]  actual err "
          "| profile: time [s]  est. err [ℓ]  actual err")
    for r in rows:
        tag = "  (default)" if r["points_per_panel"] == 16 else \
            ("  (reference)" if r is ref else "")
        print(f"{r['points_per_panel']:7d}  {r['panels_per_decade']:10d}  "
              f"{r['tail_tolerance']:.0e} | {r['curve_time_s']:14.4f}  "
              f"{r['curve_error_estimate_rad']:14.1e}  {r['curve_actual_error_rad']:10.1e} | "
              f"{r['profile_time_s']:16.4f}  {r['profile_error_estimate']:12.1e}  "
              f"{r['profile_actual_error']:10.1e}{tag}")

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
