"""VALIDATION "Coupled soft wetting" rung 1: steady braking at V̄ = 0.1 and 0.3 against MODEL §5.4.

Sub-commands (each has --help):

    .venv/bin/python benchmarks/coupled_validation.py run --speed 0.3 [--end 6 --wall 1200]
    .venv/bin/python benchmarks/coupled_validation.py analyse [--plot PATTERN ...]
    .venv/bin/python benchmarks/coupled_validation.py state|continue|freeze RUN   # probes of a run
    .venv/bin/python benchmarks/coupled_validation.py solid RUN ...   # the solid alone, ideal load
    .venv/bin/python benchmarks/coupled_validation.py load RUN ... --name N  # the model, run's load
    .venv/bin/python benchmarks/coupled_validation.py meniscus RUN ... --name N  # Laplace on axis

`run` drives one coupled run (`soft_wetting.run.run_scene`) into
``results/coupled_validation/`` (untracked: fields and checkpoints are large). `analyse` reads
every run there, averages the observables over the last `--window` τ of each run (the "steady"
part, with its spread), compares them with the plane-strain model at the run's own α_s and ε/ℓ
(φ_iso and φ_F with φ_w, the ridge-tip slope with −H'(0), MODEL §5.4, §8; both at the measured
mean contact-line speed and at the imposed V̄), prints a table, writes
``benchmarks/results/coupled_validation.csv`` and draws ``docs/figures/coupled_validation_*.png``.

The geometry approaches the plane-strain model (R ≫ h_s) as far as two shared cores allow:
R = 15ℓ, h_s = 5ℓ (α_s = h_s ... see `derived_groups`), L = 30ℓ with the meniscus in the middle,
so it stays ≥ 2 h_s from both ends; 0.1ℓ cells within 3ℓ of the initial contact line.

The analysis itself (load moments, force-weighted slope, isoline profile, ridge profile, the
solid alone, late-time means) is `soft_wetting.analysis`; this script parses arguments, calls it
and prints tables.
"""

from __future__ import annotations

import argparse
import csv
import fnmatch
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "results" / "coupled_validation"
CSV_OUT = ROOT / "benchmarks" / "results" / "coupled_validation.csv"
FIGURES = ROOT / "docs" / "figures"


def scene_overrides(speed: float, end: float, wall: float, radius: float, thickness: float,
                    length: float, h_cl: float, dt: float, fields_every: int = 0) -> list[str]:
    """The validation scene: the paper's materials (the defaults) in a wide, long tube."""
    from soft_wetting.testing.cases import fixed_step, tube

    return [
        f'name="validation_v{speed:g}"', f'output.run_id="v{speed:g}_R{radius:g}_h{h_cl:g}"',
        *tube(radius, thickness, length, h_cl, wall=0.3, bulk=2.0, refine=3.0),
        f"forcing.speed_ratio={speed!r}", f"time.end_time_over_tau={end!r}", *fixed_step(dt),
        f"time.wall_time_limit={wall!r}",
        f"output.fields_every={fields_every}", "output.checkpoint_every=20",
        "output.figures=true",
    ]


