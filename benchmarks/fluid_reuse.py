"""The coupled step with the fluid's LU reused across steps against a fresh LU every step.

The coupled tube of `benchmarks/coupling.py` (R = h_s = 5ℓ, L = 20ℓ, the paper's materials; the
standard mesh is 0.06ℓ at the contact line), lab frame, fixed Δt = min(0.02, 0.005/V̄) τ (the
contact line moves ≤ 0.005ℓ a step, the accuracy rule of docs/coupled.md), IQN-ILS defaults.
For each V̄ and each `solver.fluid_factorisation` the run makes `--steps` steps; per step it
records the wall time of the step and of its fluid solves, the factorisations and FGMRES
iterations (the system's `fluid_factorisations`/`fluid_krylov_its` metrics) and the coupling
iterations. The summary is over the steps after `--startup`, and gives the relative difference of
the final fluid state of reuse to that of fresh (the same trajectory to the linear tolerance).
The fluid solve is split by the solver's own timers into assembly and linear solves; the fresh
step's assembly share is the floor of any reuse that assembles the current step's matrix
("assembly floor": its fluid solve cannot drop below that fraction of the fresh one; a
matrix-free Krylov solve would trade the assembly for one residual-sized assembly per iteration).

    .venv/bin/python benchmarks/fluid_reuse.py --speeds 0.1 1 --steps 20
    .venv/bin/python benchmarks/fluid_reuse.py --h-cl 0.12 --speeds 1 --steps 6   # quick
    .venv/bin/python benchmarks/fluid_reuse.py --speeds 0.1 --steps 12 \
        --set solver.fluid_refactor_krylov=8 --tag _bound8

Prints the summary table (rank 0) and writes ``benchmarks/results/fluid_reuse_steps<tag>.csv``
(every step) and ``fluid_reuse<tag>.csv`` (the summary). Wall times come from a shared 2-core
machine: the ratios of one invocation are what to compare.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
MODES = ("fresh", "reuse")


def scene_for(h_cl: float, speed: float, dt: float, mode: str, extra: list[str]):
    from soft_wetting.config import load_scene
    from soft_wetting.testing.cases import QUIET, fixed_step, tube

    return load_scene(overrides=[
        *tube(5.0, 5.0, 20.0, h_cl, wall=0.5, bulk=2.0, refine=1.0),
        f"forcing.speed_ratio={speed!r}", *fixed_step(dt), "time.end_time_over_tau=1.0",
        f"solver.fluid_factorisation={mode}", *QUIET, *extra])


def run(comm, h_cl: float, speed: float, dt: float, mode: str, steps: int, extra: list[str]):
    """Step the coupled system; (per-step rows, the owned entries of the final fluid state, the
    fluid dofs)."""
    from soft_wetting.coupling.system import CoupledSoftWetting
    from soft_wetting.fluid.solver import timer_seconds as fluid_parts

    system = CoupledSoftWetting(scene_for(h_cl, speed, dt, mode, extra), comm)
    rows, t = [], 0.0
    for n in range(1, steps + 1):
        fluid_before, wall = system.timings["fluid solve"], time.perf_counter()
        parts_before = fluid_parts()
        result = system.try_step(t, dt)
        system.accept()
        t += dt
        parts = {k: v - parts_before[k] for k, v in fluid_parts().items()}
        rows.append({"h_cl_over_ell": h_cl, "speed_ratio": speed, "dt_over_tau": dt,
                     "mode": mode, "step": n, "step_s": time.perf_counter() - wall,
                     "fluid_solve_s": system.timings["fluid solve"] - fluid_before, **parts,
                     **{k: result.metrics[k] for k in ("coupling_iterations",
                                                       "fluid_factorisations",
                                                       "fluid_krylov_its")}})
    imap = system.fluid.W.dofmap.index_map
    state = system.fluid.x.x.array[: imap.size_local * system.fluid.W.dofmap.index_map_bs].copy()
    dofs = system.dofs()["fluid_dofs"]
    system.close()
    return rows, state, dofs


def summary(rows: list[dict], startup: int) -> dict:
    kept = [r for r in rows if r["step"] > startup]
    mean = {k: float(np.mean([r[k] for r in kept])) for k in
            ("step_s", "fluid_solve_s", "fluid_assemble_s", "fluid_linear_s",
             "coupling_iterations", "fluid_factorisations", "fluid_krylov_its")}
    return {k: rows[0][k] for k in ("h_cl_over_ell", "speed_ratio", "dt_over_tau", "mode")} | {
        "steps_measured": len(kept), **mean,
        "krylov_its_max": max(r["fluid_krylov_its"] for r in kept)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--h-cl", type=float, default=0.06)
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.1, 1.0])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--startup", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="more scene overrides (e.g. solver.fluid_refactor_krylov=30)")
    parser.add_argument("--tag", default="", help="suffix of the CSV file names")
    args = parser.parse_args()
    comm = MPI.COMM_WORLD
    step_rows, table = [], []
    for speed in args.speeds:
        dt = min(0.02, 0.005 / speed)
        states = {}
        for mode in MODES:
            rows, states[mode], dofs = run(comm, args.h_cl, speed, dt, mode, args.steps,
                                           args.set)
            step_rows += rows
            table.append(summary(rows, args.startup) | {"fluid_dofs": dofs, "ranks": comm.size})
        squares = comm.allreduce(np.array([np.sum((states["reuse"] - states["fresh"]) ** 2),
                                           np.sum(states["fresh"] ** 2)]), op=MPI.SUM)
        table[-1]["state_rel_diff"] = float(np.sqrt(squares[0] / squares[1]))
        table[-1]["step_over_fresh"] = table[-1]["step_s"] / table[-2]["step_s"]
        table[-1]["fluid_over_fresh"] = table[-1]["fluid_solve_s"] / table[-2]["fluid_solve_s"]
        # what a reuse that assembles the current matrix cannot avoid
        table[-1]["assembly_floor"] = table[-2]["fluid_assemble_s"] / table[-2]["fluid_solve_s"]
    if comm.rank != 0:
        return
    RESULTS.mkdir(parents=True, exist_ok=True)
    for name, data in ((f"fluid_reuse_steps{args.tag}.csv", step_rows),
                       (f"fluid_reuse{args.tag}.csv", table)):
        keys = list(dict.fromkeys(k for r in data for k in r))
        with open(RESULTS / name, "w", newline="") as fh:
            writer = csv.DictWriter(fh, keys)
            writer.writeheader()
            writer.writerows(data)
    print("| V̄ | Δt/τ | fluid dofs | mode | coupling its | factorisations/step | FGMRES its/step "
          "(max) | fluid solve [s] | of it: assembly / linear [s] | step [s] | step / fresh | "
          "fluid / fresh (assembly floor) | final state vs fresh |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in table:
        ratio = f"{r['step_over_fresh']:.2f}" if "step_over_fresh" in r else "1"
        diff = f"{r['state_rel_diff']:.1e}" if "state_rel_diff" in r else "-"
        fluid = (f"{r['fluid_over_fresh']:.2f} ({r['assembly_floor']:.2f})"
                 if "fluid_over_fresh" in r else "1")
        print(f"| {r['speed_ratio']:g} | {r['dt_over_tau']:g} | {r['fluid_dofs']} | "
              f"{r['mode']} | {r['coupling_iterations']:.1f} | "
              f"{r['fluid_factorisations']:.2f} | {r['fluid_krylov_its']:.1f} "
              f"({r['krylov_its_max']}) | {r['fluid_solve_s']:.3f} | "
              f"{r['fluid_assemble_s']:.3f} / {r['fluid_linear_s']:.3f} | {r['step_s']:.3f} | "
              f"{ratio} | {fluid} | {diff} |")


if __name__ == "__main__":
    main()
