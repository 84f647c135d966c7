"""A ladder of coupled runs that already ran (by hand or by a sweep): the Richardson limit, each
run's error against it and against the model, and the price of each digit.

    .venv/bin/python benchmarks/coupled_convergence.py --name v01_h \\
        --ladder RUN_h07 RUN_h05 RUN_h035 [--control mesh.contact_line_size_over_ell] \\
        [--other draft=RUN ...] [--window 1]

`soft-wetting study` runs its own ladder; this script makes the same table
(`soft_wetting.study.ladder_table`) from run directories given on the command line, so that the
paper channel's records (sweep points with `--set`) can be measured the same way. The control's
value of each ladder run is read from its `scene.toml` (`--control SECTION.KEY`); the three
finest give the observed order and the limit (`soft_wetting.analysis.convergence`). `--other`
runs (a preset, a variant) are measured against that limit without entering it. Besides the
study's columns each row has the plane-strain model at the run's own contact-line speed
(`<measure>_model_at_vcl`, `err_<measure>_vs_model_at_vcl`): slow points settle a few per cent
below V̄, and the model's slope there is steep.

The levels of a point near the onset of stick-slip may settle at different phases of a slow
swing of v_cl about V̄ (V̄ = 1 on the paper channel: v_cl 0.97–1.02 V̄), which moves their
rotations by more than the cells do; the ratio to the model at the level's own v_cl removes most
of that, so its Richardson limit is printed too ("against the model at v_cl").

A stick-slip ladder (``--cycles``): each run's settled cycles as the regime classifier measures
them (`analysis.regime.analyse_run`: the period and the time-weighted min/mean/max of φ_iso, φ_F
and the tip), extrapolated the same way; `--other` runs are measured against those limits.

Writes ``benchmarks/results/coupled_convergence_<name>.csv`` and
``docs/figures/coupled_convergence_<name>.png`` (|error| against the time loop's wall time).
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from soft_wetting import study  # noqa: E402

CSV_DIR = ROOT / "benchmarks" / "results"
FIGURES = ROOT / "docs" / "figures"


def control_value(run: Path, control: str) -> float:
    section, _, key = control.partition(".")
    scene = tomllib.loads((run / "scene.toml").read_text())
    try:
        return float(scene[section][key])
    except KeyError:
        raise SystemExit(f"{run}/scene.toml has no {control}") from None


def table_lines(rows: list[dict]) -> list[str]:
    head = ("setting | value | dofs | steps | loop s | φ_iso | φ_F | tip | H/ℓ | v_cl | "
            "vs limit: φ_iso / φ_F / tip | vs model at v_cl: φ_iso / φ_F / tip")
    lines = [head]
    pct = lambda x: f"{100 * x:+.1f} %" if math.isfinite(x) else "–"  # noqa: E731
    for r in rows:
        lim = " / ".join(pct(r[f"err_{k}_vs_limit"]) for k in study.MEASURES[:3])
        mod = " / ".join(pct(r.get(f"err_{k}_vs_model_at_vcl", math.nan))
                         for k in study.MEASURES[:3])
        lines.append(f"{r['setting']} | {r['value']:.4g} | {r['dofs']:.0f} | {r['steps']} | "
                     f"{r['wall_time_s']:.0f} | {r['phi_iso_deg']:.4f} | {r['phi_force_deg']:.4f}"
                     f" | {r['phi_ridge_tip_deg']:.4f} | {r['ridge_height_over_ell']:.4f} | "
                     f"{r['v_cl']:.4g} | {lim} | {mod}")
    return lines


def model_relative_limits(rows: list[dict]) -> list[str]:
    """The Richardson limit of each rotation's relative error against the model at the level's
    own contact-line speed (the ladder rows only)."""
    from soft_wetting.analysis.convergence import extrapolate

    ladder = [r for r in rows if r["level"] >= 0]
    lines = []
    for key in study.MEASURES[:3]:
        e = extrapolate([r["value"] for r in ladder],
                        [r[f"err_{key}_vs_model_at_vcl"] for r in ladder])
        label = study.LABELS[key]
        lines.append(f"{label} against the model at v_cl: limit {100 * e.limit:+.2f} % "
                     f"± {100 * e.error_bar:.2g} (order {e.order:.2f})" if e.converging
                     else f"{label} against the model at v_cl: no limit ({e.reason})")
    return lines


CYCLE_MEASURES = ("period_over_tau", *(f"{k}_{s}" for k in study.MEASURES[:3]
                                         for s in ("min", "mean", "max")))


def cycle_table(ladder: list[tuple[str, float, Path]], others: list[tuple[str, Path]]
                ) -> tuple[list[dict], list[str]]:
    """Rows (one per run) of the settled cycles' measures, each with its error against the
    ladder's Richardson limit, and the lines that print the limits."""
    from soft_wetting.analysis.convergence import extrapolate
    from soft_wetting.analysis.regime import analyse_run

    rows = []
    runs = [(setting, value, run, level) for level, (setting, value, run) in enumerate(ladder)]
    runs += [(label, math.nan, run, -1) for label, run in others]
    for setting, value, run, level in runs:
        verdict = analyse_run(run)
        summary = study.read_summary(Path(run))
        row = {"setting": setting, "value": value, "level": level, "run": str(run),
               "regime": verdict["regime"], "steps": summary.get("steps"),
               "wall_time_s": summary.get("loop_wall_time_s"),
               "fluid_dofs": summary.get("fluid_dofs")}
        for key in CYCLE_MEASURES:
            row[key] = float(verdict.get(key, math.nan))
        rows.append(row)
    lines = []
    ladder_rows = [r for r in rows if r["level"] >= 0]
    for key in CYCLE_MEASURES:
        e = extrapolate([r["value"] for r in ladder_rows], [r[key] for r in ladder_rows])
        for r in rows:
            r[f"{key}_limit"] = e.limit if e.converging else math.nan
            r[f"err_{key}_vs_limit"] = (study.relative_error(r[key], e.limit) if e.converging
                                        else math.nan)
        lines.append(f"{key}: limit {e.limit:.4g} ± {e.error_bar:.2g} (order {e.order:.2f})"
                     if e.converging else f"{key}: no limit ({e.reason})")
    return rows, lines


