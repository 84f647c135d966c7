"""The coupled run with the linear wall and with the finite-strain wall: what changes.

Steady runs (the default): long-run tubes in the lab frame, made by `benchmarks/long_run.py`
with the same mesh and the same fixed steps, so that their records can be compared time by time:

    for tag in lin_normal "lin_vector --set solid.interface_load=vector" \\
               "finite --set solid.kinematics=finite"; do
        .venv/bin/python benchmarks/long_run.py run --frame lab --speed 0.1 --end 12 \\
            --radius 10 --thickness 26.3 --h-cl 0.12 --tag _as038_$tag --set output.fields_every=100
    done
    .venv/bin/python benchmarks/solid_finite_coupled.py --name v01 \\
        linear=results/long_run/lab_v0.1_T12_as038_lin_normal \\
        linear_vector=results/long_run/lab_v0.1_T12_as038_lin_vector \\
        finite=results/long_run/lab_v0.1_T12_as038_finite

(h_s = 26.3ℓ: α_s = 0.038, the paper's.) The linear wall takes the fluid force's component along
the reference normal by default (`solid.interface_load = "normal"`, the analytical model's
problem); the finite wall always takes the whole force on the current wall, so the
"linear_vector" run separates the load's direction from the kinematics. Per run: the means over
the last `--window` τ of v_cl, φ_iso, φ_F, the tip rotation and the ridge height, their
differences from the first run's, and the rms over the window of the difference of the two
records at equal times (the steps are equal, so rows pair one to one; a run that stopped early is
compared over the rows both have). Writes ``benchmarks/results/solid_finite_coupled_<name>.csv``
and ``docs/figures/solid_finite_coupled_<name>.png`` (the records against time).

Stick-slip runs (``--cycles``): any runs of one scene that settled into cycles, e.g. the
stick-slip demo with both walls (translating frame, adaptive steps, so rows do not pair):

    mpiexec -n 2 soft-wetting run demos/scenes/stick_slip.toml --out results/ss_kin \
        --set output.run_id=ss_linear
    mpiexec -n 2 soft-wetting run demos/scenes/stick_slip.toml --out results/ss_kin \
        --set output.run_id=ss_finite --set solid.kinematics=finite
    .venv/bin/python benchmarks/solid_finite_coupled.py --cycles --name stick_slip_demo \
        linear=results/ss_kin/ss_linear finite=results/ss_kin/ss_finite

Per run: the regime and the period of `analysis.regime.analyse_run`, the min/mean/max of v_cl,
φ_iso, φ_F, the tip rotation (the classifier's own) and the ridge height (time-weighted, as the
classifier's means are: the steps adapt) over its settled cycles, the steps and the loop's wall
time; the same CSV and figure names.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from soft_wetting.io.rundir import read_metrics  # noqa: E402
from soft_wetting.sweep.report import write_csv  # noqa: E402

MEASURES = ("v_cl", "phi_iso_deg", "phi_force_deg", "phi_ridge_tip_deg",
            "ridge_height_over_ell")
LABELS = {"v_cl": "v_cl / v_ℓ", "phi_iso_deg": "φ_iso [°]", "phi_force_deg": "φ_F [°]",
          "phi_ridge_tip_deg": "tip [°]", "ridge_height_over_ell": "H / ℓ"}


def load(run: Path) -> dict[str, np.ndarray]:
    rows = [r for r in read_metrics(run / "metrics.csv") if r.get("step", 1.0) > 0]
    if not rows:
        raise SystemExit(f"{run}: no metrics rows")
    return {k: np.array([r.get(k, math.nan) for r in rows])
            for k in ("t_over_tau", *MEASURES)}


def compare(records: dict[str, dict[str, np.ndarray]], window: float) -> list[dict]:
    names = list(records)
    ref = records[names[0]]
    t_end = min(r["t_over_tau"][-1] for r in records.values())
    out = []
    for name in names:
        rec = records[name]
        n = min(len(rec["t_over_tau"]), len(ref["t_over_tau"]))
        t = rec["t_over_tau"][:n]
        late = (t > t_end - window) & (t <= t_end + 1e-9)
        row = {"run": name, "t_end_over_tau": float(t[late][-1]), "rows": int(late.sum())}
        for key in MEASURES:
            mine, theirs = rec[key][:n][late], ref[key][:n][late]
            row[key] = float(np.nanmean(mine))
            row[f"{key}_vs_{names[0]}"] = float(np.nanmean(mine) / np.nanmean(theirs) - 1.0)
            row[f"{key}_rms_diff"] = float(np.sqrt(np.nanmean((mine - theirs) ** 2)))
        out.append(row)
    return out


def compare_cycles(runs: dict[str, Path]) -> list[dict]:
    """Each run's settled cycles (`analysis.regime.analyse_run`) and their extremes."""
    import json

    from soft_wetting.analysis.regime import analyse_run

    out = []
    for name, run in runs.items():
        verdict = analyse_run(run)
        summary = json.loads((run / "summary.json").read_text())
        row = {"run": name, "regime": verdict["regime"],
               "period_over_tau": verdict.get("period_over_tau", math.nan),
               "crossings_per_period": verdict.get("crossings_per_period", math.nan),
               "steps": summary.get("steps"), "loop_wall_time_s": summary.get("loop_wall_time_s")}
        rec = load(run)
        start = verdict.get("window_start_over_tau", math.nan)
        end = verdict.get("window_end_over_tau", math.nan)
        inside = (rec["t_over_tau"] >= start) & (rec["t_over_tau"] <= end)
        t = rec["t_over_tau"][inside]
        for key in MEASURES:
            values = rec[key][inside]
            if f"{key}_mean" in verdict:  # the classifier's (time-weighted) statistics
                for stat in ("min", "mean", "max"):
                    row[f"{key}_{stat}"] = float(verdict[f"{key}_{stat}"])
            elif values.size > 1:  # steps adapt: weigh by time, not by row
                row[f"{key}_min"] = float(np.min(values))
                row[f"{key}_mean"] = float(np.trapezoid(values, t) / (t[-1] - t[0]))
                row[f"{key}_max"] = float(np.max(values))
            else:
                row.update({f"{key}_{stat}": math.nan for stat in ("min", "mean", "max")})
        out.append(row)
    ref = out[0]
    for row in out:
        for key in ("period_over_tau", *(f"{k}_{s}" for k in MEASURES
                                          for s in ("min", "mean", "max"))):
            # a zero reference (a v_cl minimum at rest) has no relative difference
            row[f"{key}_vs_{ref['run']}"] = (row[key] / ref[key] - 1.0 if ref[key] != 0.0
                                             else math.nan)
    return out


