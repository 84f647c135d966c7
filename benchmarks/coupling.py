"""Cost and convergence of the coupled soft-wetting step (issue 6 "Speed").

Drives `CoupledSoftWetting` directly (no run directory) on the paper's materials in a short
R = h_s = 5ℓ, L = 20ℓ tube (the demo scene's geometry), fixed Δt, rel tol 1e-6:

* ``schemes``: for each mesh (cell size at the contact line) and each coupling scheme ×
  predictor, a start-up of `--startup` steps, then `--steps` measured steps: coupling iterations
  (mean, max), the wall time of one step split into fluid solve, wall force (fluid write), solid
  solve, transfer (the interface adapter minus the solid's own read/write), mesh motion and the
  coupler (step minus all of those), the partitioned ideal (the step's first, factorising fluid
  solve + one solid solve) and the ratio step/ideal, the cost of each later (reused) fluid
  solve, dofs and the peak RSS; scheme "default" is the schema's coupling defaults;
* ``reuse``: what one DN iteration would cost if the fluid kept its factorisation within a step
  (the linearised fluid step's Jacobian does not depend on the wall velocity, which enters as
  Dirichlet data only): after a few coupled steps (Aitken, linear predictor) the fluid's own
  matrix assembly, factorisation + solve, a second back-substitution with the same factors and a
  residual-vector assembly are timed separately (through the fluid solver's private PETSc
  objects: a measurement, not a change), and the step is projected as one full fluid solve ×
  (1 + (k − 1) f) + the measured non-fluid parts, f = (vector assembly + back-substitution) /
  (matrix assembly + factorisation + vector assembly) (a ratio: robust to the machine's load);
* ``dt``: plain Dirichlet–Neumann (constant, ω = 1, no predictor; or the `--dt-configs`
  scheme:predictor pairs) at several Δt; the measured contraction per iteration ρ = geometric
  mean of ‖r_{k+1}‖/‖r_k‖ over each step's history, and the first relative residual (what the
  predictor leaves).

    .venv/bin/python benchmarks/coupling.py schemes --h-cl 0.12 0.06
    .venv/bin/python benchmarks/coupling.py schemes --h-cl 0.12 0.06 --schemes default \
        --predictors default --dt 0.02 --steps 8 --startup 4 --tag _default_after
    .venv/bin/mpiexec -n 2 .venv/bin/python benchmarks/coupling.py schemes --h-cl 0.12 0.06 \
        --schemes iqn_ils --predictors linear
    .venv/bin/python benchmarks/coupling.py dt --h-cl 0.12
    .venv/bin/python benchmarks/coupling.py plot      # docs/figures/coupled_coupling.png

Tables are printed (rank 0) and written to ``benchmarks/results/coupling_<mode>_<n>ranks.csv``
(rows are appended per invocation's configurations; the file is rewritten each invocation).
Wall times are measured on a shared 2-core machine: ratios are more robust than seconds.
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
import resource
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


EXTRA_OVERRIDES: list[str] = []  # --set KEY=VALUE, appended to every scene


def scene_for(h_cl: float, scheme: str, predictor: str, dt: float, speed: float,
              max_iterations: int = 30):
    """The benchmark tube; scheme "default" keeps the schema's coupling scheme and predictor."""
    from soft_wetting.config import load_scene
    from soft_wetting.testing.cases import QUIET, fixed_step, tube

    return load_scene(overrides=[
        *tube(5.0, 5.0, 20.0, h_cl, wall=0.5, bulk=2.0, refine=1.0),
        f"forcing.speed_ratio={speed!r}",
        *([] if scheme == "default" else [f"coupling.scheme={scheme}",
                                            f"coupling.predictor={predictor}"]),
        "coupling.rel_tolerance=1e-6", f"coupling.max_iterations={max_iterations}",
        *fixed_step(dt),
        "time.end_time_over_tau=1.0",  # the refined band covers V̄ × 1τ of travel
        *QUIET,
        *EXTRA_OVERRIDES,
    ])


