"""Write a `MeshResult`: gmsh .msh (rank 0), XDMF with tags per part, and a JSON report."""

from __future__ import annotations

import json
from pathlib import Path

import soft_wetting._petsc  # noqa: F401  (PETSc/dolfinx load order)

# isort: split

from dolfinx.io import XDMFFile

from soft_wetting.mesh.result import MeshResult, TaggedMesh


def write_part(part: TaggedMesh, path: Path) -> None:
    """One XDMF file: the mesh, its cell tags, facet tags and (if any) point tags."""
    mesh = part.mesh
    tdim = mesh.topology.dim
    for dim in range(tdim):
        mesh.topology.create_connectivity(dim, tdim)
    with XDMFFile(mesh.comm, str(path), "w") as xdmf:
        mesh.name = "mesh"
        xdmf.write_mesh(mesh)
        for tags in (part.cell_tags, part.facet_tags, part.point_tags):
            if tags is not None:
                xdmf.write_meshtags(tags, mesh.geometry)


def write_mesh(result: MeshResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``<stem>.msh`` per gmsh model, ``<part>.xdmf`` per part and ``mesh_report.json``.

    Collective; returns the paths written (the same on every rank).
    """
    out = Path(out_dir)
    comm = result.main.mesh.comm
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    paths: dict[str, Path] = {}
    for stem in comm.bcast(sorted(result.msh), root=0):
        paths[f"{stem}.msh"] = out / f"{stem}.msh"
        if comm.rank == 0:
            paths[f"{stem}.msh"].write_bytes(result.msh[stem])
    for name, part in result.parts.items():
        paths[f"{name}.xdmf"] = out / f"{name}.xdmf"
        write_part(part, paths[f"{name}.xdmf"])
    report = result.report()
    paths["mesh_report.json"] = out / "mesh_report.json"
    if comm.rank == 0:
        paths["mesh_report.json"].write_text(json.dumps(report, indent=2) + "\n")
    comm.barrier()
    return paths