def cmd_run(args: argparse.Namespace) -> None:
    import logging

    from mpi4py import MPI

    from soft_wetting.config import load_scene
    from soft_wetting.run import run_scene

    # one log under mpiexec: the other ranks report warnings only
    logging.basicConfig(level=logging.INFO if MPI.COMM_WORLD.rank == 0 else logging.WARNING,
                        format="%(asctime)s %(message)s")
    overrides = scene_overrides(args.speed, args.end, args.wall, args.radius, args.thickness,
                                args.length, args.h_cl, args.dt, args.fields_every)
    if args.band is not None:
        overrides += [f"mesh.interface_band_over_ell={args.band!r}",
                      f"mesh.interface_size_over_ell={args.interface_size!r}",
                      f'output.run_id="v{args.speed:g}_R{args.radius:g}_h{args.h_cl:g}'
                      f'_band{args.band:g}{args.suffix}"']
    elif args.suffix:
        overrides.append(f'output.run_id="v{args.speed:g}_R{args.radius:g}_h{args.h_cl:g}'
                         f'{args.suffix}"')
    scene = load_scene(overrides=overrides + args.extra)
    from soft_wetting.analysis.material_frame import material_frame

    metrics = RUNS / scene.output.run_id / "metrics.csv"
    # a restart keeps the columns of the file it continues
    extra = () if (args.restart and metrics.exists() and "wall_dz_at_cl_over_ell" not in
                   metrics.read_text().split("\n", 1)[0]) else (material_frame,)
    summary = run_scene(scene, out=RUNS, restart=args.restart,
                        driver_options={"extra_observables": extra})
    print(json.dumps({k: summary[k] for k in ("status", "steps", "t_over_tau", "fluid_dofs",
                                              "solid_dofs", "loop_wall_time_s")}, default=str))


def cmd_state(args: argparse.Namespace) -> None:
    """The material-frame ridge observables of a run's latest checkpoint (runs made before the
    observables were patched in): rebuilds the system from the run's scene.toml, restores the
    checkpoint and prints the observables and the ridge profile against the model's."""
    from soft_wetting.analysis.isoline import isoline_profile
    from soft_wetting.analysis.material_frame import material_frame
    from soft_wetting.analysis.ridge_profile import profile_error, ridge_against_model
    from soft_wetting.analysis.wall_load import model_under_wall_load, wall_load
    from soft_wetting.config.scales import derived_groups

    system, step, t = _restored(args.run, args.band)
    g = derived_groups(system.scene)
    name = Path(args.run).name
    out = {"run": name, "step": step, "t_over_tau": t, **system.observables(),
           **material_frame(system), **wall_load(system), **model_under_wall_load(system),
           **isoline_profile(system)}
    s_cl = out["z_cl"] - system.frame_position - out["wall_dz_at_cl_over_ell"]  # in the mesh
    xi, H, H_model = ridge_against_model(system, s_cl, g)
    out["profile_rms_over_Hmax"] = profile_error(H, H_model)
    out["Hmax_model"] = float(H_model.max())
    if system.comm.rank == 0:  # the values are global; one rank reports them
        print(json.dumps(out, indent=1))
        path = ROOT / "benchmarks" / "results" / f"coupled_validation_state_{name}.json"
        path.write_text(json.dumps(out, indent=1))
        np.savetxt(ROOT / "benchmarks" / "results" / f"coupled_validation_profile_{name}.csv",
                   np.column_stack([xi, H, H_model]), delimiter=",",
                   header="xi_material_over_ell,H_over_ell,H_model_over_ell", comments="")
    system.close()


def _latest_rows(runs: list[str], measure) -> tuple[list[dict], int]:
    """One row per run at its latest checkpoint: its name, step, time and contact-line cell size,
    then `measure(system)` (collective: every rank calls it); the rows and this rank."""
    rows, rank = [], 0
    for name in runs:
        system, step, t = _restored(name, None)
        rank = system.comm.rank
        rows.append({"run": Path(name).name, "step": step, "t_over_tau": t,
                     "h_cl_over_ell": system.scene.mesh.contact_line_size_over_ell,
                     **measure(system)})
        system.close()
    return rows, rank


def _report(rows: list[dict], cols: list[tuple[str, str]], csv_name: str,
            extra: tuple[str, object] | None = None) -> None:
    """Print the rows' `cols` (key, label) as a table, with an optional derived last column
    (label, function of a row), and write them to benchmarks/results/`csv_name`."""
    from soft_wetting.sweep.report import write_csv

    tail = extra[0].rjust(10) if extra else ""
    print("run".ljust(28) + "".join(label.rjust(10) for _, label in cols) + tail)
    for r in rows:
        derived = f"{extra[1](r):10.2f}" if extra else ""
        print(r["run"][:27].ljust(28) + "".join(f"{r[k]:10.4f}" for k, _ in cols) + derived)
    path = write_csv(rows, ROOT / "benchmarks" / "results" / csv_name)
    print(f"wrote {path.relative_to(ROOT)}")