def record_converged(reports: list, coupler) -> None:
    """Append the coupler's `last_report` if its step converged and is not recorded yet (a
    trial step may still fail after the coupling converged, in the mesh or phase checks)."""
    report = coupler.last_report
    if report is not None and report.converged and not (reports and reports[-1] is report):
        reports.append(report)


def contraction(report) -> float:
    """Geometric mean of ‖r_{k+1}‖/‖r_k‖ over one step's residual history (NaN if < 2)."""
    r = np.asarray(report.residual_norms, dtype=float)
    if r.size < 2 or np.any(r <= 0.0):
        return math.nan
    return float(np.exp(np.mean(np.log(r[1:] / r[:-1]))))


def peak_rss_mb(comm) -> float:
    """Peak resident memory of the largest rank, MB (ru_maxrss is in kB on Linux)."""
    local = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return comm.allreduce(local, op=MPI.MAX)


def run_config(comm, h_cl: float, scheme: str, predictor: str, dt: float, speed: float,
               startup: int, steps: int) -> dict:
    """Build the coupled system, step it, and return iterations and the per-part cost."""
    from soft_wetting.coupling.report import time_breakdown
    from soft_wetting.coupling.system import CoupledSoftWetting
    from soft_wetting.errors import SolverError

    t_build = time.perf_counter()
    system = CoupledSoftWetting(scene_for(h_cl, scheme, predictor, dt, speed), comm)
    t_build = time.perf_counter() - t_build
    reports: list = []
    row = {"ranks": comm.size, "h_cl_over_ell": h_cl, "scheme": scheme, "predictor": predictor,
           "dt_over_tau": dt, "speed_ratio": speed, "overrides": " ".join(EXTRA_OVERRIDES),
           **system.dofs(), "build_s": t_build,
           "status": "ok"}
    t = 0.0
    try:
        for n in range(startup + steps):
            if n == startup:
                system.timings.clear()
                reports.clear()
            try:
                system.try_step(t, dt)
            finally:
                record_converged(reports, system.coupler)
            system.accept()
            t += dt
    except SolverError as exc:
        row["status"] = f"failed at step {n + 1}: {type(exc).__name__}"
        logging.getLogger(__name__).warning("%s", exc)
    its = [r.iterations for r in reports]
    # the first fluid solve of each measured step (the one that assembles and factorises)
    first_solves = [r.fluid_solve_seconds[0] for r in reports]
    tm = dict(system.timings)
    n_steps = max(int(tm.get("steps", 0)), 1)
    calls = max(sum(its), 1)
    parts = time_breakdown(tm)
    fluid_solve, solid_solve = parts["fluid solve"], parts["solid solve"]
    wall_force, solid_io, transfer = parts["wall force"], parts["solid io"], parts["transfer"]
    mesh_motion, coupler, step = parts["mesh motion"], parts["coupler"], tm.get("step", 0.0)
    # the partitioned ideal: one full fluid solve (assembly + factorisation, the first of each
    # step; later iterations reuse the factorisation) plus one solid solve
    full_fluid = float(np.mean(first_solves)) if first_solves else fluid_solve / calls
    ideal = full_fluid + solid_solve / calls
    n_first = len(first_solves)
    reused_fluid = ((fluid_solve - sum(first_solves)) / (calls - n_first)
                    if calls > n_first else math.nan)
    rates = [contraction(r) for r in reports]
    first = [r.relative_residuals[0] for r in reports if r.relative_residuals]
    row.update({
        "steps_measured": len(its),
        "iterations_mean": float(np.mean(its)) if its else math.nan,
        "iterations_max": int(max(its)) if its else -1,
        "first_rel_residual_mean": float(np.mean(first)) if first else math.nan,
        "contraction_median": float(np.nanmedian(rates)) if np.any(np.isfinite(rates))
        else math.nan,
        "step_s": step / n_steps, "fluid_solve_s": fluid_solve / n_steps,
        "wall_force_s": wall_force / n_steps, "solid_solve_s": solid_solve / n_steps,
        "solid_io_s": solid_io / n_steps, "transfer_s": transfer / n_steps,
        "mesh_motion_s": mesh_motion / n_steps, "coupler_s": coupler / n_steps,
        "fluid_solve_per_call_s": fluid_solve / calls,
        "solid_solve_per_call_s": solid_solve / calls,
        "fluid_first_solve_s": full_fluid, "fluid_reused_solve_s": reused_fluid,
        "wall_force_per_call_s": wall_force / calls,
        "ideal_s": ideal, "step_over_ideal": (step / n_steps) / ideal if ideal > 0 else math.nan,
        "peak_rss_mb": peak_rss_mb(comm),
    })
    row["residual_histories"] = " | ".join(
        ",".join(f"{x:.2e}" for x in r.relative_residuals) for r in reports)
    system.close()
    del system
    return row


