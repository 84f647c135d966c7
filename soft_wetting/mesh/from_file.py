"""A scene's own mesh (`mesh.file`), in any format meshio reads, checked before anything runs.

The file holds the tube in units of ℓ (x[0] = r or x, x[1] = z or y; `soft_wetting.mesh.tags`)
with integer tags on its triangles (`CellTag`) and on its boundary lines (`FacetTag`). gmsh files
are read by gmsh itself; any other format is read by meshio on rank 0 and handed to gmsh as a
temporary MSH 2.2 file, so that every mesh reaches dolfinx by the same road (`read_msh`) and is
distributed with the same ghosting. A mesh that lacks a tag the scene's physics needs, or does not
span the scene's geometry, is refused with a `SceneError` naming what is missing and what was found,
on every rank at once.

`convert` writes a mesh in the formats meshio writes (`soft-wetting mesh --format`).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from mpi4py import MPI

from soft_wetting.errors import SceneError
from soft_wetting.mesh.builders import read_msh
from soft_wetting.mesh.result import MeshResult
from soft_wetting.mesh.tags import CellTag, FacetTag, PointTag

# The cell-data names under which formats keep integer region tags, in the order they are tried.
TAG_DATA_NAMES = ("gmsh:physical", "cell_tags", "facet_tags", "medit:ref", "tags", "markers")
MESHIO_CELLS = {"triangle": 2, "line": 1, "vertex": 0}
GMSH_SUFFIXES = (".msh",)

# What each kind of scene reads from its mesh (the tags the fluid, the solid and the mesh motion
# look up; `soft_wetting.mesh.tags` describes them).
REQUIRED_TAGS = {
    "fluid_only": ({CellTag.FLUID},
                   {FacetTag.AXIS, FacetTag.INLET, FacetTag.OUTLET, FacetTag.INTERFACE}),
    "coupled": ({CellTag.FLUID, CellTag.SOLID},
                {FacetTag.AXIS, FacetTag.INLET, FacetTag.OUTLET, FacetTag.INTERFACE,
                 FacetTag.OUTER_WALL, FacetTag.SOLID_INLET_END, FacetTag.SOLID_OUTLET_END}),
}


def _tag_name(enum, value: int) -> str:
    try:
        return f"{enum(value).name} ({value})"
    except ValueError:
        return str(value)


def _tag_data(mesh, path: Path) -> str:
    names = [n for n in TAG_DATA_NAMES if n in mesh.cell_data]
    if not names:
        raise SceneError(f"mesh.file = '{path}': no integer tags found (cell data present: "
                         f"{', '.join(mesh.cell_data) or 'none'}; expected one of "
                         f"{', '.join(TAG_DATA_NAMES)})")
    return names[0]


def _to_msh22(source: Path, target: Path) -> None:
    """Rewrite a meshio-readable mesh as MSH 2.2 with physical = geometrical = the tags."""
    import meshio

    try:
        mesh = meshio.read(source)
    except Exception as exc:  # meshio raises many types for unreadable files
        raise SceneError(f"mesh.file = '{source}' cannot be read by meshio: {exc}") from None
    key = _tag_data(mesh, source)
    blocks, physical = [], []
    for block, tags in zip(mesh.cells, mesh.cell_data[key], strict=True):
        if block.type not in MESHIO_CELLS:
            raise SceneError(f"mesh.file = '{source}' has {block.type} cells; allowed: linear "
                             f"triangles with tagged lines (and vertices)")
        blocks.append((block.type, block.data))
        physical.append(np.asarray(tags, dtype=np.int32).ravel())
    points = np.asarray(mesh.points, dtype=float)
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    names = {}  # gmsh's $PhysicalNames, which `read_msh` uses to tell a tube from a lone part
    for (cell_type, _), tags in zip(blocks, physical, strict=True):
        dim = MESHIO_CELLS[cell_type]
        enum = {2: CellTag, 1: FacetTag, 0: PointTag}[dim]
        for value in np.unique(tags):
            try:
                names[enum(int(value)).name.lower()] = np.array([int(value), dim])
            except ValueError:
                names[f"tag_{int(value)}_dim{dim}"] = np.array([int(value), dim])
    out = meshio.Mesh(points, blocks, field_data=names,
                      cell_data={"gmsh:physical": physical, "gmsh:geometrical": physical})
    meshio.write(target, out, file_format="gmsh22", binary=False)


def _found(result: MeshResult) -> tuple[set[int], set[int], tuple[float, ...]]:
    part = result.main
    comm = part.mesh.comm
    cells = set().union(*comm.allgather({int(v) for v in part.cell_tags.values}))
    facets = set().union(*comm.allgather({int(v) for v in part.facet_tags.values}))
    x = part.mesh.geometry.x
    lo = x.min(axis=0) if x.size else np.full(3, np.inf)
    hi = x.max(axis=0) if x.size else np.full(3, -np.inf)
    lo_all, hi_all = np.empty(3), np.empty(3)
    comm.Allreduce(np.ascontiguousarray(lo, dtype=float), lo_all, op=MPI.MIN)
    comm.Allreduce(np.ascontiguousarray(hi, dtype=float), hi_all, op=MPI.MAX)
    return cells, facets, (lo_all[0], hi_all[0], lo_all[1], hi_all[1])


def check_tags(result: MeshResult, plan_kind: str, path: Path) -> None:
    """Refuse a mesh without a tag the plan needs; the message names it and the tags found."""
    need_cells, need_facets = REQUIRED_TAGS[plan_kind]
    cells, facets, _ = _found(result)
    missing = ([_tag_name(CellTag, c) for c in sorted(need_cells - cells)]
               + [_tag_name(FacetTag, f) for f in sorted(need_facets - facets)])
    if missing:
        found = ([f"cells {_tag_name(CellTag, c)}" for c in sorted(cells)]
                 + [f"facets {_tag_name(FacetTag, f)}" for f in sorted(facets)])
        raise SceneError(f"mesh.file = '{path}' lacks the tag{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(missing)} that a {plan_kind.replace('_', '-')} scene needs; "
                         f"found: {', '.join(found) or 'none'}")


def check_extent(result: MeshResult, radius: float, thickness: float, length: float,
                 plan_kind: str, path: Path, rel: float = 1e-6) -> None:
    """The mesh must span the scene's tube: r from 0 to R (+ h_s with a wall), z from 0 to L."""
    _, _, (r0, r1, z0, z1) = _found(result)
    outer = radius + (thickness if plan_kind == "coupled" else 0.0)
    scale = max(outer, length)
    if max(abs(r0), abs(r1 - outer), abs(z0), abs(z1 - length)) > rel * scale:
        raise SceneError(f"mesh.file = '{path}' spans x[0] ∈ [{r0:.6g}, {r1:.6g}], x[1] ∈ "
                         f"[{z0:.6g}, {z1:.6g}] (units of ℓ) but the scene's geometry is x[0] ∈ "
                         f"[0, {outer:.6g}], x[1] ∈ [0, {length:.6g}]: set geometry.radius, "
                         "wall_thickness and length to the mesh's (or mesh the scene)")