def print_cycles(rows: list[dict]) -> None:
    first = rows[0]["run"]
    print(f"settled cycles; (x %) against {first}")
    for r in rows:
        print(f"{r['run']}: {r['regime']}, period {r['period_over_tau']:.3f} τ "
              f"({100 * r[f'period_over_tau_vs_{first}']:+.1f} %), {r['steps']} steps, "
              f"loop {r['loop_wall_time_s']:.0f} s")
        for key in MEASURES:
            cells = [f"{r[f'{key}_{s}']:.4g} ({100 * r[f'{key}_{s}_vs_{first}']:+.1f} %)"
                     for s in ("min", "mean", "max")]
            print(f"    {LABELS[key]} min / mean / max: " + " / ".join(cells))


def draw(records: dict[str, dict[str, np.ndarray]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(MEASURES), 1, figsize=(7, 9), sharex=True)
    for i, (name, rec) in enumerate(records.items()):
        for ax, key in zip(axes, MEASURES, strict=True):
            ax.plot(rec["t_over_tau"], rec[key], lw=1.0, color=f"C{i}", label=name)
            ax.set_ylabel(LABELS[key])
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t / τ")
    axes[0].set_title(title, fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", metavar="LABEL=RUN",
                    help="the runs; the first is the reference of the differences")
    ap.add_argument("--window", type=float, default=2.0, help="τ averaged at the end (2)")
    ap.add_argument("--name", required=True, help="names the CSV and the figure")
    ap.add_argument("--cycles", action="store_true",
                    help="compare settled stick-slip cycles instead of paired records")
    ap.add_argument("--title", default="linear against finite-strain wall",
                    help="the figure's title after the name (any runs of one scene compare)")
    args = ap.parse_args(argv)
    records, runs = {}, {}
    for text in args.runs:
        label, sep, run = text.partition("=")
        if not sep or not Path(run, "metrics.csv").is_file():
            raise SystemExit(f"{text!r}: give LABEL=RUN_DIRECTORY with a metrics.csv")
        records[label] = load(Path(run))
        runs[label] = Path(run)
    csv_path = ROOT / "benchmarks" / "results" / f"solid_finite_coupled_{args.name}.csv"
    figure = ROOT / "docs" / "figures" / f"solid_finite_coupled_{args.name}.png"
    if args.cycles:
        rows = compare_cycles(runs)
        print_cycles(rows)
        write_csv(rows, csv_path)
        draw(records, figure, f"{args.name}: {args.title}")
        print(f"wrote {csv_path}\nwrote {figure}")
        return 0
    rows = compare(records, args.window)
    first = next(iter(records))
    print(f"means over the last {args.window:g} τ; (x %) against {first}; rms of the paired "
          "difference")
    for r in rows:
        cells = [f"{r[k]:.4g} ({100 * r[f'{k}_vs_{first}']:+.2f} %, rms {r[f'{k}_rms_diff']:.2g})"
                 for k in MEASURES]
        print(f"{r['run']}: " + " | ".join(f"{LABELS[k]} {c}" for k, c in zip(MEASURES, cells,
                                                                             strict=True)))
    write_csv(rows, csv_path)
    draw(records, figure, f"{args.name}: linear against finite-strain wall (lab frame)")
    print(f"wrote {csv_path}\nwrote {figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
