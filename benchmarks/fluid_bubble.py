"""Rising bubble, Hysing et al. (2009) case 1, with the fluid driver at several resolutions.

Prints a table (max rise velocity and its time, min circularity and its time, centre of mass at
t = 3, wall time) against the reference of VALIDATION.md rung 6 and writes
benchmarks/results/fluid_bubble.csv plus a figure docs/figures/fluid_bubble.png.

    .venv/bin/python benchmarks/fluid_bubble.py [--levels 0.03,0.02] [--t-end 3]

Each level sets ε = h (uniform P2-P1 box mesh of size h, half domain). Centre and rise velocity
are taken over the bubble {c < 0} as the benchmark defines them (the diffuse (1 - c)/2 weights
also count the wake and are reported beside).
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

from mpi4py import MPI

from soft_wetting.config import load_scene
from soft_wetting.fluid import driver
from soft_wetting.io.rundir import RunDirectory

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = {"max_rise_velocity": 0.2417, "t_max_rise": 0.92, "min_circularity": 0.9013,
             "t_min_circularity": 1.9, "centre_y_end": 1.082}


def run_level(h: float, t_end: float, out: Path) -> dict:
    sizes = [f"mesh.{k}={h}" for k in ("contact_line_size_over_ell", "interface_size_over_ell",
                                        "wall_size_over_ell", "bulk_size_over_ell")]
    scene = load_scene(ROOT / "demos/scenes/rising_bubble.toml",
                       overrides=sizes + [f"fluid.interface_width={h}",
                                          f"time.end_time_over_tau={t_end}",
                                          f'output.directory="{out}"', "output.fields_every=0",
                                          f'output.run_id="bubble_h{h:g}"'])
    rundir = RunDirectory.create(scene, MPI.COMM_WORLD)
    start = time.perf_counter()
    summary = driver.run(scene, rundir, MPI.COMM_WORLD)
    wall = time.perf_counter() - start
    rundir.close()
    with open(rundir.path / "metrics.csv") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    vmax = max(rows, key=lambda r: r["rise_velocity"])
    cmin = min(rows, key=lambda r: r["circularity"])
    return {"h": h, "eps": h, "dofs": summary["dofs"], "steps": summary["steps"],
            "max_rise_velocity": vmax["rise_velocity"], "t_max_rise": vmax["t"],
            "min_circularity": cmin["circularity"], "t_min_circularity": cmin["t"],
            "centre_y_end": rows[-1]["centre_y"],
            "centre_y_diffuse_end": rows[-1].get("centre_y_diffuse", float("nan")),
            "t_end": rows[-1]["t"],
            "mass_drift_max": summary["mass_drift_max"], "wall_time_s": wall,
            "ranks": MPI.COMM_WORLD.size, "series": rows}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--levels", default="0.03,0.02")
    parser.add_argument("--t-end", type=float, default=3.0)
    args = parser.parse_args()
    out = ROOT / "benchmarks/results"
    out.mkdir(parents=True, exist_ok=True)
    results = [run_level(float(h), args.t_end, out / "runs")
               for h in args.levels.split(",")]
    if MPI.COMM_WORLD.rank != 0:
        return
    keys = ["h", "eps", "dofs", "steps", "max_rise_velocity", "t_max_rise", "min_circularity",
            "t_min_circularity", "centre_y_end", "centre_y_diffuse_end", "t_end",
            "mass_drift_max", "wall_time_s", "ranks"]
    path = out / "fluid_bubble.csv"
    kept = []  # rows of other levels from earlier invocations stay in the table
    if path.exists():
        with open(path) as fh:
            done = {float(r["h"]) for r in results}
            kept = [r for r in csv.DictReader(fh) if float(r["h"]) not in done]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(kept + results)
    (out / "fluid_bubble_series.json").write_text(json.dumps(
        [{"h": r["h"], "series": r["series"]} for r in results]))
    print("| h = ε | dofs | steps | v_max (ref 0.2417) | t(v_max) | circ_min (ref 0.9013) | "
          "t(circ_min) | y_c(t_end) (ref 1.082 at 3) | y_c of (1-c)/2 | mass drift | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        print(f"| {r['h']:g} | {r['dofs']} | {r['steps']} | {r['max_rise_velocity']:.4f} "
              f"({r['max_rise_velocity'] / REFERENCE['max_rise_velocity'] - 1:+.1%}) | "
              f"{r['t_max_rise']:.2f} | {r['min_circularity']:.4f} "
              f"({r['min_circularity'] / REFERENCE['min_circularity'] - 1:+.1%}) | "
              f"{r['t_min_circularity']:.2f} | {r['centre_y_end']:.4f} "
              f"({r['centre_y_end'] / REFERENCE['centre_y_end'] - 1:+.1%}) | "
              f"{r['centre_y_diffuse_end']:.4f} | "
              f"{r['mass_drift_max']:.1e} | {r['wall_time_s']:.0f} |")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    for r in results:
        t = [p["t"] for p in r["series"]]
        for ax, key in zip(axes, ("rise_velocity", "circularity", "centre_y"), strict=True):
            ax.plot(t, [p[key] for p in r["series"]], label=f"h = ε = {r['h']:g}")
            ax.set_xlabel("t")
            ax.set_ylabel(key)
    axes[0].axhline(REFERENCE["max_rise_velocity"], color="k", ls=":", label="reference max")
    axes[1].axhline(REFERENCE["min_circularity"], color="k", ls=":")
    axes[2].plot([3.0], [REFERENCE["centre_y_end"]], "k*")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    figs = ROOT / "docs/figures"
    figs.mkdir(parents=True, exist_ok=True)
    fig.savefig(figs / "fluid_bubble.png", dpi=120)
    plt.close(fig)
    # what accuracy costs: every level in the CSV (this and earlier invocations)
    with open(path) as fh:
        table = sorted(csv.DictReader(fh), key=lambda r: float(r["wall_time_s"]))
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for key, label in (("max_rise_velocity", "v_max"), ("min_circularity", "circ_min")):
        ax.loglog([float(r["wall_time_s"]) for r in table],
                  [abs(float(r[key]) / REFERENCE[key] - 1.0) for r in table], "o-", label=label)
    for r in table:
        ax.annotate(f"h = {float(r['h']):g}", (float(r["wall_time_s"]),
                                               abs(float(r["max_rise_velocity"])
                                                   / REFERENCE["max_rise_velocity"] - 1.0)),
                    fontsize=7)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("relative error vs Hysing et al.")
    ax.legend()
    fig.tight_layout()
    fig.savefig(figs / "fluid_bubble_cost.png", dpi=120)


if __name__ == "__main__":
    main()
