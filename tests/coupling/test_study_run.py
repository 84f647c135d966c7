"""One tiny end-to-end `soft-wetting study`: two mesh levels of the tiny tube, then a rerun that
runs nothing again."""

from __future__ import annotations

import csv

import pytest

from soft_wetting.cli import main
from soft_wetting.testing.cases import TINY


@pytest.mark.serial
def test_a_two_level_mesh_study_writes_its_table_and_skips_finished_levels(tmp_path, capsys):
    out = tmp_path / "study"
    sets = [a for item in [*TINY, "forcing.speed_ratio=0.3", "time.end_time_over_tau=0.2"]
            for a in ("--set", item)]
    argv = ["study", "--vary", "mesh", "--levels", "2", "--out", str(out), "--window", "0.1",
            *sets]
    assert main(argv) == 0
    rows = list(csv.DictReader(open(out / "study.csv")))
    assert [r["run"] for r in rows] == ["mesh_0", "mesh_1"]
    assert all(r["status"] == "end_time" for r in rows)
    assert float(rows[1]["value"]) == pytest.approx(0.125 / 2**0.5)
    assert int(rows[1]["dofs"]) > 1.3 * int(rows[0]["dofs"])  # finer cells, more dofs
    assert all(float(r["wall_time_s"]) > 0 for r in rows)
    assert float(rows[1]["err_phi_iso_deg_vs_finest"]) == 0.0
    assert float(rows[0]["phi_ridge_tip_deg_model"]) > 0  # a coupled run at a speed
    assert (out / "study.png").is_file()
    stamp = (out / "mesh_0" / "summary.json").stat().st_mtime_ns
    capsys.readouterr()
    assert main(argv) == 0  # finished levels are skipped: nothing is run again
    assert (out / "mesh_0" / "summary.json").stat().st_mtime_ns == stamp
    assert list(csv.DictReader(open(out / "study.csv"))) == rows
