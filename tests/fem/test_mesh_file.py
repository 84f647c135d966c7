"""A scene's own mesh (`mesh.file`) in any format meshio reads, and `soft-wetting mesh --format`.

A tube meshed by gmsh and converted by meshio to VTU must run the same coupled steps as the scene
meshed by gmsh itself (the same cells, read by another road); a mesh without a tag the physics needs
is refused before anything runs, naming the missing tag and the tags found.
"""

from __future__ import annotations

import csv
from pathlib import Path

import meshio
import numpy as np
import pytest

from soft_wetting.config import load_scene
from soft_wetting.errors import SceneError
from soft_wetting.mesh import tube_from_scene
from soft_wetting.mesh.from_file import convert
from soft_wetting.mesh.scene import scaled_geometry
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.run import run_scene
from soft_wetting.testing.cases import ELL
from soft_wetting.testing.cases import TINY as CASES_TINY

TINY = [*CASES_TINY, "forcing.speed_ratio=0.3", "time.end_time_over_tau=0.1"]


def _gmsh_file(folder: Path, comm) -> Path:
    """The TINY tube as gmsh writes it (rank 0), as `soft-wetting mesh` would."""
    result = tube_from_scene(load_scene(overrides=TINY), comm)
    path = folder / "tube.msh"
    if comm.rank == 0:
        path.write_bytes(result.msh["tube"])
    comm.barrier()
    return path


def _rows(run_dir: Path) -> list[dict[str, float]]:
    with open(run_dir / "metrics.csv") as fh:
        return [{k: float(v) for k, v in r.items() if k != "wall_time_s"}
                for r in csv.DictReader(fh)]


def test_a_meshio_converted_mesh_runs_the_same_coupled_steps(mpi_tmp_path, comm):
    msh = _gmsh_file(mpi_tmp_path, comm)
    if comm.rank == 0:
        convert(msh, ["vtu"], mpi_tmp_path)
    comm.barrier()
    vtu = mpi_tmp_path / "tube.vtu"
    assert "cell_tags" in meshio.read(vtu).cell_data  # the tags travel through the format
    runs = {}
    for name, extra in (("gmsh", []), ("vtu", [f"mesh.file={str(vtu)!r}"])):
        scene = load_scene(overrides=[*TINY, f"output.run_id={name!r}", *extra])
        summary = run_scene(scene, out=mpi_tmp_path / "runs", comm=comm)
        runs[name] = _rows(Path(summary["run_directory"]))
    assert len(runs["gmsh"]) == len(runs["vtu"]) >= 2
    for a, b in zip(runs["gmsh"], runs["vtu"], strict=True):
        for key in a:
            assert b[key] == pytest.approx(a[key], rel=1e-9, abs=1e-11), key


def test_a_mesh_without_a_needed_tag_is_refused_naming_it(mpi_tmp_path, comm):
    msh = _gmsh_file(mpi_tmp_path, comm)
    broken = mpi_tmp_path / "no_inlet.vtu"
    if comm.rank == 0:
        mesh = meshio.read(msh)
        keep = [i for i, tags in enumerate(mesh.cell_data["gmsh:physical"])
                if not np.all(tags == int(FacetTag.INLET))]
        meshio.write(broken, meshio.Mesh(
            mesh.points, [mesh.cells[i] for i in keep],
            cell_data={"gmsh:physical": [mesh.cell_data["gmsh:physical"][i] for i in keep]}))
    comm.barrier()
    scene = load_scene(overrides=[*TINY, f"mesh.file={str(broken)!r}"])
    with pytest.raises(SceneError) as err:
        tube_from_scene(scene, comm)
    message = str(err.value)
    assert "lacks the tag INLET (12)" in message
    assert "found:" in message and "OUTLET (13)" in message and "FLUID (1)" in message


def test_a_mesh_of_another_geometry_is_refused(mpi_tmp_path, comm):
    msh = _gmsh_file(mpi_tmp_path, comm)
    scene = load_scene(overrides=[*TINY, f"geometry.length={14 * ELL!r}",
                                  f"mesh.file={str(msh)!r}"])
    assert scaled_geometry(scene).length == pytest.approx(14.0)
    with pytest.raises(SceneError, match=r"spans x\[0\] ∈ \[0, 8\], x\[1\] ∈ \[0, 12\].*"
                                         r"x\[1\] ∈ \[0, 14\]"):
        tube_from_scene(scene, comm)


@pytest.mark.serial
def test_mesh_file_is_checked_at_validation_and_resolved_beside_the_scene(tmp_path):
    with pytest.raises(SceneError, match="mesh.file = '.*nowhere.vtu' does not exist"):
        load_scene(overrides=[*TINY, "mesh.file='nowhere.vtu'"])
    (tmp_path / "m.vtu").write_text("")
    scene_file = tmp_path / "s.toml"
    scene_file.write_text('[mesh]\nfile = "m.vtu"\n')
    assert load_scene(scene_file).mesh.file == str((tmp_path / "m.vtu").resolve())
    with pytest.raises(SceneError, match="solid-only scene"):
        load_scene(scene_file, ["fluid.model=none", "forcing.load=phase_field",
                                "forcing.speed_ratio=0.1"])
