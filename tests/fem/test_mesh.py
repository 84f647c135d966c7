"""Mesh builders: tags, measures, shared interface, parallel invariance, sizes, output, scenes.

The domains are polygons tiled exactly by straight-sided triangles, and x is linear on each
triangle, so areas, lengths and r-weighted integrals are exact up to round-off (tolerance 1e-10
relative). Meshes are coarse (0.25-1 ℓ on a 10 ℓ tube) so that each builds in well under a second.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

# isort: split

import numpy as np
import pytest
import ufl
from dolfinx import fem
from dolfinx.io import XDMFFile
from dolfinx.mesh import compute_midpoints, entities_to_geometry
from mpi4py import MPI

from soft_wetting.config.schema import Fluid, Geometry, Mesh, Scene, Solid
from soft_wetting.mesh import (
    CellTag,
    FacetTag,
    MeshSizes,
    PointTag,
    SizeField,
    TaggedMesh,
    box,
    build_for_scene,
    read_msh,
    scaled_geometry,
    solid_layer,
    tube,
    write_mesh,
)
from soft_wetting.mesh.tiny import TINY

R, H, L, ZM = 5.0, 2.0, 10.0, 4.0
SIZES = MeshSizes(contact_line=0.25, interface=0.5, wall=0.5, bulk=1.0, refine_radius=1.0)
EXACT = 1e-10  # relative: round-off only (see the module docstring)


def integrate(part: TaggedMesh, integrand, measure: str, tag: int | None = None) -> float:
    """∫ integrand over cells ("dx"), boundary facets ("ds") or interior facets ("dS") with tag."""
    tags = part.cell_tags if measure == "dx" else part.facet_tags
    m = ufl.Measure(measure, domain=part.mesh, subdomain_data=tags)
    m = m if tag is None else m(int(tag))
    x = ufl.SpatialCoordinate(part.mesh)
    value = fem.assemble_scalar(fem.form(integrand(x) * m))
    return part.mesh.comm.allreduce(value, op=MPI.SUM)


def r_weight(x):
    return x[0]


def one(x):
    return 1.0 + 0.0 * x[0]


def gathered_midpoints(part: TaggedMesh, tag: int) -> np.ndarray:
    """Midpoints of the owned facets with ``tag`` on all ranks, sorted (identical on every rank)."""
    facets = part.owned_tagged_facets(tag)
    mid = compute_midpoints(part.mesh, part.mesh.topology.dim - 1, facets)[:, :2]
    everything = np.vstack(part.mesh.comm.allgather(mid))
    return everything[np.lexsort((everything[:, 1], everything[:, 0]))]


@pytest.fixture(scope="module")
def conforming():
    return tube(R, H, L, ZM, SIZES, kind="axisymmetric", comm=MPI.COMM_WORLD)


@pytest.fixture(scope="module")
def separate():
    return tube(R, H, L, ZM, SIZES, kind="axisymmetric", conforming=False, comm=MPI.COMM_WORLD)


def test_tags_present_and_consistent(conforming):
    report = conforming.report()
    assert set(conforming.parts) == {"tube", "fluid", "solid"}
    whole = report["tube"]
    assert whole["cells_per_tag"]["fluid"] + whole["cells_per_tag"]["solid"] == whole["cells"]
    assert report["fluid"]["cells"] == whole["cells_per_tag"]["fluid"]
    assert report["solid"]["cells"] == whole["cells_per_tag"]["solid"]
    expected = {"axis": FacetTag.AXIS, "inlet": FacetTag.INLET, "outlet": FacetTag.OUTLET,
                "interface": FacetTag.INTERFACE, "outer_wall": FacetTag.OUTER_WALL,
                "solid_inlet_end": FacetTag.SOLID_INLET_END,
                "solid_outlet_end": FacetTag.SOLID_OUTLET_END, "meniscus": FacetTag.MENISCUS}
    for name, value in expected.items():
        assert conforming.main.names[name] == value
        assert whole["facets_per_tag"][name] > 0, name
    assert conforming.main.names["fluid"] == CellTag.FLUID
    assert conforming.main.names["contact_line"] == PointTag.CONTACT_LINE
    # each side keeps its own boundaries plus the interface, and nothing of the other side
    assert set(report["fluid"]["facets_per_tag"]) == {"axis", "inlet", "outlet", "interface",
                                                      "meniscus"}
    assert set(report["solid"]["facets_per_tag"]) == {"interface", "outer_wall",
                                                      "solid_inlet_end", "solid_outlet_end"}
    for side in ("fluid", "solid"):
        for name, count in report[side]["facets_per_tag"].items():
            assert count == whole["facets_per_tag"][name], (side, name)


def test_axisymmetric_measures(conforming):
    whole, fluid, solid = (conforming.parts[k] for k in ("tube", "fluid", "solid"))
    fluid_volume = R**2 * L / 2  # ∫ r dA over 0<r<R, 0<z<L (the tube volume / 2π)
    solid_volume = ((R + H) ** 2 - R**2) * L / 2
    assert integrate(whole, r_weight, "dx", CellTag.FLUID) == pytest.approx(fluid_volume, EXACT)
    assert integrate(whole, r_weight, "dx", CellTag.SOLID) == pytest.approx(solid_volume, EXACT)
    assert integrate(fluid, r_weight, "dx") == pytest.approx(fluid_volume, EXACT)
    assert integrate(solid, r_weight, "dx") == pytest.approx(solid_volume, EXACT)
    # the interface is interior in the tube and a boundary of each submesh
    assert integrate(whole, one, "dS", FacetTag.INTERFACE) == pytest.approx(L, EXACT)
    assert integrate(whole, one, "dS", FacetTag.MENISCUS) == pytest.approx(R, EXACT)
    for side in (fluid, solid):
        assert integrate(side, one, "ds", FacetTag.INTERFACE) == pytest.approx(L, EXACT)
        assert integrate(side, r_weight, "ds", FacetTag.INTERFACE) == pytest.approx(R * L, EXACT)
    lengths = {FacetTag.AXIS: L, FacetTag.INLET: R, FacetTag.OUTLET: R, FacetTag.OUTER_WALL: L,
               FacetTag.SOLID_INLET_END: H, FacetTag.SOLID_OUTLET_END: H}
    for tag, length in lengths.items():
        assert integrate(whole, one, "ds", tag) == pytest.approx(length, EXACT), tag.name
    assert integrate(whole, r_weight, "ds", FacetTag.AXIS) == pytest.approx(0.0, abs=1e-12)
    assert integrate(fluid, one, "dS", FacetTag.MENISCUS) == pytest.approx(R, EXACT)


def test_interface_shared_by_submeshes(conforming):
    fluid, solid = conforming.fluid, conforming.solid
    on_fluid = gathered_midpoints(fluid, FacetTag.INTERFACE)
    on_solid = gathered_midpoints(solid, FacetTag.INTERFACE)
    assert on_fluid.shape == on_solid.shape and on_fluid.shape[0] > 0
    np.testing.assert_allclose(on_fluid, on_solid, rtol=0, atol=1e-12)
    np.testing.assert_allclose(on_fluid[:, 0], R, rtol=0, atol=1e-12)
    # the submesh cells map back to parent cells with the right tag
    parent_cells = fluid.parent.cell_map.sub_topology_to_topology(fluid.owned_cells(), False)
    tagged = conforming.main.cell_tags
    assert np.all(np.isin(parent_cells, tagged.indices[tagged.values == CellTag.FLUID]))


def test_interface_vertex_pairs(conforming, separate):
    fluid_vertices, solid_vertices = conforming.interface_vertex_pairs()
    fluid, solid = conforming.fluid, conforming.solid
    x_fluid = fluid.mesh.geometry.x[_vertex_nodes(fluid, fluid_vertices)]
    x_solid = solid.mesh.geometry.x[_vertex_nodes(solid, solid_vertices)]
    np.testing.assert_allclose(x_fluid, x_solid, rtol=0, atol=1e-14)
    np.testing.assert_allclose(x_fluid[:, 0], R, rtol=0, atol=1e-12)
    parent = conforming.main.mesh
    local = fluid.parent.vertex_map.sub_topology_to_topology(fluid_vertices, False)
    global_ids = parent.topology.index_map(0).local_to_global(np.asarray(local, dtype=np.int32))
    paired = set(np.concatenate(parent.comm.allgather(global_ids)).tolist())
    n_facets = conforming.report()["fluid"]["facets_per_tag"]["interface"]
    # an open curve of n facets has n + 1 vertices; every one is paired on some rank
    assert len(paired) == n_facets + 1
    with pytest.raises(ValueError, match="conforming"):
        separate.interface_vertex_pairs()


def test_contact_line_vertex(conforming, separate):
    for part in (conforming.main, conforming.fluid, conforming.solid, separate.fluid,
                 separate.solid):
        vertices = part.point_tags.find(PointTag.CONTACT_LINE)
        owned = vertices[vertices < part.mesh.topology.index_map(0).size_local]
        x = part.mesh.geometry.x
        # vertex index ≠ geometry node index in general: go through the vertex→node map
        nodes = _vertex_nodes(part, owned)
        coords = np.vstack(part.mesh.comm.allgather(x[nodes, :2]))
        np.testing.assert_allclose(coords, [[R, ZM]], atol=1e-12)


def _vertex_nodes(part: TaggedMesh, vertices: np.ndarray) -> np.ndarray:
    part.mesh.topology.create_connectivity(0, part.mesh.topology.dim)
    return entities_to_geometry(part.mesh, 0, vertices).reshape(-1)


def test_separate_meshes_measures(separate):
    assert not separate.conforming and set(separate.parts) == {"fluid", "solid"}
    assert integrate(separate.fluid, r_weight, "dx") == pytest.approx(R**2 * L / 2, EXACT)
    assert integrate(separate.solid, r_weight, "dx") == pytest.approx(
        ((R + H) ** 2 - R**2) * L / 2, EXACT)
    for side in (separate.fluid, separate.solid):
        assert integrate(side, one, "ds", FacetTag.INTERFACE) == pytest.approx(L, EXACT)
    assert set(separate.msh) == ({"fluid", "solid"} if MPI.COMM_WORLD.rank == 0 else set())


def test_planar_tube_areas():
    result = tube(R, H, L, ZM, SIZES, kind="planar")
    assert result.main.names["symmetry"] == FacetTag.SYMMETRY == FacetTag.AXIS
    assert result.main.kind == result.fluid.kind == "planar"
    assert integrate(result.fluid, one, "dx") == pytest.approx(R * L, EXACT)
    assert integrate(result.solid, one, "dx") == pytest.approx(H * L, EXACT)
    assert integrate(result.fluid, one, "ds", FacetTag.SYMMETRY) == pytest.approx(L, EXACT)


def test_one_rank_and_all_ranks_agree(conforming):
    """The same gmsh mesh on COMM_SELF and on COMM_WORLD: identical global numbers."""
    alone = tube(R, H, L, ZM, SIZES, kind="axisymmetric", comm=MPI.COMM_SELF)
    assert alone.report() == conforming.report()
    for name in ("fluid", "solid"):
        assert integrate(alone.parts[name], r_weight, "dx") == pytest.approx(
            integrate(conforming.parts[name], r_weight, "dx"), EXACT)
    np.testing.assert_allclose(gathered_midpoints(alone.fluid, FacetTag.INTERFACE),
                               gathered_midpoints(conforming.fluid, FacetTag.INTERFACE), atol=1e-12)


def test_sizes_follow_the_size_field():
    """Cell diameters track the target size; the contact-line size is reached.

    gmsh's frontal-Delaunay aims at edges within [1/√2, √2] of the target size; the diameter is the
    longest edge, and the target at a cell's midpoint differs from the one along its edges by
    about grading·h/2 ≈ 12 %: hence [0.6, 1.6]. Where the target is uniform (within the refine
    radius) near-equilateral cells give a median diameter within 15 % of the request.
    """
    sizes = MeshSizes(contact_line=0.1, interface=0.2, wall=0.3, bulk=1.0, refine_radius=1.0)
    part = tube(R, H, L, ZM, sizes).main
    cells = part.owned_cells()
    h = part.mesh.h(2, cells)
    mid = compute_midpoints(part.mesh, 2, cells)
    ratio = h / part.size_field.evaluate(mid)
    comm = part.mesh.comm
    assert comm.allreduce(ratio.min(), op=MPI.MIN) > 0.6
    assert comm.allreduce(ratio.max(), op=MPI.MAX) < 1.6
    near = np.hypot(mid[:, 0] - R, mid[:, 1] - ZM) < 0.5 * sizes.refine_radius
    h_near = np.concatenate(comm.allgather(h[near]))
    assert h_near.size > 20
    assert np.median(h_near) == pytest.approx(sizes.contact_line, rel=0.15)
    far = np.concatenate(comm.allgather(h[np.abs(mid[:, 1] - ZM) > 5.0]))
    assert far.size == 0 or np.median(far) > 3 * sizes.contact_line


def test_size_field_formula():
    field = SizeField(bulk=2.0, grading=0.5).with_point(0.0, 0.0, 0.1, 1.0).with_segment(
        (0.0, 5.0), (4.0, 5.0), 0.3)
    points = np.array([[0.5, 0.0], [3.0, 0.0], [2.0, 5.0], [6.0, 5.0], [30.0, 30.0]])
    expected = [0.1, 0.1 + 0.5 * 2.0, 0.3, 0.3 + 0.5 * 2.0, 2.0]
    np.testing.assert_allclose(field.evaluate(points), expected)
    assert [field(*p) for p in points] == pytest.approx(expected)
    with pytest.raises(ValueError, match="contact_line"):
        MeshSizes(contact_line=0.0)


def test_planar_solid_layer():
    result = solid_layer(H, L, ZM, SIZES, kind="planar")
    layer = result.solid
    assert set(result.parts) == {"solid"} and layer.kind == "planar"
    assert integrate(layer, one, "dx") == pytest.approx(H * L, EXACT)
    assert integrate(layer, one, "ds", FacetTag.FREE_SURFACE) == pytest.approx(L, EXACT)
    assert integrate(layer, one, "ds", FacetTag.BONDED) == pytest.approx(L, EXACT)
    assert integrate(layer, one, "ds", FacetTag.SOLID_INLET_END) == pytest.approx(H, EXACT)
    # the free surface is y = h: ∫ y ds over it is h·L
    assert integrate(layer, lambda x: x[1], "ds", FacetTag.FREE_SURFACE) == pytest.approx(H * L,
                                                                                          EXACT)
    assert integrate(layer, lambda x: x[1], "ds", FacetTag.BONDED) == pytest.approx(0.0, abs=1e-12)


def test_axisymmetric_solid_layer():
    layer = solid_layer(H, L, ZM, SIZES, kind="axisymmetric", inner_radius=R).solid
    assert integrate(layer, r_weight, "dx") == pytest.approx(((R + H) ** 2 - R**2) * L / 2, EXACT)
    assert integrate(layer, r_weight, "ds", FacetTag.FREE_SURFACE) == pytest.approx(R * L, EXACT)
    with pytest.raises(ValueError, match="inner_radius"):
        solid_layer(H, L, ZM, SIZES, kind="axisymmetric")


def test_box_uniform_and_refined():
    uniform = box(4.0, 3.0, 0.5).main
    assert integrate(uniform, one, "dx") == pytest.approx(12.0, EXACT)
    for tag, length in ((FacetTag.BOTTOM, 4.0), (FacetTag.TOP, 4.0), (FacetTag.LEFT, 3.0),
                        (FacetTag.RIGHT, 3.0)):
        assert integrate(uniform, one, "ds", tag) == pytest.approx(length, EXACT)
    refined = box(4.0, 3.0, 0.5, kind="axisymmetric", refine_circle=(0.0, 0.0, 1.5),
                  fine_size=0.1, band=0.2).main
    # ∫ r dA over the box = W² H / 2
    assert integrate(refined, r_weight, "dx") == pytest.approx(4.0**2 * 3.0 / 2, EXACT)
    cells = refined.owned_cells()
    mid = compute_midpoints(refined.mesh, 2, cells)
    h = refined.mesh.h(2, cells)
    on_circle = np.abs(np.hypot(mid[:, 0], mid[:, 1]) - 1.5) < 0.1
    h_circle = np.concatenate(refined.mesh.comm.allgather(h[on_circle]))
    assert np.median(h_circle) == pytest.approx(0.1, rel=0.15)  # as in the tube size test


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="meniscus_z"):
        tube(R, H, L, L, SIZES)
    with pytest.raises(ValueError, match="kind"):
        tube(R, H, L, ZM, SIZES, kind="spherical")
    with pytest.raises(ValueError, match="parts"):
        tube(R, H, L, ZM, SIZES, parts=("air",))
    with pytest.raises(RuntimeError, match="no such mesh file"):  # on every rank, no hang
        read_msh("meshes/does_not_exist.msh")


def test_write_and_read_back(conforming, mpi_tmp_path):
    paths = write_mesh(conforming, mpi_tmp_path)
    assert {"tube.msh", "tube.xdmf", "fluid.xdmf", "solid.xdmf", "mesh_report.json"} <= set(paths)
    comm = MPI.COMM_WORLD
    with XDMFFile(comm, str(paths["solid.xdmf"]), "r") as xdmf:
        mesh = xdmf.read_mesh(name="mesh")
        mesh.topology.create_connectivity(1, 2)
        facet_tags = xdmf.read_meshtags(mesh, name="facet_tags")
    part = TaggedMesh("solid", "axisymmetric", mesh, facet_tags, facet_tags,
                      names=conforming.solid.names)
    assert integrate(part, one, "ds", FacetTag.INTERFACE) == pytest.approx(L, EXACT)
    assert integrate(part, one, "ds", FacetTag.OUTER_WALL) == pytest.approx(L, EXACT)
    again = read_msh(paths["tube.msh"], kind="axisymmetric")
    # the ASCII .msh keeps 16 significant digits: sizes agree to round-off, counts exactly
    _assert_same_report(again.report(), conforming.report(), rel=1e-12)


def _assert_same_report(got: dict, expected: dict, rel: float) -> None:
    assert got.keys() == expected.keys()
    for name, part in expected.items():
        if not isinstance(part, dict):
            assert got[name] == part
            continue
        for key, value in part.items():
            if key in ("h_min", "h_max"):
                assert got[name][key] == pytest.approx(value, rel=rel), (name, key)
            else:
                assert got[name][key] == value, (name, key)


@pytest.mark.parametrize("stem", sorted(TINY))
def test_stored_tiny_meshes_match_their_builders(stem, repo_root: Path):
    """meshes/<stem>.msh is what its documented builder makes (provenance), and it loads."""
    stored = repo_root / "meshes" / f"{stem}.msh"
    kind = "planar" if "planar" in stem else "axisymmetric"
    loaded = read_msh(stored, kind=kind)
    rebuilt = TINY[stem](MPI.COMM_WORLD)
    if MPI.COMM_WORLD.rank == 0:
        assert rebuilt.msh[next(iter(rebuilt.msh))] == stored.read_bytes()
    loaded_report, rebuilt_report = loaded.report(), rebuilt.report()
    if stem.startswith("box"):  # a stored single-part mesh is named after its cell tag
        rebuilt_report["fluid"] = dict(rebuilt_report.pop("box"), name="fluid")
    _assert_same_report(loaded_report, rebuilt_report, rel=1e-12)
    assert 100 <= loaded_report[loaded.main.name]["cells"] <= 1000


def _scene(**sections) -> Scene:
    ell = 0.038 / 1.0e3  # the default γ_s/G0
    geometry = Geometry(radius=R * ell, wall_thickness=H * ell, length=L * ell,
                        meniscus_position=ZM / L)
    mesh = Mesh(contact_line_size_over_ell=0.25, interface_size_over_ell=0.5,
                wall_size_over_ell=0.5, bulk_size_over_ell=1.0, refine_radius_over_ell=1.0)
    return dataclasses.replace(Scene(geometry=geometry, mesh=mesh), **sections)


def test_build_for_scene_chooses_the_mesh():
    scene = _scene()
    geo = scaled_geometry(scene)
    assert (geo.radius, geo.wall_thickness, geo.length) == pytest.approx((R, H, L), 1e-12)
    assert geo.meniscus_z == pytest.approx(ZM, 1e-12)
    full = build_for_scene(scene, MPI.COMM_WORLD)
    assert full.conforming and set(full.parts) == {"tube", "fluid", "solid"}
    assert integrate(full.fluid, r_weight, "dx") == pytest.approx(R**2 * L / 2, EXACT)

    rigid = build_for_scene(_scene(solid=Solid(model="rigid")), MPI.COMM_WORLD)
    assert set(rigid.parts) == {"fluid"}
    assert integrate(rigid.fluid, one, "ds", FacetTag.INTERFACE) == pytest.approx(L, EXACT)

    solid_only = build_for_scene(_scene(fluid=Fluid(model="none"),
                                        geometry=dataclasses.replace(_scene().geometry,
                                                                     kind="planar")),
                                 MPI.COMM_WORLD)
    assert set(solid_only.parts) == {"solid"} and solid_only.solid.kind == "planar"
    assert integrate(solid_only.solid, one, "dx") == pytest.approx(H * L, EXACT)

    separate = build_for_scene(_scene(mesh=dataclasses.replace(_scene().mesh, conforming=False)),
                               MPI.COMM_WORLD)
    assert not separate.conforming and set(separate.parts) == {"fluid", "solid"}
    assert math.isclose(integrate(separate.solid, r_weight, "dx"),
                        ((R + H) ** 2 - R**2) * L / 2, rel_tol=EXACT)
