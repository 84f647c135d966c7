"""The reservoir's spring against the wide tube it stands for, over windows of a run's record.

Prints (and writes RUN_DIR/reservoir_spring.csv) the cap's rotation rate from the inlet pressure
against 4(V̄ − v_cl)/R_eff (`soft_wetting.analysis.reservoir_spring`). docs/paper.md
("Stick-slip") quotes:

    .venv/bin/python benchmarks/reservoir_spring.py RUN_DIR --windows 0.5:1.5 1.5:2.5 2.5:3.5 \
        6:7 7:7.9 10:11
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from soft_wetting.analysis.reservoir_spring import spring_windows
    from soft_wetting.config import load_scene
    from soft_wetting.config.scales import derived_groups

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--windows", nargs="+", required=True, help="a:b in τ")
    args = ap.parse_args(argv)
    scene = load_scene(args.run / "scene.toml")
    if scene.forcing.inlet != "reservoir":
        print(f"{args.run}: forcing.inlet = '{scene.forcing.inlet}', not a reservoir run",
              file=sys.stderr)
        return 2
    g = derived_groups(scene)
    with open(args.run / "metrics.csv") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    windows = [tuple(float(x) for x in w.split(":")) for w in args.windows]
    table = spring_windows(rows, g.radius_over_ell, scene.forcing.reservoir_radius_over_ell,
                           g.speed_ratio, g.gamma_ratio, scene.geometry.kind == "axisymmetric",
                           windows)
    keys = list(table[0])
    print("  ".join(f"{k:>22s}" for k in keys))
    for row in table:
        print("  ".join(f"{row[k]:22.4g}" for k in keys))
    with open(args.run / "reservoir_spring.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