def reuse_estimate(comm, h_cl: float, dt: float, speed: float, startup: int, steps: int,
                   repeats: int = 3) -> dict:
    """Time the parts of one fluid solve and project a step with a reused factorisation."""
    import dolfinx.fem.petsc as fem_petsc
    from petsc4py import PETSc

    from soft_wetting.coupling.system import CoupledSoftWetting

    system = CoupledSoftWetting(scene_for(h_cl, "aitken", "linear", dt, speed), comm)
    reports: list = []
    t = 0.0
    for n in range(startup + steps):
        if n == startup:
            system.timings.clear()
            reports.clear()
        system.try_step(t, dt)
        record_converged(reports, system.coupler)
        system.accept()
        t += dt
    tm = dict(system.timings)
    its = [r.iterations for r in reports]
    k, n_steps = float(np.mean(its)), len(its)
    fluid = system.fluid

    def timed(fn) -> float:
        best = math.inf
        for _ in range(repeats):
            comm.barrier()
            t0 = time.perf_counter()
            fn()
            best = min(best, comm.allreduce(time.perf_counter() - t0, op=MPI.MAX))
        return best

    # the fluid solver's own PETSc objects, through its read-only surfaces (the objects are
    # reassembled in place: a measurement after the run, not a change of it)
    A, b, ksp, dx_vec = fluid.A, fluid.b, fluid.ksp, fluid.correction
    J, F, bcs = fluid.J, fluid.F, fluid.bcs

    def assemble_matrix():
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, J, bcs=bcs)
        A.assemble()

    def assemble_vector():
        with b.localForm() as loc:
            loc.set(0.0)
        fem_petsc.assemble_vector(b, F)
        fem_petsc.apply_lifting(b, [J], bcs=[bcs], x0=[fluid.x.x.petsc_vec], alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(b, bcs, fluid.x.x.petsc_vec, -1.0)

    def factor_and_solve():
        assemble_matrix()  # a changed matrix state forces MUMPS to refactorise
        ksp.setOperators(A)
        ksp.solve(b, dx_vec)

    t_matrix = timed(assemble_matrix)
    t_vector = timed(assemble_vector)
    t_factor = timed(factor_and_solve) - t_matrix
    t_backsub = timed(lambda: ksp.solve(b, dx_vec))
    fluid_full = tm["fluid solve"] / max(sum(its), 1)
    step = tm["step"] / n_steps
    non_fluid = step - tm["fluid solve"] / n_steps
    # the timed parts run after the steps, possibly at another load of the shared machine:
    # project with the measured *fraction* of a fluid solve that a reused iteration costs
    reused_fraction = (t_vector + t_backsub) / (t_matrix + t_factor + t_vector)
    projected = fluid_full * (1.0 + (k - 1.0) * reused_fraction) + non_fluid
    ideal = fluid_full + tm["solid solve"] / max(sum(its), 1)
    row = {"ranks": comm.size, "h_cl_over_ell": h_cl, "dt_over_tau": dt, **system.dofs(),
           "iterations_mean": k, "step_s": step, "fluid_solve_per_call_s": fluid_full,
           "matrix_assembly_s": t_matrix, "factorise_and_solve_s": t_factor,
           "vector_assembly_s": t_vector, "back_substitution_s": t_backsub,
           "non_fluid_per_step_s": non_fluid, "reused_fraction": reused_fraction,
           "ideal_s": ideal,
           "step_over_ideal": step / ideal, "projected_step_s": projected,
           "projected_over_ideal": projected / ideal, "peak_rss_mb": peak_rss_mb(comm)}
    system.close()
    return row


REUSE_COLUMNS = ("ranks", "h_cl_over_ell", "fluid_dofs", "iterations_mean", "step_s",
                 "fluid_solve_per_call_s", "matrix_assembly_s", "factorise_and_solve_s",
                 "vector_assembly_s", "back_substitution_s", "reused_fraction",
                 "non_fluid_per_step_s", "ideal_s",
                 "step_over_ideal", "projected_step_s", "projected_over_ideal")
SCHEME_COLUMNS = ("ranks", "h_cl_over_ell", "fluid_dofs", "solid_dofs", "scheme", "predictor",
                  "iterations_mean", "iterations_max", "contraction_median", "step_s",
                  "fluid_solve_s", "fluid_first_solve_s", "fluid_reused_solve_s",
                  "wall_force_s", "solid_solve_s", "transfer_s", "mesh_motion_s", "coupler_s",
                  "ideal_s", "step_over_ideal", "peak_rss_mb", "status")
DT_COLUMNS = ("ranks", "h_cl_over_ell", "dt_over_tau", "scheme", "predictor",
              "iterations_mean", "iterations_max", "first_rel_residual_mean",
              "contraction_median", "status")


def print_table(rows: list[dict], columns: tuple[str, ...]) -> None:
    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    widths = [max(len(c), *(len(fmt(r.get(c, ""))) for r in rows)) for c in columns]
    print("  ".join(c.rjust(w) for c, w in zip(columns, widths, strict=True)))
    for r in rows:
        print("  ".join(fmt(r.get(c, "")).rjust(w) for c, w in zip(columns, widths, strict=True)))


def write_csv(rows: list[dict], name: str) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / name
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def _read(pattern: str) -> list[dict]:
    rows = []
    for path in sorted(RESULTS.glob(pattern)):
        with open(path) as fh:
            rows += list(csv.DictReader(fh))
    return rows


def plot(figure: Path) -> None:
    """Iterations per scheme, the cost split of a step, and the contraction against Δt."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    schemes = [r for r in _read("coupling_schemes_1ranks*.csv") if r["status"] == "ok"]
    labels = [f"{r['scheme']}{' reuse 0' if 'reuse_steps=0' in r.get('overrides', '') else ''}"
              f"\n{r['predictor']}\nh={float(r['h_cl_over_ell']):g}" for r in schemes]
    x = np.arange(len(schemes))
    axes[0].bar(x, [float(r["iterations_mean"]) for r in schemes], color="C0", label="mean")
    axes[0].plot(x, [float(r["iterations_max"]) for r in schemes], "k_", ms=14, label="max")
    axes[0].axhline(3, color="C3", ls="--", lw=1, label="target 3")
    axes[0].set_xticks(x, labels, fontsize=6)
    axes[0].set_ylabel("DN iterations per step (rel 1e-6)")
    axes[0].legend(fontsize=7)
    parts = (("fluid_solve_s", "fluid solve"), ("wall_force_s", "wall force"),
             ("solid_solve_s", "solid solve"), ("transfer_s", "transfer"),
             ("mesh_motion_s", "mesh motion"), ("coupler_s", "coupler"))
    picked = [r for r in schemes + _read("coupling_schemes_2ranks*.csv")
              if r["predictor"] == "linear" and r["scheme"] in ("aitken", "iqn_ils")]
    x = np.arange(len(picked))
    bottom = np.zeros(len(picked))
    for key, label in parts:
        share = np.array([float(r[key]) / float(r["ideal_s"]) for r in picked])
        axes[1].bar(x, share, bottom=bottom, label=label)
        bottom += share
    axes[1].axhline(1.2, color="C3", ls="--", lw=1, label="target 1.2× ideal")
    axes[1].set_xticks(x, [f"{r['scheme']}\n{r['ranks']} rk\nh={float(r['h_cl_over_ell']):g}"
                           for r in picked], fontsize=6)
    axes[1].set_ylabel("step cost / (1 fluid + 1 solid solve)")
    axes[1].legend(fontsize=6)
    for r_set, marker in ((_read("coupling_dt_1ranks.csv"), "o"),
                          (_read("coupling_dt_1ranks_predictor.csv"), "s")):
        for config in sorted({(r.get("scheme", "constant"), r.get("predictor", "none"))
                              for r in r_set}):
            sel = [r for r in r_set if (r.get("scheme", "constant"),
                                        r.get("predictor", "none")) == config]
            axes[2].loglog([float(r["dt_over_tau"]) for r in sel],
                           [float(r["contraction_median"]) for r in sel], marker=marker,
                           label=f"ρ, {config[0]}/{config[1]}")
            if config[1] == "linear":
                axes[2].loglog([float(r["dt_over_tau"]) for r in sel],
                               [float(r["first_rel_residual_mean"]) for r in sel], ls=":",
                               marker=marker, label=f"first residual, {config[0]}/linear")
    axes[2].axhline(3.7e-4, color="0.5", ls="--", lw=1, label="MODEL §12: 3.7e-4")
    axes[2].set_xlabel("Δt / τ")
    axes[2].set_ylabel("per-iteration contraction ρ")
    axes[2].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(figure, dpi=80)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("mode", choices=("schemes", "dt", "reuse", "plot"))
    parser.add_argument("--h-cl", type=float, nargs="+", default=[0.12, 0.06],
                        help="cell sizes at the contact line [ℓ]")
    parser.add_argument("--schemes", nargs="+", default=["constant", "aitken", "iqn_ils"],
                        help='"default": the schema\'s coupling defaults (scheme, predictor, '
                             'reuse, first-iteration update)')
    parser.add_argument("--predictors", nargs="+", default=["none", "linear"])
    parser.add_argument("--dts", type=float, nargs="+", default=[0.01, 0.02, 0.05, 0.1])
    parser.add_argument("--dt-configs", nargs="+", default=["constant:none"],
                        help="dt mode: scheme:predictor pairs")
    parser.add_argument("--dt", type=float, default=0.05, help="Δt of the schemes mode [τ]")
    parser.add_argument("--speed", type=float, default=1.0, help="V̄ (1: the paper's scene)")
    parser.add_argument("--startup", type=int, default=3)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--tag", default="", help="suffix of the CSV name")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="extra scene override, e.g. coupling.reuse_steps=0")
    args = parser.parse_args(argv)
    EXTRA_OVERRIDES[:] = args.set
    comm = MPI.COMM_WORLD
    logging.basicConfig(level=logging.WARNING)
    rows = []
    if args.mode == "plot":
        if comm.rank == 0:
            figure = ROOT / "docs" / "figures" / "coupled_coupling.png"
            plot(figure)
            print(f"written {figure.relative_to(ROOT)}")
        return
    if args.mode == "schemes":
        for h in args.h_cl:
            for scheme in args.schemes:
                for predictor in args.predictors:
                    rows.append(run_config(comm, h, scheme, predictor, args.dt, args.speed,
                                           args.startup, args.steps))
                    if comm.rank == 0:
                        print_table(rows[-1:], SCHEME_COLUMNS)
        columns = SCHEME_COLUMNS
    elif args.mode == "reuse":
        for h in args.h_cl:
            rows.append(reuse_estimate(comm, h, args.dt, args.speed, args.startup, args.steps))
            if comm.rank == 0:
                print_table(rows[-1:], REUSE_COLUMNS)
        columns = REUSE_COLUMNS
    else:
        for h in args.h_cl:
            for dt in args.dts:
                for config in args.dt_configs:
                    scheme, predictor = config.split(":")
                    rows.append(run_config(comm, h, scheme, predictor, dt, args.speed,
                                           args.startup, args.steps))
                if comm.rank == 0:
                    print_table(rows[-1:], DT_COLUMNS)
        columns = DT_COLUMNS
    if comm.rank == 0:
        print()
        print_table(rows, columns)
        path = write_csv(rows, f"coupling_{args.mode}_{comm.size}ranks{args.tag}.csv")
        print(f"\nwritten {path.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