def cycle_lines(rows: list[dict]) -> list[str]:
    out = ["setting | value | fluid dofs | steps | loop s | regime | period τ | "
           "φ_iso min/mean/max | tip min/mean/max"]
    for r in rows:
        out.append(f"{r['setting']} | {r['value']:.4g} | {r['fluid_dofs']} | {r['steps']} | "
                   f"{r['wall_time_s']:.0f} | {r['regime']} | {r['period_over_tau']:.4g} | "
                   + " / ".join(f"{r[f'phi_iso_deg_{s}']:.4g}" for s in ("min", "mean", "max"))
                   + " | "
                   + " / ".join(f"{r[f'phi_ridge_tip_deg_{s}']:.4g}"
                                for s in ("min", "mean", "max")))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ladder", nargs="+", type=Path, required=True, metavar="RUN",
                    help="run directories of the ladder (any order: sorted by the control)")
    ap.add_argument("--control", default="mesh.contact_line_size_over_ell",
                    help="the scene key the ladder varies (default: the contact-line cells)")
    ap.add_argument("--other", action="append", default=[], metavar="LABEL=RUN",
                    help="a run outside the ladder, measured against its limit")
    ap.add_argument("--window", type=float, default=1.0, help="τ averaged at the end (1)")
    ap.add_argument("--name", required=True, help="names the CSV and the figure")
    ap.add_argument("--cycles", action="store_true",
                    help="a stick-slip ladder: extrapolate the settled cycles' measures")
    args = ap.parse_args(argv)

    for run in args.ladder:
        if not (run / "summary.json").is_file():
            raise SystemExit(f"{run}: no summary.json (not a finished run directory)")
    ladder = sorted(((args.control, control_value(run, args.control), run)
                     for run in args.ladder), key=lambda x: -x[1])
    others = []
    for text in args.other:
        label, sep, run = text.partition("=")
        if not sep or not Path(run, "summary.json").is_file():
            raise SystemExit(f"--other {text!r}: give LABEL=RUN_DIRECTORY of a finished run")
        others.append((label, Path(run)))
    if args.cycles:
        rows, lines = cycle_table(ladder, others)
        csv_path = study.write_csv(rows, CSV_DIR / f"coupled_convergence_{args.name}.csv")
        print("\n".join([*cycle_lines(rows), *lines, f"wrote {csv_path}"]))
        return 0
    rows = study.ladder_table(ladder, args.window, others=others)
    for row, (_, run) in zip(rows, [(s, r) for s, _, r in ladder] + others, strict=True):
        v_cl = row["v_cl"]
        model = study.model_values(Path(run), v_cl) if math.isfinite(v_cl) and v_cl > 0 else {}
        for key in study.MEASURES[:3]:
            row[f"{key}_model_at_vcl"] = model.get(key, math.nan)
            row[f"err_{key}_vs_model_at_vcl"] = study.relative_error(row[key],
                                                                      model.get(key, math.nan))
        row["run"] = str(run)
    csv_path = study.write_csv(rows, CSV_DIR / f"coupled_convergence_{args.name}.csv")
    figure = study.draw(rows, FIGURES / f"coupled_convergence_{args.name}.png",
                        f"{args.name}: {args.control} ladder")
    print("\n".join([*table_lines(rows), *study.limits(rows), *model_relative_limits(rows),
                     f"wrote {csv_path}",
                     f"wrote {figure}" if figure else "no figure"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
