"""gmsh builders for the tube (axisymmetric or planar), the solid layer alone, and a box.

All lengths are in units of ℓ = γ_s/G0 (see `soft_wetting.mesh.scene` for the SI adapters).
The gmsh model is built on rank 0 of ``comm`` and distributed by `dolfinx.io.gmsh.model_to_mesh`;
triangles of order 1. Tags and coordinates are described in `soft_wetting.mesh.tags`.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import soft_wetting._petsc  # noqa: F401  (PETSc/dolfinx load order)

# isort: split

import gmsh
from dolfinx.io import gmsh as dolfinx_gmsh
from dolfinx.mesh import GhostMode, create_cell_partitioner
from mpi4py import MPI

from soft_wetting.mesh.result import MeshResult, TaggedMesh
from soft_wetting.mesh.sizing import MeshSizes, SizeField, tube_size_field
from soft_wetting.mesh.tags import CellTag, FacetTag, PointTag
from soft_wetting.reporting import LOG

KINDS = ("axisymmetric", "planar")
TUBE_PARTS = ("fluid", "solid")


@contextmanager
def _gmsh_model(name: str) -> Iterator[None]:
    """A fresh gmsh model; initialises (and later finalises) gmsh only if nobody else did."""
    started = not gmsh.isInitialized()
    if started:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add(name)
    try:
        yield
    finally:
        gmsh.model.remove()
        if started:
            gmsh.finalize()


class _Model:
    """Points, lines and surfaces of the built-in geo kernel, then named physical groups."""

    def __init__(self) -> None:
        self.groups: list[tuple[int, list[int], int, str]] = []
        self._points: dict[tuple[float, float], int] = {}

    def point(self, x: float, y: float) -> int:
        key = (float(x), float(y))
        if key not in self._points:
            self._points[key] = gmsh.model.geo.addPoint(x, y, 0.0)
        return self._points[key]

    def line(self, a: tuple[float, float], b: tuple[float, float]) -> int:
        return gmsh.model.geo.addLine(self.point(*a), self.point(*b))

    def surface(self, oriented_curves: Sequence[int]) -> int:
        loop = gmsh.model.geo.addCurveLoop(list(oriented_curves))
        return gmsh.model.geo.addPlaneSurface([loop])

    def group(self, dim: int, entities: Sequence[int], tag: int, name: str) -> None:
        self.groups.append((dim, list(entities), int(tag), name))

    def finish(self) -> None:
        gmsh.model.geo.synchronize()
        for dim, entities, tag, name in self.groups:
            gmsh.model.addPhysicalGroup(dim, entities, tag=tag, name=name)


def _mesh_and_distribute(comm: MPI.Comm, name: str, kind: str, size_field: SizeField | None,
                         make_model: Callable[[], None]) -> tuple[TaggedMesh, bytes | None]:
    """Build the model on rank 0, mesh it with ``size_field`` and distribute it over ``comm``.

    Without a size field the model must already hold its mesh (read from a file).
    """
    msh: bytes | None = None
    if comm.rank == 0:
        with _gmsh_model(name):
            error = ""
            start = time.perf_counter()
            try:
                make_model()
                if size_field is not None:
                    _set_mesh_options(size_field)
                    try:
                        gmsh.model.mesh.generate(2)
                    finally:
                        gmsh.model.mesh.removeSizeCallback()
                msh = _msh_bytes()
            except Exception as exc:  # report on every rank instead of hanging the others
                error = f"gmsh failed on {name!r}: {exc}"
            comm.bcast(error, root=0)
            if error:
                raise RuntimeError(error)
            LOG.debug("gmsh meshed %s in %.2f s", name, time.perf_counter() - start)
            data = dolfinx_gmsh.model_to_mesh(gmsh.model, comm, 0, gdim=2,
                                              partitioner=_partitioner(comm))
    else:
        error = comm.bcast(None, root=0)
        if error:
            raise RuntimeError(error)
        data = dolfinx_gmsh.model_to_mesh(None, comm, 0, gdim=2, partitioner=_partitioner(comm))
    data.cell_tags.name = "cell_tags"
    data.facet_tags.name = "facet_tags"
    if data.ridge_tags is not None:
        data.ridge_tags.name = "point_tags"
    names = {group_name: int(group.tag) for group_name, group in data.physical_groups.items()}
    part = TaggedMesh(name=name, kind=kind, mesh=data.mesh, cell_tags=data.cell_tags,
                      facet_tags=data.facet_tags, point_tags=data.ridge_tags, names=names,
                      size_field=size_field)
    return part, msh


def _partitioner(comm: MPI.Comm):
    """Ghost the cells across shared facets: interior-facet (dS) integrals over the interface and
    the meniscus need both neighbours of a facet on its rank, and so do the fluid and solid
    submeshes to pair their interface vertices locally."""
    return create_cell_partitioner(GhostMode.shared_facet, 2) if comm.size > 1 else None


def _set_mesh_options(size_field: SizeField) -> None:
    """Sizes come only from ``size_field``; one thread so that the mesh is reproducible."""
    gmsh.option.setNumber("General.NumThreads", 1)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size_field.bulk)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay: well-shaped graded triangles
    gmsh.option.setNumber("Mesh.ElementOrder", 1)
    gmsh.option.setNumber("Mesh.Binary", 0)
    gmsh.model.mesh.setSizeCallback(lambda dim, tag, x, y, z, lc: min(lc, size_field(x, y)))


def _msh_bytes() -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.msh"
        gmsh.write(str(path))
        return path.read_bytes()


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}; allowed: {', '.join(KINDS)}")


def _check_positive(**values: float) -> None:
    for key, value in values.items():
        if not value > 0.0:
            raise ValueError(f"{key} = {value!r} must be > 0")


def _tube_model(radius: float, thickness: float, length: float, zm: float, kind: str,
                with_fluid: bool, with_solid: bool) -> Callable[[], None]:
    R, h, L = radius, thickness, length

    def make() -> None:
        m = _Model()
        wall_low = m.line((R, 0.0), (R, zm))
        wall_high = m.line((R, zm), (R, L))
        if with_fluid:
            inlet = m.line((0.0, 0.0), (R, 0.0))
            outlet = m.line((R, L), (0.0, L))
            axis_high = m.line((0.0, L), (0.0, zm))
            axis_low = m.line((0.0, zm), (0.0, 0.0))
            meniscus = m.line((0.0, zm), (R, zm))
            liquid = m.surface([inlet, wall_low, -meniscus, axis_low])
            ambient = m.surface([meniscus, wall_high, outlet, axis_high])
            m.group(2, [liquid, ambient], CellTag.FLUID, "fluid")
            m.group(1, [axis_low, axis_high], FacetTag.AXIS,
                    "axis" if kind == "axisymmetric" else "symmetry")
            m.group(1, [inlet], FacetTag.INLET, "inlet")
            m.group(1, [outlet], FacetTag.OUTLET, "outlet")
            m.group(1, [meniscus], FacetTag.MENISCUS, "meniscus")
        if with_solid:
            solid_inlet = m.line((R, 0.0), (R + h, 0.0))
            outer = m.line((R + h, 0.0), (R + h, L))
            solid_outlet = m.line((R + h, L), (R, L))
            solid = m.surface([solid_inlet, outer, solid_outlet, -wall_high, -wall_low])
            m.group(2, [solid], CellTag.SOLID, "solid")
            m.group(1, [outer], FacetTag.OUTER_WALL, "outer_wall")
            m.group(1, [solid_inlet], FacetTag.SOLID_INLET_END, "solid_inlet_end")
            m.group(1, [solid_outlet], FacetTag.SOLID_OUTLET_END, "solid_outlet_end")
        m.group(1, [wall_low, wall_high], FacetTag.INTERFACE, "interface")
        m.group(0, [m.point(R, zm)], PointTag.CONTACT_LINE, "contact_line")
        m.finish()

    return make


def tube(radius: float, wall_thickness: float, length: float, meniscus_z: float,
         sizes: MeshSizes, *, kind: str = "axisymmetric", conforming: bool = True,
         parts: Sequence[str] = TUBE_PARTS, comm: MPI.Comm = MPI.COMM_WORLD) -> MeshResult:
    """The tube: fluid 0 ≤ x[0] ≤ R, soft wall R ≤ x[0] ≤ R + h_s, 0 ≤ x[1] ≤ L (lengths in ℓ).

    Conforming: one mesh ("tube", both cell tags) plus its "fluid" and "solid" submeshes, which
    share the interface vertices. Otherwise the parts are meshed separately (same size field).
    ``parts`` = ("fluid",) gives the fluid alone (its "interface" is then a rigid wall).
    """
    _check_kind(kind)
    _check_positive(radius=radius, wall_thickness=wall_thickness, length=length)
    if not 0.0 < meniscus_z < length:
        raise ValueError(f"meniscus_z = {meniscus_z!r} must lie in (0, length = {length!r})")
    unknown = set(parts) - set(TUBE_PARTS)
    if unknown or not parts:
        raise ValueError(f"parts = {tuple(parts)!r}; allowed: a non-empty subset of {TUBE_PARTS}")
    field = tube_size_field(radius, length, meniscus_z, sizes)
    geometry = (radius, wall_thickness, length, meniscus_z, kind)
    if conforming and len(set(parts)) == 2:
        whole, msh = _mesh_and_distribute(comm, "tube", kind, field,
                                          _tube_model(*geometry, True, True))
        return MeshResult(
            parts={"tube": whole, "fluid": whole.submesh(CellTag.FLUID, "fluid"),
                   "solid": whole.submesh(CellTag.SOLID, "solid")},
            conforming=True, msh={"tube": msh} if msh is not None else {})
    result = MeshResult(parts={}, conforming=False)
    for part_name in TUBE_PARTS:
        if part_name in parts:
            part, msh = _mesh_and_distribute(
                comm, part_name, kind, field,
                _tube_model(*geometry, part_name == "fluid", part_name == "solid"))
            result.parts[part_name] = part
            if msh is not None:
                result.msh[part_name] = msh
    return result


def solid_layer(thickness: float, length: float, load_position: float, sizes: MeshSizes, *,
                kind: str = "planar", inner_radius: float | None = None,
                comm: MPI.Comm = MPI.COMM_WORLD) -> MeshResult:
    """The solid alone, refined around ``load_position`` on its free surface (lengths in ℓ).

    Planar: the plane-strain layer 0 ≤ x ≤ L, 0 ≤ y ≤ h, bonded at y = 0, free at y = h, load point
    (load_position, h). Axisymmetric: the tube's annulus R ≤ r ≤ R + h with ``inner_radius`` R, free
    at r = R, load point (R, load_position). Tags: FREE_SURFACE, BONDED, SOLID_*_END, CONTACT_LINE.
    """
    _check_kind(kind)
    _check_positive(thickness=thickness, length=length)
    if not 0.0 < load_position < length:
        raise ValueError(f"load_position = {load_position!r} must lie in (0, length = {length!r})")
    if kind == "axisymmetric":
        if inner_radius is None or not inner_radius > 0.0:
            raise ValueError(f"inner_radius = {inner_radius!r}: an axisymmetric layer needs R > 0")
        return tube(inner_radius, thickness, length, load_position, sizes, kind=kind,
                    parts=("solid",), comm=comm)
    h, L, x0 = thickness, length, load_position
    field = (SizeField(sizes.bulk, sizes.grading)
             .with_point(x0, h, sizes.contact_line, sizes.refine_radius)
             .with_segment((0.0, h), (L, h), sizes.wall))

    def make() -> None:
        m = _Model()
        bottom = m.line((0.0, 0.0), (L, 0.0))
        right = m.line((L, 0.0), (L, h))
        top_right = m.line((L, h), (x0, h))
        top_left = m.line((x0, h), (0.0, h))
        left = m.line((0.0, h), (0.0, 0.0))
        layer = m.surface([bottom, right, top_right, top_left, left])
        m.group(2, [layer], CellTag.SOLID, "solid")
        m.group(1, [bottom], FacetTag.BONDED, "bonded")
        m.group(1, [top_right, top_left], FacetTag.FREE_SURFACE, "free_surface")
        m.group(1, [left], FacetTag.SOLID_INLET_END, "solid_inlet_end")
        m.group(1, [right], FacetTag.SOLID_OUTLET_END, "solid_outlet_end")
        m.group(0, [m.point(x0, h)], PointTag.CONTACT_LINE, "contact_line")
        m.finish()

    part, msh = _mesh_and_distribute(comm, "solid", kind, field, make)
    return MeshResult(parts={"solid": part}, conforming=False,
                      msh={"solid": msh} if msh is not None else {})


def box(width: float, height: float, size: float, *, kind: str = "planar",
        refine_circle: tuple[float, float, float] | None = None, fine_size: float | None = None,
        band: float = 0.0, grading: float = 0.25,
        comm: MPI.Comm = MPI.COMM_WORLD) -> MeshResult:
    """The fluid box 0 ≤ x[0] ≤ W, 0 ≤ x[1] ≤ H for drops and bubbles (lengths in ℓ).

    Uniform at ``size``, or refined to ``fine_size`` within ``band`` of the circle
    ``refine_circle`` = (x_c, y_c, radius) (a drop's initial interface), graded to ``size``.
    With kind "axisymmetric" the LEFT side x[0] = 0 is the axis.
    """
    _check_kind(kind)
    _check_positive(width=width, height=height, size=size)
    W, H = width, height
    field = SizeField(size, grading)
    if refine_circle is not None:
        if fine_size is None:
            raise ValueError("refine_circle needs fine_size")
        _check_positive(fine_size=fine_size, circle_radius=refine_circle[2])
        field = field.with_circle(refine_circle[:2], refine_circle[2], fine_size, band)

    def make() -> None:
        m = _Model()
        bottom = m.line((0.0, 0.0), (W, 0.0))
        right = m.line((W, 0.0), (W, H))
        top = m.line((W, H), (0.0, H))
        left = m.line((0.0, H), (0.0, 0.0))
        cells = m.surface([bottom, right, top, left])
        m.group(2, [cells], CellTag.FLUID, "fluid")
        m.group(1, [bottom], FacetTag.BOTTOM, "bottom")
        m.group(1, [right], FacetTag.RIGHT, "right")
        m.group(1, [top], FacetTag.TOP, "top")
        m.group(1, [left], FacetTag.LEFT, "left")
        m.finish()

    part, msh = _mesh_and_distribute(comm, "box", kind, field, make)
    return MeshResult(parts={"box": part}, conforming=False,
                      msh={"box": msh} if msh is not None else {})


def read_msh(path: str | Path, *, kind: str = "axisymmetric", comm: MPI.Comm = MPI.COMM_WORLD,
             submeshes: bool = True) -> MeshResult:
    """A stored gmsh file (e.g. ``meshes/tube_axisymmetric.msh``) as a `MeshResult`.

    A mesh with both FLUID and SOLID cells becomes a conforming "tube" with its "fluid" and
    "solid" submeshes (unless ``submeshes`` is False); otherwise its part is named after its only
    cell tag ("fluid" or "solid").
    """
    _check_kind(kind)
    path = Path(path)

    def load() -> None:
        if not path.is_file():
            raise FileNotFoundError(f"no such mesh file: {path}")
        gmsh.merge(str(path))

    part, msh = _mesh_and_distribute(comm, path.stem, kind, None, load)
    cell_values = {name: value for name, value in part.names.items() if value < 10}
    if set(cell_values.values()) == {CellTag.FLUID, CellTag.SOLID}:
        part.name = "tube"
        parts = {"tube": part}
        if submeshes:
            parts["fluid"] = part.submesh(CellTag.FLUID, "fluid")
            parts["solid"] = part.submesh(CellTag.SOLID, "solid")
        return MeshResult(parts=parts, conforming=True,
                          msh={"tube": msh} if msh is not None else {})
    part.name = next(iter(cell_values)) if len(cell_values) == 1 else path.stem
    return MeshResult(parts={part.name: part}, conforming=False,
                      msh={part.name: msh} if msh is not None else {})
