"""One coupled scene with fresh factorisations and with reused ones: the time per step, where it
goes, and the answer's difference.

Runs ``mpiexec -n R soft-wetting run SCENE`` to the same simulated time in three modes, one after
the other, whatever the scene says: both modules fresh, the solid reusing its factors
(``solver.solid_factorisation = "reuse"``), and both reusing them (plus
``solver.fluid_factorisation = "reuse"``). Each run's ``summary.json["time_breakdown_s"]`` and the
per-step ``solid_factorisations``/``solid_krylov_its``/``fluid_factorisations`` columns of its
metrics.csv give the table; the last row's observables are compared with the fresh run's.
Prints a table and writes ``benchmarks/results/factorisation_reuse_<scene>.csv``. Run it on an
otherwise idle machine.

    .venv/bin/python benchmarks/factorisation_reuse.py demos/scenes/paper_channel.toml \\
        --end-time 2 --set forcing.speed_ratio=1
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from soft_wetting.io.launch import timed_run
from soft_wetting.sweep.report import write_csv

ROOT = Path(__file__).resolve().parents[1]
RUNS = ROOT / "results" / "factorisation_reuse"
MODES = {"fresh": ["solver.solid_factorisation=fresh", "solver.fluid_factorisation=fresh"],
         "solid reuse": ["solver.solid_factorisation=reuse", "solver.fluid_factorisation=fresh"],
         "both reuse": ["solver.solid_factorisation=reuse", "solver.fluid_factorisation=reuse"]}
COMPARED = ("z_cl", "phi_iso_deg", "phi_ridge_tip_deg", "ridge_height_over_ell")


def run(scene: Path, mode: str, ranks: int, end_time: float, extra: list[str]) -> Path:
    sets = [*extra, *MODES[mode], f"time.end_time_over_tau={end_time!r}",
            "time.stop_rule=end_time"]
    return timed_run(scene, sets, RUNS, f"{scene.stem}_{mode.replace(' ', '_')}_{ranks}ranks",
                     ranks)


def row(run_dir: Path, mode: str, ranks: int) -> dict:
    summary = json.loads((run_dir / "summary.json").read_text())
    with open(run_dir / "metrics.csv") as fh:
        metrics = [r for r in csv.DictReader(fh) if int(r["step"]) > 0]
    steps = summary["steps"]
    parts = summary["time_breakdown_s"]

    def total(key: str) -> float:
        return sum(float(r[key]) for r in metrics)

    out = {"mode": mode, "ranks": ranks, "fluid_dofs": summary["fluid_dofs"],
           "solid_dofs": summary["solid_dofs"], "steps": steps,
           "t_over_tau": summary["t_over_tau"], "loop_s": summary["loop_wall_time_s"],
           "step_s": summary["loop_wall_time_s"] / steps,
           "solid_s_per_step": parts["solid solve"] / steps,
           "fluid_s_per_step": parts["fluid solve"] / steps,
           "solid_factorisations": total("solid_factorisations"),
           "solid_krylov_per_step": total("solid_krylov_its") / steps,
           "fluid_factorisations": total("fluid_factorisations"),
           "fluid_krylov_per_step": total("fluid_krylov_its") / steps}
    out.update({key: float(metrics[-1][key]) for key in COMPARED})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", type=Path)
    ap.add_argument("--end-time", type=float, default=2.0, help="simulated time per run (τ)")
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    ap.add_argument("--set", dest="extra", action="append", default=[], metavar="SEC.KEY=VAL",
                    help="a scene override for every run")
    args = ap.parse_args(argv)
    rows = [row(run(args.scene, m, args.ranks, args.end_time, args.extra), m, args.ranks)
            for m in args.modes]
    base = rows[0]
    for r in rows:
        r["step_vs_first"] = r["step_s"] / base["step_s"]
        r["solid_vs_first"] = r["solid_s_per_step"] / base["solid_s_per_step"]
        r["largest_rel_diff"] = max(abs(r[k] - base[k]) / max(abs(base[k]), 1e-300)
                                    for k in COMPARED)
    print(f"{args.scene.name}: {base['fluid_dofs']} fluid + {base['solid_dofs']} solid dofs, "
          f"{args.ranks} ranks, to {args.end_time:g} τ")
    print("| mode | steps | step [s] | solid [s/step] | fluid [s/step] | solid LU | solid its/step "
          "| fluid LU | fluid its/step | step / first | solid / first | largest rel. diff |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['mode']} | {r['steps']} | {r['step_s']:.2f} | {r['solid_s_per_step']:.2f} | "
              f"{r['fluid_s_per_step']:.2f} | {r['solid_factorisations']:.0f} | "
              f"{r['solid_krylov_per_step']:.1f} | {r['fluid_factorisations']:.0f} | "
              f"{r['fluid_krylov_per_step']:.1f} | {r['step_vs_first']:.2f} | "
              f"{r['solid_vs_first']:.2f} | {r['largest_rel_diff']:.1e} |")
    out = ROOT / "benchmarks" / "results" / f"factorisation_reuse_{args.scene.stem}.csv"
    print(f"written {write_csv(rows, out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
