"""The solid-only driver: a tiny run of the demo scene writes a complete run directory."""

import csv
import json
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import pytest

from soft_wetting.config import load_scene
from soft_wetting.errors import SceneError
from soft_wetting.io.rundir import RunDirectory
from soft_wetting.solid.driver import run
from soft_wetting.solid.scene import solid_setup

SCENE = Path(__file__).resolve().parents[2] / "demos" / "scenes" / "solid_moving_traction.toml"
COARSE = ("mesh.contact_line_size_over_ell=0.2", "mesh.bulk_size_over_ell=8.0",
          "time.dt_over_tau=0.25", "time.end_time_over_tau=1.0", "output.fields_every=2",
          "forcing.speed_ratio=2.0")


def test_solid_driver_writes_run_directory(comm, mpi_tmp_path):
    scene = load_scene(SCENE, overrides=COARSE)
    rundir = RunDirectory.create(scene, comm, root=mpi_tmp_path)
    summary = run(scene, rundir, comm)
    rundir.close()
    comm.barrier()
    assert summary["ranks"] == comm.size
    assert summary["steps"] == 4 and summary["factorisations"] == 2  # BE start, then BDF2
    # The co-moving steady ridge at V = 2 on this coarse mesh: φ within 4 % of the analytical
    # 12.07° (0.2ℓ cells across a 0.18ℓ-wide traction; the measured error, docs/solid.md
    # "Tolerances", is −1.65 %: 4 % is ≈ 2.4× that).
    assert summary["steady_phi_deg"] == pytest.approx(12.07, rel=0.04)
    assert summary["analytic_phi_rad"] == pytest.approx(0.21067, rel=1e-3)
    if comm.rank == 0:
        path = rundir.path
        rows = list(csv.DictReader(open(path / "metrics.csv")))
        assert len(rows) == 4
        for column in ("t_over_tau", "dt_over_tau", "phi_rad", "ridge_height_over_ell",
                       "ridge_lag_over_ell"):
            assert column in rows[0]
        assert float(rows[-1]["t_over_tau"]) == pytest.approx(1.0)
        on_disk = json.loads((path / "summary.json").read_text())
        assert on_disk["dofs"] == summary["dofs"]
        assert (path / "fields" / "solid_displacement.bp").is_dir()
        assert (path / "figures" / "solid_profile.png").stat().st_size > 1000
        assert (path / "log.txt").read_text().count("step") >= 1


def test_load_leaving_the_layer_is_a_scene_error():
    scene = load_scene(SCENE, overrides=("forcing.speed_ratio=30", "time.end_time_over_tau=8"))
    with pytest.raises(SceneError, match="geometry.length"):
        solid_setup(scene)


def test_solid_run_restarts_on_the_same_trajectory(comm, mpi_tmp_path):
    """Stopped by a STOP file after one step and restarted, the run ends where an uninterrupted
    one does (same state arrays restored, same factorisations: equal to round-off)."""
    from soft_wetting.run import run_scene

    scene = load_scene(SCENE, overrides=(*COARSE, "output.fields_every=0",
                                         "output.figures=false"))
    full = run_scene(scene, out=mpi_tmp_path / "full", comm=comm)
    name = full["run_directory"].split("/")[-1]
    part = mpi_tmp_path / "part" / name
    if comm.rank == 0:
        part.mkdir(parents=True)
        (part / "STOP").write_text("")
    comm.barrier()
    assert run_scene(scene, out=mpi_tmp_path / "part", comm=comm)["steps"] == 1
    if comm.rank == 0:
        (part / "STOP").unlink()
    comm.barrier()
    again = run_scene(scene, out=mpi_tmp_path / "part", restart=True, comm=comm)
    assert again["steps"] == full["steps"] == 4
    for key in ("final_phi_rad", "final_height_at_centre_over_ell", "final_ridge_height_over_ell"):
        assert again[key] == pytest.approx(full[key], rel=1e-10, abs=1e-14), key