def cmd_load(args: argparse.Namespace) -> None:
    """The model's rotations rebuilt from each run's wall load (`analysis.wall_load.
    load_decomposition`) at its latest checkpoint: a table and benchmarks/results/CSV."""
    from soft_wetting.analysis.wall_load import load_decomposition

    rows, rank = _latest_rows(args.runs, load_decomposition)
    if rank != 0:
        return
    cols = [("h_cl_over_ell", "h"), ("model_speed", "v_cl"), ("load_rms_width_over_eps", "w/ε"),
            ("laplace_pressure_over_g0", "Δp Lapl."), ("wall_pressure_step_over_g0", "Δp wall"),
            ("phi_w_model_deg", "φ_w T"), ("phi_w_model_sim_load_deg", "φ_w load"),
            ("pressure_step_phi_w_deg", "step"), ("phi_w_model_sim_load_and_step_deg", "φ_w both"),
            ("phi_w_sim_deg", "φ_w sim"), ("phi_force_deg", "φ_F"), ("phi_iso_deg", "φ_iso"),
            ("phi_tip_model_deg", "tip T"), ("phi_tip_model_sim_load_and_step_deg", "tip both"),
            ("phi_ridge_tip_material_deg", "tip sim")]
    _report(rows, cols, f"coupled_validation_load_{args.name}.csv")


def cmd_solid(args: argparse.Namespace) -> None:
    """The solid alone on each run's own solid mesh, under the ideal phase-field traction T(z −
    z_m − V̄t) of MODEL §5.1, stepped like the run (Δt, end time): the ridge-tip slope at the
    load centre against −H′(0). Separates the solid's discretisation error from the coupled
    run's (whose traction is the fluid's)."""
    from mpi4py import MPI

    from soft_wetting.analysis.solid_alone import solid_alone
    from soft_wetting.config import load_scene

    comm = MPI.COMM_WORLD
    for name in args.runs:
        res = solid_alone(load_scene(RUNS / name / "scene.toml"), comm)
        if comm.rank == 0:
            print(f"{name}: solid alone, V̄ = {res.speed_ratio:g}, t = {res.t:.3g}τ: tip "
                  f"{res.tip_deg:.4f}° against −H′(0) = {res.model_deg:.4f}° "
                  f"({res.relative_error:+.2%}); ridge height {res.ridge_height:.4f}ℓ, lag "
                  f"{res.ridge_lag:.4f}ℓ", flush=True)


def _restored(run_name: str, band: float | None):
    """The coupled system of a run, restored from its latest checkpoint; its step and time."""
    from mpi4py import MPI

    from soft_wetting.config import load_scene
    from soft_wetting.coupling.system import CoupledSoftWetting
    from soft_wetting.io.checkpoint import Checkpointer

    run = Path(run_name) if Path(run_name).is_dir() else RUNS / run_name  # a path, or a name
    # runs made before the band was a scene key carry it only in their name: restate it
    band_key = [] if band is None else [f"mesh.interface_band_over_ell={band!r}"]
    system = CoupledSoftWetting(load_scene(run / "scene.toml", band_key), MPI.COMM_WORLD)
    step, t, state = Checkpointer(run / "checkpoint", MPI.COMM_WORLD).load()
    system.restore_state(state["system"])
    return system, step, t


def _probe_row(system, t: float) -> dict[str, float]:
    from soft_wetting.analysis.isoline import isoline_profile
    from soft_wetting.analysis.wall_load import wall_load

    o = system.observables()
    return {"t_over_tau": t, **{k: o[k] for k in ("z_cl", "phi_iso_deg", "phi_force_deg",
                                                   "phi_ridge_tip_deg")},
            **wall_load(system), **isoline_profile(system)}


