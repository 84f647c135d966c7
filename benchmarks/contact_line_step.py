"""The Δt study that picks c1 of the contact-line step rule (MODEL §13, docs/coupled.md "Steps that
follow the contact line").

The coupled demo tube (R = h_s = 5ℓ, L = 20ℓ, the paper's materials) at V̄ = 1 in the lab frame,
from rest for `--end` τ: adaptive runs with ``time.contact_line_step`` = c1 (0: only the |Δc| and
coupling-iteration rules) and at fixed Δt, against the run at the smallest fixed Δt (the
reference). Per run: accepted steps, retries, wall time, the Δt range, and the rotation errors
against the reference — φ_iso and the ridge-tip slope at the end and their time averages over the
run (trapezoid in t, so runs with different steps compare).

    .venv/bin/python benchmarks/contact_line_step.py run --end 1 --fixed 0.0015  # reference
    .venv/bin/python benchmarks/contact_line_step.py run --end 1 --fixed 0.003 \
        --c1 0.4 0.2 0.1 0.05 0
    .venv/bin/python benchmarks/contact_line_step.py run --end 1 --fixed 0.003 \
        --set time.scheme=bdf2 --tag _bdf2       # BDF2 (phase field and solid)
    .venv/bin/python benchmarks/contact_line_step.py table

`run` writes its run directories into ``results/contact_line_step/`` (untracked); `table` reads
them, prints the table and writes ``benchmarks/results/contact_line_step.csv``. ``--study NAME``
(both commands) keeps another study apart: ``results/NAME/`` and ``benchmarks/results/NAME.csv``
(the BDF2 study of docs/coupled.md: ``--study contact_line_step_bdf2``, its table with
``--reference fixed_dt0.0015_bdf2p``); ``table --average-from T`` writes ``…_fromT.csv``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_STUDY = "contact_line_step"
ROTATIONS = ("phi_iso_deg", "phi_ridge_tip_deg")


def overrides(args, run_id: str) -> list[str]:
    from soft_wetting.testing.cases import QUIET, tube

    return [*tube(5.0, 5.0, 20.0, args.h_cl, wall=0.5, bulk=2.0, refine=1.0),
            f"forcing.speed_ratio={args.speed!r}", f"time.end_time_over_tau={args.end!r}",
            f"mesh.refine_travel_over_ell={args.speed * args.end!r}",
            f'output.run_id="{run_id}"', *QUIET]


def runs_folder(args) -> Path:
    return ROOT / "results" / args.study


def cmd_run(args) -> None:
    import logging

    from mpi4py import MPI

    from soft_wetting.config import load_scene
    from soft_wetting.run import run_scene

    logging.basicConfig(level=logging.INFO if MPI.COMM_WORLD.rank == 0 else logging.WARNING,
                        format="%(asctime)s %(message)s")
    runs = []
    for dt in args.fixed or ():
        runs.append((f"fixed_dt{dt:g}", ["time.adaptive=false", f"time.dt_over_tau={dt!r}",
                                          f"time.dt_max_over_tau={dt!r}"]))
    for c1 in args.c1 or ():
        runs.append((f"c1_{c1:g}", ["time.adaptive=true", f"time.dt_over_tau={args.dt0!r}",
                                    f"time.dt_max_over_tau={args.dt_max!r}",
                                    f"time.contact_line_step={c1!r}"]))
    for run_id, extra in runs:
        scene = load_scene(overrides=[*overrides(args, run_id + args.tag), *extra, *args.set])
        run_scene(scene, out=runs_folder(args))


def read_run(path: Path) -> dict:
    with open(path / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    summary = json.loads((path / "summary.json").read_text())
    t = np.array([float(r["t_over_tau"]) for r in rows])
    dt = np.array([float(r["dt_over_tau"]) for r in rows])
    series = {k: np.array([float(r[k]) for r in rows]) for k in ROTATIONS}
    v_cl = np.array([float(r["v_cl"]) for r in rows])
    return {"t": t, "dt": dt, "series": series, "summary": summary, "v_cl": v_cl,
            "wall_s": float(rows[-1]["wall_time_s"])}


def time_average(t: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def cmd_table(args) -> None:
    runs = runs_folder(args)
    fixed = sorted(runs.glob("fixed_dt*"), key=lambda p: (float(p.name[8:].split("_")[0]), p.name))
    if not fixed:
        raise SystemExit(f"no fixed-step run in {runs}: run `run --fixed DT` first")
    # the reference: the named run, or the smallest fixed step
    ref = read_run(runs / args.reference if args.reference else fixed[0])
    t0 = args.average_from
    ref_avg = {k: time_average(ref["t"][ref["t"] >= t0], v[ref["t"] >= t0])
               for k, v in ref["series"].items()}
    out = []
    adaptive = sorted(runs.glob("c1_*"), key=lambda p: (-float(p.name[3:].split("_")[0]), p.name))
    for path in [*fixed, *adaptive]:
        if not (path / "summary.json").exists():
            print(f"{path.name}: not finished, left out")
            continue
        run = read_run(path)
        late = run["t"] >= t0
        row = {"run": path.name, "steps": run["summary"]["steps"],
               "retries": run["summary"].get("retries"), "wall_s": round(run["wall_s"], 1),
               "dt_min": float(run["dt"].min()), "dt_max": float(run["dt"].max()),
               # the contact line's travel per step in units of min(ε, h_cl): the c1 it kept
               "travel_over_h_median": float(np.nanmedian(np.abs(run["v_cl"][1:])
                                                          * run["dt"][1:]) / args.h_min)}
        for k, v in run["series"].items():
            end, ref_end = v[-1], ref["series"][k][-1]
            avg = time_average(run["t"][late], v[late])
            row[f"{k}_end"] = end
            row[f"{k}_end_err_pct"] = 100 * (end - ref_end) / abs(ref_end)
            row[f"{k}_avg"] = avg
            row[f"{k}_avg_err_pct"] = 100 * (avg - ref_avg[k]) / abs(ref_avg[k])
        out.append(row)
    window = f"_from{t0:g}" if t0 > 0 else ""  # a later window is a table of its own
    csv_out = ROOT / "benchmarks" / "results" / f"{args.study}{window}.csv"
    csv_out.parent.mkdir(parents=True, exist_ok=True)
    with open(csv_out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(out[0]))
        writer.writeheader()
        writer.writerows(out)
    keys = list(out[0])
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for row in out:
        print("| " + " | ".join(_fmt(row[k]) for k in keys) + " |")


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    run = sub.add_parser("run", help="run the reference and/or the adaptive runs")
    run.add_argument("--fixed", type=float, nargs="*",
                     help="fixed-Δt runs [τ] (the smallest is the reference)")
    run.add_argument("--c1", type=float, nargs="*", help="adaptive runs with these c1")
    run.add_argument("--speed", type=float, default=1.0, help="V̄")
    run.add_argument("--end", type=float, default=1.0, help="end time [τ]")
    run.add_argument("--h-cl", type=float, default=0.12, help="cell at the contact line [ℓ]")
    run.add_argument("--dt0", type=float, default=0.005, help="adaptive: first Δt [τ]")
    run.add_argument("--dt-max", type=float, default=0.05, help="adaptive: dt_max_over_tau")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="a further scene override (e.g. time.scheme=bdf2), with --tag")
    run.add_argument("--tag", default="", help="appended to the run directories' names")
    run.set_defaults(func=cmd_run)
    table = sub.add_parser("table", help="the table of the runs in results/contact_line_step")
    table.add_argument("--average-from", type=float, default=0.0,
                       help="time averages over [this, end] τ")
    table.add_argument("--reference", default=None,
                       help="the reference run's directory name (default: the smallest fixed Δt)")
    table.add_argument("--h-min", type=float, default=0.12,
                       help="min(ε, h_cl) of the runs [ℓ] (the travel column's unit)")
    table.set_defaults(func=cmd_table)
    for command in (run, table):
        command.add_argument("--study", default=DEFAULT_STUDY,
                             help="results/STUDY/ and benchmarks/results/STUDY.csv")
    args = parser.parse_args()
    args.func(args)


if __name__ == "__main__":
    main()
