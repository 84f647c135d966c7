"""Coupling iterations per step of each acceleration on the demo tube (docs/coupled.md table).

Drives `CoupledSoftWetting` for 12 fixed steps from rest and prints the iterations per step and
their mean over steps 5–12 (after the start-up, while the ridge appears), for each scheme at
(V̄, Δt) = (0.3, 0.05τ) and (1.0, 0.02τ). Usage: python benchmarks/coupling_first_iteration.py
"""

import soft_wetting._petsc  # noqa: F401

from mpi4py import MPI

from soft_wetting.config import load_scene
from soft_wetting.coupling.system import CoupledSoftWetting

SCHEMES = {
    "aitken": ["coupling.scheme=aitken"],
    "iqn_ils reuse 0": ["coupling.scheme=iqn_ils", "coupling.reuse_steps=0",
                        "coupling.quasi_newton_first_iteration=false"],
    "iqn_ils reuse 8, no first-iteration update": [
        "coupling.scheme=iqn_ils", "coupling.reuse_steps=8",
        "coupling.quasi_newton_first_iteration=false"],
    "iqn_ils reuse 2, first-iteration update (default)": ["coupling.scheme=iqn_ils"],
}


def iterations(overrides: list[str], speed: float, dt: float, steps: int = 12) -> list[int]:
    scene = load_scene("demos/scenes/demo.toml", [
        f"forcing.speed_ratio={speed}", "time.end_time_over_tau=1.0", "time.adaptive=false",
        f"time.dt_over_tau={dt}", f"time.dt_max_over_tau={dt}", f"time.dt_min_over_tau={dt / 100}",
        *overrides])
    system = CoupledSoftWetting(scene, MPI.COMM_WORLD)
    its, t = [], 0.0
    for _ in range(steps):
        its.append(int(system.try_step(t, dt).metrics["coupling_iterations"]))
        system.accept()
        t += dt
    system.close()
    return its


if __name__ == "__main__":
    for speed, dt in ((0.3, 0.05), (1.0, 0.02)):
        for name, overrides in SCHEMES.items():
            its = iterations(overrides, speed, dt)
            if MPI.COMM_WORLD.rank == 0:
                print(f"V = {speed:g}  dt = {dt:g}  {name:48s} {its}  "
                      f"mean(5-12) = {sum(its[4:]) / len(its[4:]):.2f}", flush=True)