def cmd_continue(args: argparse.Namespace) -> None:
    """Continue a run's last state at another Δt (nothing written to the run): does the steady
    state depend on the step? Prints the observables every `--every` steps."""
    system, _, t = _restored(args.run, args.band)
    steps = int(round(args.duration / args.dt))
    for i in range(steps + 1):
        if i % args.every == 0 or i == steps:
            print(json.dumps(_probe_row(system, t)), flush=True)
        if i < steps:
            system.try_step(t, args.dt)
            system.accept()
            t += args.dt
    system.close()


def cmd_freeze(args: argparse.Namespace) -> None:
    """Freeze the wall and the inflow at a run's last state and let the fluid relax: the static
    relation of φ_iso and φ_w,sim on that same wall (is a gap static or dynamic?)."""
    system, _, t = _restored(args.run, args.band)
    fluid = system.fluid
    print(json.dumps({"state": "moving", **_probe_row(system, t)}), flush=True)
    fluid.set_inflow_speed(0.0)
    fluid.read(np.zeros_like(fluid.write()))
    for _ in range(args.steps):
        fluid.set_geometry(fluid.mesh.geometry.x[:, :2].copy(), args.dt)  # mesh velocity 0
        fluid.solve(args.dt)
        fluid.advance()
        t += args.dt
    print(json.dumps({"state": f"frozen wall, {args.steps} fluid steps",
                      **_probe_row(system, t)}), flush=True)
    system.close()


def draw(runs: list[Path], results: list[dict]) -> None:
    import matplotlib

    from soft_wetting.analysis.steady_window import read_metrics

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nrows = (len(runs) + 1) // 2
    fig, axes = plt.subplots(nrows, 2, figsize=(11, 3.6 * nrows), squeeze=False)
    for ax in axes.ravel()[len(runs):]:
        ax.set_visible(False)
    for ax, run, res in zip(axes.ravel(), runs, results, strict=False):
        rows = read_metrics(run / "metrics.csv")
        t = [r["t_over_tau"] for r in rows]
        for key, label, colour in (("phi_iso_deg", "isoline φ_iso", "C0"),
                                   ("phi_force_deg", "force φ_F", "C1"),
                                   ("phi_ridge_tip_deg", "ridge tip −H′ at s = z_cl", "C2"),
                                   ("phi_ridge_tip_material_deg",
                                    "ridge tip −H′ at s_cl = z_cl − d_z", "C3")):
            ax.plot(t, [r.get(key, math.nan) for r in rows], color=colour, lw=1, label=label)
        ax.axhline(res["phi_w_deg_at_Vbar"], color="C0", ls="--", lw=1, label="φ_w (model)")
        ax.axhline(res["phi_tip_deg_at_Vbar"], color="C3", ls="--", lw=1, label="−H′(0) (model)")
        ax.axvspan(res["t_end_over_tau"] - res["window_over_tau"], res["t_end_over_tau"],
                   color="0.9", zorder=0)
        ax.set_title(f"{res['run']}: V̄ = {res['V_bar']:g}, α_s = {res['alpha_s']:.3g}, "
                     f"ε/ℓ = {res['eps_over_ell']:.3g}", fontsize=8)
        ax.set_xlabel("t / τ")
        ax.set_ylabel("rotation [deg]")
        ax.legend(fontsize=7)
    fig.tight_layout()
    FIGURES.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURES / "coupled_validation_phi.png", dpi=90)
    plt.close(fig)
    profiles = sorted((ROOT / "benchmarks" / "results").glob("coupled_validation_profile_*.csv"))
    if profiles:
        fig, ax = plt.subplots(figsize=(6, 4))
        for k, path in enumerate(profiles):
            data = np.loadtxt(path, delimiter=",", skiprows=1)
            name = path.stem.removeprefix("coupled_validation_profile_")
            ax.plot(data[:, 0], data[:, 1], color=f"C{k}", lw=1.5, label=f"{name}")
            ax.plot(data[:, 0], data[:, 2], color=f"C{k}", ls="--", lw=1, label="model")
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("ξ = s − s_cl [ℓ] (material coordinate)")
        ax.set_ylabel("H / ℓ")
        ax.set_title("ridge at the last checkpoint against the plane-strain model", fontsize=9)
        ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(FIGURES / "coupled_validation_profiles.png", dpi=90)
        plt.close(fig)


