"""The coupled step obeys the contact-line rule |v_cl| Δt ≤ c1·min(ε, h_cl) (MODEL §13)."""

from __future__ import annotations

import csv
import math

import pytest

from soft_wetting.run import run_scene
from soft_wetting.testing.cases import tiny_scene as tiny

C1 = 0.05
H_CL = EPS = 0.125  # the tiny tube's cell at the contact line and its ε


def test_the_rule_caps_the_coupled_step(mpi_tmp_path):
    """At V̄ = 1 the bound 0.05·0.125/v_cl ≈ 0.006τ is below what the |Δc| rule lets the step
    grow to, so it binds; each step's bound is the one of the accepted states before it."""
    scene = tiny("forcing.speed_ratio=1.0", "time.adaptive=true", "time.dt_over_tau=0.01",
                 "time.dt_max_over_tau=0.05", f"time.contact_line_step={C1!r}",
                 "time.end_time_over_tau=0.06")
    run_scene(scene, out=mpi_tmp_path)
    (path,) = [p for p in mpi_tmp_path.iterdir() if (p / "metrics.csv").exists()]
    with open(path / "metrics.csv") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    dt = [r["dt_over_tau"] for r in rows]
    limit = [r["contact_line_dt_limit"] for r in rows]
    assert limit[0] == math.inf  # one state: no v_cl yet
    for k in range(1, len(rows)):
        # the v_cl of the accepted states before step k is that of row k - 1
        assert limit[k] == pytest.approx(C1 * min(EPS, H_CL) / abs(rows[k - 1]["v_cl"]),
                                         rel=1e-9)
    for k in range(len(rows) - 1):
        assert dt[k + 1] <= limit[k] * (1 + 1e-12)
    capped = [k for k in range(len(rows) - 2) if dt[k + 1] == pytest.approx(limit[k], rel=1e-12)]
    assert len(capped) >= 3, (dt, limit)
