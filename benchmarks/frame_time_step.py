"""The time step in the translating frame against the lab frame, on the tiny tube.

    .venv/bin/python benchmarks/frame_time_step.py [--lab]

The tiny tube of `soft_wetting.testing.cases.TINY` (R = h_s = 4ℓ, ε = h = 0.125ℓ), lengthened to
20ℓ with the meniscus at 0.3 L, at V̄ = 1 for 4τ with fixed steps: the translating frame at
Δt = 0.05, 0.025, 0.0125τ, and with `--lab` the lab frame at Δt = 0.005τ (refined along the 4.5ℓ
path; ≈ 10 min). Prints the means over the last τ of v_cl, the rotations and the ridge height
(the table of docs/coupled.md, "The translating frame") and writes
``benchmarks/results/frame_time_step.csv``.
"""

from __future__ import annotations

import csv
import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from soft_wetting.coupling.system import CoupledSoftWetting
from soft_wetting.testing.cases import ELL, tiny_scene

SPEED, END = 1.0, 4.0
KEYS = ("v_cl", "phi_iso_deg", "phi_force_deg", "phi_ridge_tip_deg", "ridge_height_over_ell")
CSV_OUT = Path(__file__).resolve().parent / "results" / "frame_time_step.csv"


def late_means(kind: str, dt: float) -> dict[str, float]:
    extra = ["mesh.refine_travel_over_ell=4.5"] if kind == "lab" else []
    scene = tiny_scene(f"forcing.speed_ratio={SPEED}", f"frame.kind={kind}",
                       f"geometry.length={20 * ELL!r}", "geometry.meniscus_position=0.3",
                       f"time.dt_over_tau={dt}", f"time.dt_max_over_tau={dt}", *extra)
    system = CoupledSoftWetting(scene, MPI.COMM_WORLD)
    t, steps, rows, started = 0.0, 0, [], time.perf_counter()
    while t < END - 1e-9:
        system.try_step(t, dt)
        system.accept()
        t, steps = t + dt, steps + 1
        row = system.observables()  # every step, as the time loop: v_cl is fitted over them
        if t > END - 1.0:
            rows.append(row)
    out = {"frame": kind, "dt_over_tau": dt, "steps": steps,
           "wall_time_s": time.perf_counter() - started}
    out.update({k: float(np.mean([r[k] for r in rows])) for k in KEYS})
    return out


def main() -> None:
    runs = [("translating", 0.05), ("translating", 0.025), ("translating", 0.0125)]
    if "--lab" in sys.argv:
        runs.append(("lab", 0.005))
    results = [late_means(kind, dt) for kind, dt in runs]
    if MPI.COMM_WORLD.rank == 0:
        for r in results:
            print(" | ".join(f"{v:.5g}" if isinstance(v, float) else str(v) for v in r.values()))
        with open(CSV_OUT, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(results[0]))
            writer.writeheader()
            writer.writerows(results)


if __name__ == "__main__":
    main()