def cmd_analyse(args: argparse.Namespace) -> None:
    from soft_wetting.analysis.steady_window import analyse_run

    runs = sorted(p for p in RUNS.iterdir() if (p / "metrics.csv").exists()) \
        if RUNS.exists() else []
    if not runs:
        sys.exit(f"no finished runs in {RUNS}")
    windows = dict(item.split("=") for item in args.window_for)
    results = [analyse_run(run, float(windows.get(run.name, args.window))) for run in runs]
    CSV_OUT.parent.mkdir(parents=True, exist_ok=True)
    with open(CSV_OUT, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(results[0]))
        writer.writeheader()
        writer.writerows(results)
    cols = ("V_bar", "V_measured", "t_end_over_tau", "phi_iso_deg_mean", "phi_force_deg_mean",
            "phi_w_deg_at_Vbar", "phi_ridge_tip_deg_mean", "phi_ridge_tip_material_deg_mean",
            "phi_ridge_tip_material_deg_min", "phi_ridge_tip_material_deg_max",
            "phi_tip_deg_at_Vbar", "err_iso_vs_phi_w", "err_force_vs_phi_w", "err_tip_vs_H0",
            "err_tip_material_vs_H0", "phi_iso_drift_deg", "wall_dz_at_cl_over_ell_mean",
            "ridge_height_over_ell_mean", "ridge_height_model", "ridge_lag_material_over_ell_mean",
            "ridge_lag_model")
    width = max(len(r["run"]) for r in results)
    print(" ".join([f"{'run':>{width}s}"] + [f"{c:>12.12s}" for c in cols]))
    for r in results:
        print(" ".join([f"{r['run']:>{width}s}"] + [f"{r[c]:12.4g}" for c in cols]))
    drawn = [(run, res) for run, res in zip(runs, results, strict=True)
             if any(fnmatch.fnmatch(run.name, pattern) for pattern in args.plot)]
    if not drawn:
        sys.exit(f"--plot {args.plot} matches none of the runs")
    draw(*map(list, zip(*drawn, strict=True)))


