"""The coupled step with the fluid's forms at the stated cell quadrature against UFL's estimate.

UFL's estimate counts the mixed (c, μ, u, p) state's P1 components at the P2 velocity's
degree, so it integrates the fluid's step at degree 8 (planar) or 9 (axisymmetric), where the
forms' polynomial terms need 4 or 5 (`soft_wetting.fluid.forms.cell_quadrature_degree`). For
each scene this runs the coupled system `--steps` steps at a fixed Δt with each quadrature
("estimated": `cell_quadrature_degree` patched to None, the solver's fallback to UFL's
estimate; "stated", the default), the two alternating `--repeats` times, and records per step
the wall time, the fluid solve and, by the fluid solver's own timers, its assembly and linear
solves; the summary is over the steps after `--startup` of every repeat, with the final fluid
state's relative difference.

    .venv/bin/python benchmarks/fluid_quadrature.py          # the demo tube and the paper channel
    .venv/bin/python benchmarks/fluid_quadrature.py --scenes demos/scenes/demo.toml --steps 6

Prints the table (rank 0) and writes ``benchmarks/results/fluid_quadrature<tag>.csv``. Wall
times come from a shared 2-core machine: compare the two modes of one scene in one invocation.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
SCENES = ("demos/scenes/demo.toml", "demos/scenes/paper_channel.toml")
MODES = ("estimated", "stated")


def run(comm, path: str, mode: str, dt: float, steps: int, extra: list[str]):
    """(per-step rows, the owned entries of the final fluid state, fluid dofs, the degree)."""
    from soft_wetting.config import load_scene
    from soft_wetting.coupling.system import CoupledSoftWetting
    from soft_wetting.fluid import forms
    from soft_wetting.fluid.solver import timer_seconds
    from soft_wetting.testing.cases import QUIET, fixed_step

    scene = load_scene(path, overrides=[*fixed_step(dt), *QUIET, *extra])
    stated = forms.cell_quadrature_degree
    if mode == "estimated":
        forms.cell_quadrature_degree = lambda coeffs: None
    try:
        system = CoupledSoftWetting(scene, comm)
    finally:
        forms.cell_quadrature_degree = stated
    degree = system.fluid.quadrature.get("quadrature_degree", "UFL")
    rows, t = [], 0.0
    for n in range(1, steps + 1):
        before, fluid_before = timer_seconds(), system.timings["fluid solve"]
        wall = time.perf_counter()
        system.try_step(t, dt)
        system.accept()
        t += dt
        rows.append({"scene": Path(path).stem, "mode": mode, "degree": degree, "step": n,
                     "step_s": time.perf_counter() - wall,
                     "fluid_solve_s": system.timings["fluid solve"] - fluid_before,
                     **{k: v - before[k] for k, v in timer_seconds().items()}})
    imap = system.fluid.W.dofmap.index_map
    state = system.fluid.x.x.array[: imap.size_local * system.fluid.W.dofmap.index_map_bs].copy()
    dofs = system.dofs()["fluid_dofs"]
    system.close()
    return rows, state, dofs, degree


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenes", nargs="+", default=list(SCENES))
    parser.add_argument("--dt", type=float, default=0.02, help="fixed Δt/τ")
    parser.add_argument("--steps", type=int, default=12)
    parser.add_argument("--startup", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2, help="runs of each mode, alternating")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--tag", default="", help="suffix of the CSV file name")
    args = parser.parse_args()
    from soft_wetting.sweep.report import write_csv

    comm = MPI.COMM_WORLD
    step_rows, table = [], []
    for path in args.scenes:
        states, kept, degrees = {}, {mode: [] for mode in MODES}, {}
        # the modes alternate (estimated, stated, estimated, …): a machine that warms up or
        # slows down during the invocation favours neither
        for repeat in range(args.repeats):
            for mode in MODES:
                rows, states[mode], dofs, degrees[mode] = run(comm, path, mode, args.dt,
                                                              args.steps, args.set)
                step_rows += [r | {"repeat": repeat} for r in rows]
                kept[mode] += [r for r in rows if r["step"] > args.startup]
        for mode in MODES:
            table.append({"scene": Path(path).stem, "mode": mode, "degree": degrees[mode],
                          "fluid_dofs": dofs, "ranks": comm.size, "dt_over_tau": args.dt,
                          "steps_measured": len(kept[mode]),
                          **{k: float(np.mean([r[k] for r in kept[mode]])) for k in
                             ("step_s", "fluid_solve_s", "fluid_assemble_s",
                              "fluid_linear_s")}})
        squares = comm.allreduce(np.array([np.sum((states["stated"] - states["estimated"]) ** 2),
                                           np.sum(states["estimated"] ** 2)]), op=MPI.SUM)
        stated, estimated = table[-1], table[-2]
        stated["state_rel_diff"] = float(np.sqrt(squares[0] / squares[1]))
        for key in ("step_s", "fluid_solve_s", "fluid_assemble_s"):
            stated[f"{key.removesuffix('_s')}_ratio"] = stated[key] / estimated[key]
    if comm.rank != 0:
        return
    write_csv(step_rows, RESULTS / f"fluid_quadrature_steps{args.tag}.csv")
    write_csv(table, RESULTS / f"fluid_quadrature{args.tag}.csv")
    print("| scene | fluid dofs | quadrature | assembly [s] | fluid solve [s] | step [s] | "
          "stated / estimated: assembly, fluid, step | final state vs estimated |")
    print("|---|---|---|---|---|---|---|---|")
    for r in table:
        ratios = (f"{r['fluid_assemble_ratio']:.2f}, {r['fluid_solve_ratio']:.2f}, "
                  f"{r['step_ratio']:.2f}" if "step_ratio" in r else "1")
        diff = f"{r['state_rel_diff']:.1e}" if "state_rel_diff" in r else "-"
        print(f"| {r['scene']} | {r['fluid_dofs']} | {r['mode']} ({r['degree']}) | "
              f"{r['fluid_assemble_s']:.3f} | {r['fluid_solve_s']:.3f} | {r['step_s']:.3f} | "
              f"{ratios} | {diff} |")


if __name__ == "__main__":
    main()
