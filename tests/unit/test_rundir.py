"""The run directory keeps the resolved scene, versions, metrics rows and an atomic summary."""

import json

import pytest

from soft_wetting.config import load_scene
from soft_wetting.config.loader import scene_to_dict
from soft_wetting.config.schema import Scene
from soft_wetting.errors import SolverError
from soft_wetting.io.rundir import (
    MetricsWriter,
    RunDirectory,
    atomic_write_text,
    physics_digest,
    run_id_for,
)


def test_run_directory_layout_and_roundtrip(mpi_tmp_path, comm):
    scene = load_scene(overrides=["forcing.speed_ratio=0.3"])
    rd = RunDirectory.create(scene, comm, root=mpi_tmp_path)
    metrics = rd.metrics()
    metrics.append({"t_over_tau": 0.0, "phi_rad": 0.1})
    metrics.append({"t_over_tau": 0.5, "phi_rad": 0.2})
    rd.write_summary({"phi_rad": 0.2, "steady": float("inf")})
    rd.close()
    comm.barrier()
    assert rd.path.name == run_id_for(scene)
    assert load_scene(rd.path / "scene.toml") == scene
    versions = json.loads((rd.path / "versions.json").read_text())
    assert "numpy" in versions and "python" in versions
    rows = (rd.path / "metrics.csv").read_text().splitlines()
    assert rows == ["t_over_tau,phi_rad", "0.0,0.1", "0.5,0.2"]
    summary = json.loads((rd.path / "summary.json").read_text())
    assert summary["steady"] == "inf" and summary["wall_time_s"] >= 0


def test_run_id_ignores_output_but_not_physics():
    a = load_scene()
    assert run_id_for(a) == run_id_for(load_scene(overrides=["output.fields_every=3"]))
    assert run_id_for(a) != run_id_for(load_scene(overrides=["solid.viscosity=1"]))
    assert run_id_for(a) != run_id_for(load_scene(overrides=["solver.solid_factorisation=reuse"]))


def test_a_new_key_at_its_default_keeps_the_run_ids():
    """A schema that gains a key (at its default) must not rename finished runs: the digest sees
    only the entries that differ from the defaults, so a key added to both the scene and the
    defaults at one value changes nothing, and the same key at another value does."""
    scene = scene_to_dict(load_scene(overrides=["solid.viscosity=1", "time.dt_over_tau=0.02"]))
    defaults = scene_to_dict(Scene())
    before = physics_digest(scene, defaults)
    grown = {**scene, "solver": {**scene["solver"], "new_option": "off"}}
    grown_defaults = {**defaults, "solver": {**defaults["solver"], "new_option": "off"},
                      "new_section": {"x": 1.0}}
    assert physics_digest(grown, grown_defaults) == before
    grown["solver"]["new_option"] = "on"
    assert physics_digest(grown, grown_defaults) != before
    assert physics_digest({**scene, "output": {"fields_every": 7}}, defaults) == before


@pytest.mark.serial
def test_metrics_resume_appends_and_rejects_missing_columns(tmp_path):
    path = tmp_path / "m.csv"
    w = MetricsWriter(path, active=True)
    w.append({"a": 1, "b": 2.5})
    w.close()
    w = MetricsWriter(path, active=True, resume=True)
    w.append({"a": 2, "b": 3.5})
    with pytest.raises(SolverError, match="does not match this run"):
        w.append({"a": 3})
    w.close()
    assert path.read_text().splitlines() == ["a,b", "1,2.5", "2,3.5"]


@pytest.mark.serial
def test_atomic_write_leaves_no_temporary(tmp_path):
    atomic_write_text(tmp_path / "x.txt", "hello")
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]
