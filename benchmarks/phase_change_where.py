"""Where the phase field changes most over a coupled run's first steps (a diagnostic, serial).

Builds the long-run tube (`testing.cases.long_tube`, translating frame following the contact
line) at a given R, meniscus sweep and far meniscus size, takes fixed first steps and prints,
for each, the largest |c^{n+1} − c^n|, where it is (r, z − z_cl in ℓ) and how many nodes change
by more than 0.02. docs/paper_scene.md ("Wide tubes start slowly") quotes its output:

    .venv/bin/python benchmarks/phase_change_where.py --radius 40 --sweep 16 --far 0.15
    .venv/bin/python benchmarks/phase_change_where.py --radius 40 --sweep 16 --far 0.1
"""

from __future__ import annotations

import argparse

import soft_wetting._petsc  # noqa: F401

# isort: split

import numpy as np
from mpi4py import MPI

STEPS = (0.0003, 0.0005, 0.001, 0.002, 0.003, 0.003, 0.003)  # τ: the first steps' sizes


def main(argv: list[str] | None = None) -> None:
    from soft_wetting.config import load_scene
    from soft_wetting.coupling.system import CoupledSoftWetting
    from soft_wetting.errors import SolverError
    from soft_wetting.testing.cases import long_tube

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--radius", type=float, default=40.0, help="R [ℓ]")
    parser.add_argument("--speed", type=float, default=1.5, help="V̄")
    parser.add_argument("--sweep", type=float, default=16.0, help="mesh.meniscus_sweep_deg")
    parser.add_argument("--far", type=float, default=0.1, help="far meniscus size [ℓ]")
    args = parser.parse_args(argv)
    scene = load_scene(overrides=[
        *long_tube("translating", args.speed, 10.0, radius=args.radius),
        "frame.velocity=contact_line", f"mesh.meniscus_sweep_deg={args.sweep!r}",
        f"mesh.interface_far_size_over_ell={args.far!r}", "output.figures=false"])
    system = CoupledSoftWetting(scene, MPI.COMM_WORLD)
    fluid = system.fluid
    owned = fluid.V_c.dofmap.index_map.size_local
    idx = fluid.maps[0][:owned]
    xy = fluid.V_c.tabulate_dof_coordinates()[:owned]
    z_cl = system._contact_line_in_mesh()
    t = 0.0
    print("step | dt [τ] | max |Δc| | at r [ℓ] | at z − z_cl [ℓ] | nodes > 0.02 | their r range")
    for k, dt in enumerate(STEPS):
        try:
            system.try_step(t, dt)
        except SolverError as exc:
            print(f"{k} | {dt:g} | refused: {exc}")
            continue
        change = np.abs(fluid.x.x.array[idx] - fluid.x_old.x.array[idx])
        i = int(np.argmax(change))
        big = change > 0.02
        span = (f"{max(xy[big, 0].min(), 0.0):.3g}–{xy[big, 0].max():.3g}" if big.any() else "—")
        print(f"{k} | {dt:g} | {change[i]:.3f} | {xy[i, 0]:.3g} | {xy[i, 1] - z_cl:.3g} | "
              f"{int(big.sum())} | {span}")
        system.accept()
        t += dt


if __name__ == "__main__":
    main()
