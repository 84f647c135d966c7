"""Long coupled runs: what a simulated τ costs in the lab frame and in the translating frame.

    mpiexec -n 2 .venv/bin/python benchmarks/long_run.py run --frame translating --speed 1 --end 30
    mpiexec -n 2 .venv/bin/python benchmarks/long_run.py run --frame lab --speed 1 --end 4
    .venv/bin/python benchmarks/long_run.py analyse [--window 1] [--runs GLOB --tag _T]
    .venv/bin/python benchmarks/long_run.py cycles RUN_DIR... --name NAME

`run` drives one coupled run (`soft_wetting.run.run_scene`) of the long-run tube
(`soft_wetting.testing.cases.long_tube`: R = 10ℓ, h_s = 5ℓ, 0.1ℓ cells within 3ℓ of the contact
line, the tube as long as `validate`'s domain check asks in each frame) into
``results/long_run/`` (untracked). Steps: in the lab frame fixed at min(0.02, 0.005/V̄) τ, the
contact line moving ≤ 0.005ℓ per step (the rule of docs/coupled.md for rotations within ~10 %);
in the translating frame adaptive up to `--dt-max`, with the contact-line rule
`time.contact_line_step` (`--cl-step`). `--reuse` turns on the fluid factorisation reuse.

`analyse` reads every run there and prints, per run: dofs, steps, wall time, the cost per τ over
the first and the last `--cost-window` τ (their ratio: is the cost independent of the distance
travelled?), the steps per τ, and the late means of the rotations over the last `--window` τ;
it writes ``benchmarks/results/long_run.csv`` and draws z_cl(t), v_cl(t) and φ(t) of the runs
of each speed on one figure (``docs/figures/long_run_v<V̄>.png``).

`cycles` reads any coupled run directories (a stick-slip sweep point, say) and prints the cost
per τ over the first `--cost-window` τ and over each whole settled cycle (`analysis.regime`'s
period and window), with the lab distance the contact line had travelled by each cycle's end:
a stick-slip run's cost swings within a cycle, so whole cycles are the fair windows
(``benchmarks/results/long_run_cycles_<NAME>.csv``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "results" / "long_run"
CSV_OUT = ROOT / "benchmarks" / "results" / "long_run.csv"
FIGURES = ROOT / "docs" / "figures"
ROTATIONS = ("phi_iso_deg", "phi_force_deg", "phi_ridge_tip_deg", "ridge_height_over_ell",
             "v_cl")


def run_name(args: argparse.Namespace) -> str:
    return (f"{args.frame}_v{args.speed:g}_T{args.end:g}"
            + ("_reuse" if args.reuse else "") + args.tag)


def overrides(args: argparse.Namespace) -> list[str]:
    from soft_wetting.testing.cases import long_tube

    out = ['name="long_run"', f'output.run_id="{run_name(args)}"',
           *long_tube(args.frame, args.speed, args.end, radius=args.radius,
                      thickness=args.thickness, h_cl=args.h_cl),
           "output.fields_every=0", "output.checkpoint_every=100", "output.figures=false",
           f"time.wall_time_limit={args.wall!r}"]
    if args.frame == "lab":
        dt = args.dt if args.dt else min(0.02, 0.005 / args.speed)
        out += ["time.adaptive=false", f"time.dt_over_tau={dt!r}", f"time.dt_max_over_tau={dt!r}"]
    else:
        out += ["time.adaptive=true", f"time.dt_over_tau={min(0.01, args.dt_max)!r}",
                f"time.dt_max_over_tau={args.dt_max!r}"]
        if args.cl_step > 0:
            out += [f"time.contact_line_step={args.cl_step!r}"]
        if args.follow:
            out += ["frame.velocity=contact_line"]
    if args.reuse:
        out += ["solver.fluid_factorisation=reuse"]
    return [*out, *args.extra]


def cmd_run(args: argparse.Namespace) -> None:
    import logging

    from mpi4py import MPI

    from soft_wetting.config import load_scene
    from soft_wetting.run import run_scene

    logging.basicConfig(level=logging.INFO if MPI.COMM_WORLD.rank == 0 else logging.WARNING,
                        format="%(asctime)s %(message)s")
    scene = load_scene(overrides=overrides(args))
    summary = run_scene(scene, out=RUNS, restart=args.restart, comm=MPI.COMM_WORLD)
    if MPI.COMM_WORLD.rank == 0:
        print(json.dumps({k: summary.get(k) for k in ("status", "steps", "t_over_tau",
                                                       "fluid_dofs", "solid_dofs",
                                                       "loop_wall_time_s")}))


def analyse_run(run: Path, window: float, cost_window: float) -> dict | None:
    from soft_wetting.analysis.run_cost import cost_per_tau, steps_per_tau
    from soft_wetting.analysis.steady_window import finite_stats, late_window, read_metrics

    if not (run / "metrics.csv").is_file() or not (run / "scene.toml").is_file():
        return None
    rows = [r for r in read_metrics(run / "metrics.csv") if r["step"] > 0]
    if len(rows) < 3:
        return None
    summary = json.loads((run / "summary.json").read_text()) if (run / "summary.json").is_file() \
        else {}
    t = np.array([r["t_over_tau"] for r in rows])
    wall = np.array([r["wall_time_s"] for r in rows])
    # the cost windows start after the first step (its JIT compilation and first assemblies)
    t0, t_end = t[0], t[-1]
    first = cost_per_tau(t, wall, t0, t0 + cost_window)
    last = cost_per_tau(t, wall, t_end - cost_window, t_end)
    from soft_wetting.config import load_scene

    scene = load_scene(run / "scene.toml")
    out = {"run": run.name, "frame": scene.frame.kind, "V_bar": scene.forcing.speed_ratio,
           "reuse": scene.solver.fluid_factorisation == "reuse",
           "fluid_dofs": summary.get("fluid_dofs", math.nan),
           "solid_dofs": summary.get("solid_dofs", math.nan), "ranks": summary.get("ranks"),
           "status": summary.get("status", "running"), "t_end_over_tau": t_end,
           "steps": len(rows), "wall_time_s": wall[-1],
           "cost_per_tau_first_s": first, "cost_per_tau_last_s": last,
           "cost_last_over_first": last / first if first > 0 else math.nan,
           "steps_per_tau_first": steps_per_tau(t, t0, t0 + cost_window),
           "steps_per_tau_last": steps_per_tau(t, t_end - cost_window, t_end)}
    late = late_window(rows, window)
    for key in ROTATIONS:
        mean, lo, hi = finite_stats([r.get(key, math.nan) for r in late])
        out[f"{key}_mean"], out[f"{key}_min"], out[f"{key}_max"] = mean, lo, hi
    return out


def _report(rows: list[dict], cols: tuple[str, ...], csv_out: Path, note: str = "") -> None:
    """Print `cols` of `rows` as a table and write every column of them to `csv_out`."""
    print(" | ".join(cols))
    for r in rows:
        print(" | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols))
    csv_out.parent.mkdir(parents=True, exist_ok=True)
    with open(csv_out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {csv_out.relative_to(ROOT)}{note}")


def cmd_analyse(args: argparse.Namespace) -> None:
    results = [r for r in (analyse_run(p, args.window, args.cost_window)
                           for p in sorted(RUNS.glob(args.runs)) if p.is_dir()) if r]
    if not results:
        sys.exit(f"no runs in {RUNS}")
    cols = ("run", "fluid_dofs", "ranks", "t_end_over_tau", "steps", "wall_time_s",
            "cost_per_tau_first_s", "cost_per_tau_last_s", "cost_last_over_first",
            "steps_per_tau_last", "phi_iso_deg_mean", "phi_ridge_tip_deg_mean",
            "ridge_height_over_ell_mean", "v_cl_mean")
    _report(results, cols, CSV_OUT.with_name(f"{CSV_OUT.stem}{args.tag}.csv"))
    if args.plot:
        draw(results, args.tag)


def draw(results: list[dict], tag: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from soft_wetting.analysis.steady_window import read_metrics

    for speed in sorted({r["V_bar"] for r in results}):
        runs = [r for r in results if r["V_bar"] == speed]
        fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
        for r in runs:
            rows = [x for x in read_metrics(RUNS / r["run"] / "metrics.csv") if x["step"] > 0]
            t = [x["t_over_tau"] for x in rows]
            z0 = rows[0]["z_cl"] - speed * t[0]
            axes[0].plot(t, [x["z_cl"] - z0 - speed * x["t_over_tau"] for x in rows],
                         label=r["run"])
            axes[1].plot(t, [x["v_cl"] for x in rows], lw=0.8)
            axes[2].plot(t, [x["phi_iso_deg"] for x in rows], lw=0.8, label=f"{r['run']} φ_iso")
            axes[2].plot(t, [x["phi_ridge_tip_deg"] for x in rows], lw=0.8, ls="--",
                         label=f"{r['run']} tip")
        axes[0].set_ylabel("z_cl − z_cl(0) − V̄t [ℓ]  (lab)")
        axes[1].set_ylabel("v_cl [v_ℓ]  (lab)")
        axes[2].set_ylabel("rotation [deg]")
        axes[2].set_xlabel("t [τ]")
        axes[0].legend(fontsize=7)
        axes[2].legend(fontsize=6, ncol=2)
        axes[0].set_title(f"long runs at V̄ = {speed:g}: lab frame against translating frame")
        fig.tight_layout()
        path = FIGURES / f"long_run_v{speed:g}{tag}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f"wrote {path.relative_to(ROOT)}")


PROFILES_CSV = ROOT / "benchmarks" / "results" / "long_run_profiles.csv"
PROFILE_WINDOWS = (1.5, 5.0, 20.0)  # half-widths [ℓ]: the ridge, its flanks, the tails


def cmd_profiles(args: argparse.Namespace) -> None:
    """The last ridge profile of each translating run against the lab run at its speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from soft_wetting.analysis.ridge_profile import last_profile, profile_difference
    from soft_wetting.config import load_scene

    runs = [Path(p) for p in args.runs]
    found = []
    for run in runs:
        path = run / "ridge_profiles.csv"
        profile = last_profile(path)
        if profile is None:
            sys.exit(f"{path}: no ridge profiles (run with --set output.fields_every=N)")
        scene = load_scene(run / "scene.toml")
        found.append((scene.forcing.speed_ratio, scene.frame.kind, run, *profile))
    rows = []
    for speed in sorted({f[0] for f in found}):
        lab = [f for f in found if f[0] == speed and f[1] == "lab"]
        moving = [f for f in found if f[0] == speed and f[1] == "translating"]
        if len(lab) != 1 or not moving:
            sys.exit(f"V̄ = {speed:g}: needs one lab run and at least one translating run")
        _, _, lab_run, t_lab, xi_lab, H_lab = lab[0]
        fig, ax = plt.subplots(figsize=(6.5, 4))
        ax.plot(xi_lab, H_lab, "k-", lw=1.5, label=f"{lab_run.name} (t = {t_lab:.3g} τ)")
        for _, _, run, t, xi, H in moving:
            row = {"V_bar": speed, "lab_run": lab_run.name, "lab_t_over_tau": t_lab,
                   "run": run.name, "t_over_tau": t, "H_max_lab": float(H_lab.max()),
                   "H_max": float(H.max())}
            for w in PROFILE_WINDOWS:
                row[f"rms_over_Hmax_{w:g}"], row[f"max_over_Hmax_{w:g}"] = profile_difference(
                    xi_lab, H_lab, xi, H, w)
            rows.append(row)
            ax.plot(xi, H, "--", lw=1.2, label=f"{run.name} (t = {t:.3g} τ)")
        ax.set_xlim(-6, 6)
        ax.set_xlabel("(z − z_cl) / ℓ   (liquid at < 0)")
        ax.set_ylabel("H / ℓ")
        ax.set_title(f"ridge at V̄ = {speed:g}: lab frame against translating frame")
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = FIGURES / f"long_run_profiles_v{speed:g}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f"wrote {path.relative_to(ROOT)}")
    cols = list(rows[0])
    print(" | ".join(cols))
    for r in rows:
        print(" | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c]) for c in cols))
    with open(PROFILES_CSV, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {PROFILES_CSV.relative_to(ROOT)}")


def cmd_cycles(args: argparse.Namespace) -> None:
    from soft_wetting.analysis.regime import analyse_run as regime_of
    from soft_wetting.analysis.run_cost import (
        cost_per_tau,
        count_per_tau,
        cycle_costs,
        steps_per_tau,
    )
    from soft_wetting.analysis.steady_window import read_metrics
    from soft_wetting.config import load_scene

    out = []
    for run in map(Path, args.runs):
        rows = [r for r in read_metrics(run / "metrics.csv") if r["step"] > 0]
        t = np.array([r["t_over_tau"] for r in rows])
        wall = np.array([r["wall_time_s"] for r in rows])
        z = np.array([r["z_cl"] for r in rows])
        its = np.array([r.get("coupling_iterations", math.nan) for r in rows])
        regime = regime_of(run)
        base = {"run": run.name,
                "V_bar": load_scene(run / "scene.toml").forcing.speed_ratio,
                "regime": regime["regime"],
                "period_over_tau": regime.get("period_over_tau", math.nan)}
        windows = [{"cycle": -1, "start_over_tau": t[0], "end_over_tau": t[0] + args.cost_window,
                    "cost_per_tau_s": cost_per_tau(t, wall, t[0], t[0] + args.cost_window),
                    "steps_per_tau": steps_per_tau(t, t[0], t[0] + args.cost_window),
                    "counts_per_tau": count_per_tau(t, its, t[0], t[0] + args.cost_window)}]
        windows += cycle_costs(t, wall, regime.get("window_start_over_tau", math.nan),
                               regime.get("period_over_tau", math.nan), counts=its)
        for w in windows:
            w["coupling_iterations_per_tau"] = w.pop("counts_per_tau")
        cycles = [w["cost_per_tau_s"] for w in windows if w["cycle"] >= 0]
        for w in windows:
            travelled = float(np.interp(w["end_over_tau"], t, z) - z[0])
            out.append({**base, **w, "travel_at_end_over_ell": travelled,
                        "cost_over_first_cycle": w["cost_per_tau_s"] / cycles[0] if cycles
                        else math.nan})
    cols = ("run", "V_bar", "regime", "period_over_tau", "cycle", "start_over_tau", "end_over_tau",
            "travel_at_end_over_ell", "cost_per_tau_s", "steps_per_tau",
            "coupling_iterations_per_tau", "cost_over_first_cycle")
    _report(out, cols, CSV_OUT.with_name(f"long_run_cycles_{args.name}.csv"),
            note=f" (cycle -1: the first {args.cost_window:g} τ)")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="one long coupled run")
    run.add_argument("--frame", choices=("lab", "translating"), required=True)
    run.add_argument("--speed", type=float, required=True, help="V̄")
    run.add_argument("--end", type=float, default=30.0, help="simulated time [τ]")
    run.add_argument("--radius", type=float, default=10.0, help="R [ℓ]")
    run.add_argument("--thickness", type=float, default=5.0, help="h_s [ℓ]")
    run.add_argument("--h-cl", type=float, default=0.1, help="cell size at the contact line [ℓ]")
    run.add_argument("--dt", type=float, default=0.0,
                     help="lab frame: the fixed step [τ] (default min(0.02, 0.005/V̄))")
    run.add_argument("--dt-max", type=float, default=0.05,
                     help="translating frame: the largest adaptive step [τ]")
    run.add_argument("--cl-step", type=float, default=0.0,
                     help="translating frame: time.contact_line_step (0: the rule off)")
    run.add_argument("--follow", action="store_true",
                     help="translating frame: V_f follows the contact line")
    run.add_argument("--reuse", action="store_true", help="fluid factorisation reuse")
    run.add_argument("--wall", type=float, default=float("inf"), help="wall-time limit [s]")
    run.add_argument("--tag", default="", help="appended to the run directory name")
    run.add_argument("--restart", action="store_true", help="continue from the checkpoint")
    run.add_argument("--set", dest="extra", action="append", default=[], metavar="KEY=VALUE")
    ana = sub.add_parser("analyse", help="table, CSV and figures of every run")
    ana.add_argument("--window", type=float, default=1.0, help="late-mean window [τ]")
    ana.add_argument("--cost-window", type=float, default=5.0, help="cost window [τ]")
    ana.add_argument("--no-plot", dest="plot", action="store_false")
    ana.add_argument("--runs", default="*", help="only the run directories matching this glob")
    ana.add_argument("--tag", default="", help="suffix of the CSV and the figures' names")
    cyc = sub.add_parser("cycles", help="cost per τ over each settled stick-slip cycle")
    cyc.add_argument("runs", nargs="+", help="run directories (metrics.csv, scene.toml)")
    cyc.add_argument("--cost-window", type=float, default=5.0, help="first window [τ]")
    cyc.add_argument("--name", required=True, help="the CSV's suffix")
    prof = sub.add_parser("profiles", help="ridge profiles: translating runs against lab runs")
    prof.add_argument("runs", nargs="+", help="run directories with ridge_profiles.csv")
    args = parser.parse_args(argv)
    {"run": cmd_run, "analyse": cmd_analyse, "cycles": cmd_cycles,
     "profiles": cmd_profiles}[args.command](args)


if __name__ == "__main__":
    main()