def read_mesh_file(path: str | Path, kind: str, plan_kind: str, comm: MPI.Comm = MPI.COMM_WORLD,
                   geometry: tuple[float, float, float] | None = None) -> MeshResult:
    """Read, distribute and check a scene's mesh file; collective.

    `geometry` = (R, h_s, L) in ℓ checks that the mesh spans the scene's tube.
    """
    path = Path(path)
    if plan_kind not in REQUIRED_TAGS:
        raise SceneError(f"mesh.file is read by fluid and coupled scenes; this scene is "
                         f"{plan_kind.replace('_', '-')} (remove mesh.file)")
    error = None
    if comm.rank == 0 and not path.is_file():
        error = f"mesh.file = '{path}' does not exist"
    error = comm.bcast(error, root=0)
    if error:
        raise SceneError(error)
    if path.suffix.lower() in GMSH_SUFFIXES:
        result = _read_msh_collectively(path, kind, comm)
    else:
        tmp = comm.bcast(tempfile.mkdtemp(prefix="sw-mesh-") if comm.rank == 0 else None, root=0)
        target = Path(tmp) / f"{path.stem}.msh"
        error = None
        if comm.rank == 0:
            try:
                _to_msh22(path, target)
            except SceneError as exc:
                error = str(exc)
        error = comm.bcast(error, root=0)
        if error:
            raise SceneError(error)
        try:
            result = _read_msh_collectively(target, kind, comm)
        finally:
            comm.barrier()
            if comm.rank == 0:
                import shutil

                shutil.rmtree(tmp, ignore_errors=True)
    check_tags(result, plan_kind, path)
    if geometry is not None:
        check_extent(result, *geometry, plan_kind, path)
    return result


def _read_msh_collectively(path: Path, kind: str, comm: MPI.Comm) -> MeshResult:
    try:
        return read_msh(path, kind=kind, comm=comm)
    except RuntimeError as exc:  # gmsh's failure, already reported on every rank
        raise SceneError(f"mesh.file = '{path}': {exc}") from None


def convert(msh: Path, formats: list[str], out_dir: Path) -> list[Path]:
    """Write the gmsh file `msh` in each meshio format of `formats` (by file suffix or name)."""
    import meshio

    mesh = meshio.read(msh)
    tags = mesh.cell_data.get("gmsh:physical") or [np.zeros(len(b.data), np.int32)
                                                   for b in mesh.cells]
    merged: dict[str, tuple[list, list]] = {}  # one block per cell type: some formats need it
    for block, block_tags in zip(mesh.cells, tags, strict=True):
        cells, values = merged.setdefault(block.type, ([], []))
        cells.append(block.data)
        values.append(np.asarray(block_tags, dtype=np.int32))
    blocks = [(t, np.vstack(c)) for t, (c, _) in merged.items()]
    data = {"cell_tags": [np.concatenate(v) for _, v in merged.values()]}
    written = []
    for fmt in formats:
        suffix = fmt if fmt.startswith(".") else f".{fmt}"
        target = out_dir / f"{msh.stem}{suffix}"
        out = meshio.Mesh(mesh.points, blocks, cell_data=data)
        try:
            meshio.write(target, out)
        except Exception as exc:
            raise SceneError(f"--format {fmt}: meshio cannot write it: {exc}") from None
        written.append(target)
    return written