def cmd_meniscus(args: argparse.Namespace) -> None:
    """The meniscus's normal balance on the axis at each run's latest checkpoint
    (`analysis.wall_load.meniscus_balance`): γκ from its curvature, 2μ, the pressure's jump
    along the axis and on the wall; a table and benchmarks/results/CSV."""
    from soft_wetting.analysis.wall_load import meniscus_balance

    def measure(system) -> dict[str, float]:
        obs = system.observables()
        return {"v_cl": obs.get("v_cl", float("nan")), "phi_iso_deg": obs["phi_iso_deg"],
                **meniscus_balance(system)}

    rows, rank = _latest_rows(args.runs, measure)
    if rank != 0:
        return
    cols = [("h_cl_over_ell", "h"), ("v_cl", "v_cl"), ("phi_iso_deg", "φ_iso"),
            ("laplace_axis_over_g0", "γκ axis"), ("two_mu_axis_over_g0", "2μ"),
            ("pressure_jump_axis_over_g0", "Δp axis"), ("wall_pressure_step_over_g0", "Δp wall"),
            ("potential_over_korteweg", "μ∇c/∇·σK")]
    _report(rows, cols, f"coupled_validation_meniscus_{args.name}.csv",
            extra=("2μ/γκ", lambda r: r["two_mu_axis_over_g0"] / r["laplace_axis_over_g0"]))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="one coupled run")
    run.add_argument("--speed", type=float, required=True, help="V̄")
    run.add_argument("--end", type=float, default=6.0, help="simulated time [τ]")
    run.add_argument("--wall", type=float, default=1200.0, help="wall-time limit [s]")
    run.add_argument("--radius", type=float, default=15.0, help="R [ℓ]")
    run.add_argument("--thickness", type=float, default=5.0, help="h_s [ℓ]")
    run.add_argument("--length", type=float, default=30.0, help="L [ℓ]")
    run.add_argument("--h-cl", type=float, default=0.1, help="cell size at the contact line [ℓ]")
    run.add_argument("--dt", type=float, default=0.05, help="fixed time step [τ]")
    run.add_argument("--fields-every", type=int, default=0,
                     help="VTX fields and ridge profiles every N steps (0: never)")
    run.add_argument("--band", type=float, default=None,
                     help="half-width [ℓ] of the meniscus band at --interface-size "
                          "(default: the mesh module's 0.5ℓ)")
    run.add_argument("--interface-size", type=float, default=0.125,
                     help="cell size in the widened band [ℓ]")
    run.add_argument("--suffix", default="", help="appended to the run directory name")
    run.add_argument("--restart", action="store_true", help="continue from the checkpoint")
    run.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE",
                     help="further scene overrides (e.g. mesh.refine_travel_over_ell=5)")
    run.set_defaults(func=cmd_run)
    st = sub.add_parser("state", help="material-frame observables of a run's last checkpoint")
    st.add_argument("run", help="a run directory, or its name under results/coupled_validation")
    st.add_argument("--band", type=float, default=None, help="as the run's --band")
    st.set_defaults(func=cmd_state)
    co = sub.add_parser("continue", help="continue a run's last state at another Δt")
    co.add_argument("run")
    co.add_argument("--dt", type=float, required=True, help="time step [τ]")
    co.add_argument("--duration", type=float, default=1.0, help="[τ]")
    co.add_argument("--every", type=int, default=10, help="print every N steps")
    co.add_argument("--band", type=float, default=None, help="as the run's --band")
    co.set_defaults(func=cmd_continue)
    fr = sub.add_parser("freeze", help="relax the fluid on a run's last wall, inflow off")
    fr.add_argument("run")
    fr.add_argument("--steps", type=int, default=10)
    fr.add_argument("--dt", type=float, default=0.1, help="time step [τ]")
    fr.add_argument("--band", type=float, default=None, help="as the run's --band")
    fr.set_defaults(func=cmd_freeze)
    lo = sub.add_parser("load", help="the model rebuilt from runs' own wall loads (last state)")
    lo.add_argument("runs", nargs="+",
                    help="run directories, or names under results/coupled_validation")
    lo.add_argument("--name", required=True, help="CSV name: coupled_validation_load_NAME.csv")
    lo.set_defaults(func=cmd_load)
    me = sub.add_parser("meniscus", help="the meniscus's Laplace balance on the axis (last state)")
    me.add_argument("runs", nargs="+",
                    help="run directories, or names under results/coupled_validation")
    me.add_argument("--name", required=True,
                    help="CSV name: coupled_validation_meniscus_NAME.csv")
    me.set_defaults(func=cmd_meniscus)
    so = sub.add_parser("solid", help="the solid alone on runs' meshes under the ideal traction")
    so.add_argument("runs", nargs="+", help="run directory names under results/coupled_validation")
    so.set_defaults(func=cmd_solid)

    ana = sub.add_parser("analyse", help="compare the finished runs with MODEL §5.4")
    ana.add_argument("--window", type=float, default=1.5, help="averaging window [τ]")
    ana.add_argument("--window-for", nargs="*", default=[], metavar="RUN=TAU",
                     help="another window for a named run")
    ana.add_argument("--plot", nargs="*", default=["*"], metavar="PATTERN",
                     help="draw only the runs whose names match (shell patterns); all by default")
    ana.set_defaults(func=cmd_analyse)
    args = parser.parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
