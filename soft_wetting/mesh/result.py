"""What the builders return: distributed dolfinx meshes with their tags, and size reports."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import soft_wetting._petsc  # noqa: F401  (PETSc/dolfinx load order)

# isort: split

import numpy as np
from dolfinx.mesh import (
    EntityMap,
    Mesh,
    MeshTags,
    compute_incident_entities,
    create_submesh,
    transfer_meshtags_to_submesh,
)
from mpi4py import MPI

from soft_wetting.mesh.sizing import SizeField
from soft_wetting.mesh.tags import CellTag, FacetTag


@dataclass(slots=True)
class ParentMaps:
    """How a submesh's entities map to its parent mesh (``dolfinx.mesh.create_submesh``)."""

    parent: Mesh
    cell_map: EntityMap
    vertex_map: EntityMap
    node_map: np.ndarray


@dataclass(slots=True)
class TaggedMesh:
    """One distributed mesh with its tags.

    ``kind`` is "axisymmetric" (x[0] = r, weight integrals by r) or "planar". ``names`` maps the
    physical names to tag values; ``parent`` is set for submeshes of a conforming mesh.
    """

    name: str
    kind: str
    mesh: Mesh
    cell_tags: MeshTags
    facet_tags: MeshTags
    point_tags: MeshTags | None = None
    names: dict[str, int] = field(default_factory=dict)
    size_field: SizeField | None = None
    parent: ParentMaps | None = None

    def __post_init__(self) -> None:
        # facets and their links to cells and vertices, which tags, measures and BCs all need
        tdim = self.mesh.topology.dim
        for dim in range(tdim):
            self.mesh.topology.create_connectivity(dim, tdim)
            self.mesh.topology.create_connectivity(tdim, dim)
        self.mesh.topology.create_connectivity(tdim - 1, 0)

    def owned_cells(self) -> np.ndarray:
        tdim = self.mesh.topology.dim
        return np.arange(self.mesh.topology.index_map(tdim).size_local, dtype=np.int32)

    def owned_tagged_facets(self, tag: int) -> np.ndarray:
        """The facets with ``tag`` that this rank owns (each facet counted on one rank)."""
        fdim = self.mesh.topology.dim - 1
        self.mesh.topology.create_entities(fdim)
        n_owned = self.mesh.topology.index_map(fdim).size_local
        facets = self.facet_tags.find(int(tag))
        return facets[facets < n_owned]

    def report(self) -> dict[str, Any]:
        """Global cells, vertices, min/max cell diameter and owned facet counts per tag."""
        comm = self.mesh.comm
        tdim = self.mesh.topology.dim
        h = self.mesh.h(tdim, self.owned_cells())
        h_min = comm.allreduce(float(h.min()) if h.size else np.inf, op=MPI.MIN)
        h_max = comm.allreduce(float(h.max()) if h.size else 0.0, op=MPI.MAX)
        facets = {name: comm.allreduce(int(self.owned_tagged_facets(value).size), op=MPI.SUM)
                  for name, value in self.names.items() if value >= 10 and value < 30}
        values = sorted(set().union(*comm.allgather({int(v) for v in self.cell_tags.values})))
        n_owned = self.owned_cells().size
        cells = {CellTag(v).name.lower(): comm.allreduce(
            int(np.count_nonzero(self.cell_tags.find(v) < n_owned)), op=MPI.SUM) for v in values}
        return {
            "name": self.name,
            "kind": self.kind,
            "cells": self.mesh.topology.index_map(tdim).size_global,
            "vertices": self.mesh.topology.index_map(0).size_global,
            "h_min": h_min,
            "h_max": h_max,
            "cells_per_tag": cells,
            "facets_per_tag": facets,
        }

    def submesh(self, cell_tag: int, name: str) -> TaggedMesh:
        """The cells with ``cell_tag`` as their own mesh, with facet (and point) tags carried over.

        Facets on the cut (the fluid–solid interface) keep their tag and become boundary facets.
        """
        tdim = self.mesh.topology.dim
        cells = self.cell_tags.find(int(cell_tag))
        sub, cell_map, vertex_map, node_map = create_submesh(self.mesh, tdim, cells)
        sub.topology.create_entities(tdim - 1)
        self.mesh.topology.create_entities(tdim - 1)
        facet_tags = transfer_meshtags_to_submesh(self.facet_tags, sub, vertex_map, cell_map)
        facet_tags.name = "facet_tags"
        point_tags = None
        if self.point_tags is not None:
            point_tags = transfer_meshtags_to_submesh(self.point_tags, sub, vertex_map, cell_map)
            point_tags.name = "point_tags"
        cell_tags = transfer_meshtags_to_submesh(self.cell_tags, sub, vertex_map, cell_map)
        cell_tags.name = "cell_tags"
        present = set(int(v) for v in facet_tags.values) | {int(cell_tag)}
        if point_tags is not None:
            present |= set(int(v) for v in point_tags.values)
        present = set().union(*sub.comm.allgather(present))
        names = {k: v for k, v in self.names.items()
                 if v in present and (v >= 10 or v == int(cell_tag))}
        return TaggedMesh(name=name, kind=self.kind, mesh=sub, cell_tags=cell_tags,
                          facet_tags=facet_tags, point_tags=point_tags, names=names,
                          size_field=self.size_field,
                          parent=ParentMaps(self.mesh, cell_map, vertex_map, node_map))


@dataclass(slots=True)
class MeshResult:
    """The meshes of one scene.

    ``parts`` holds, by name: a conforming tube as "tube" plus its "fluid" and "solid" submeshes;
    a non-conforming tube as separate "fluid" and "solid" meshes; a lone "fluid", "solid" (layer)
    or "box". ``msh`` holds the gmsh files (rank 0 only; empty elsewhere), keyed by file stem.
    """

    parts: dict[str, TaggedMesh]
    conforming: bool
    msh: dict[str, bytes] = field(default_factory=dict)

    @property
    def main(self) -> TaggedMesh:
        """The mesh the gmsh model was made for (the conforming tube, else the first part)."""
        return next(iter(self.parts.values()))

    @property
    def mesh(self) -> Mesh:
        return self.main.mesh

    @property
    def cell_tags(self) -> MeshTags:
        return self.main.cell_tags

    @property
    def facet_tags(self) -> MeshTags:
        return self.main.facet_tags

    @property
    def fluid(self) -> TaggedMesh | None:
        return self.parts.get("fluid")

    @property
    def solid(self) -> TaggedMesh | None:
        return self.parts.get("solid")

    def report(self) -> dict[str, Any]:
        """``{"conforming": bool, <part name>: TaggedMesh.report(), ...}`` (collective)."""
        report: dict[str, Any] = {"conforming": self.conforming}
        report.update({name: part.report() for name, part in self.parts.items()})
        return report

    def interface_vertex_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Matching local vertices of the fluid and solid submeshes on the INTERFACE.

        Returns ``(fluid_vertices, solid_vertices)``: index i of both arrays is the same parent
        vertex (the same point). Only a conforming result has them; pairs are local to each rank
        (owned and ghost vertices of the fluid side that the solid side also holds).
        """
        if not self.conforming or self.fluid is None or self.solid is None:
            raise ValueError("interface vertex pairs need a conforming tube (fluid and solid "
                             "submeshes of one mesh)")
        fluid, solid = self.fluid, self.solid
        facets = fluid.facet_tags.find(int(FacetTag.INTERFACE))
        fdim = fluid.mesh.topology.dim - 1
        fluid_vertices = np.unique(compute_incident_entities(fluid.mesh.topology, facets, fdim, 0))
        parent_vertices = fluid.parent.vertex_map.sub_topology_to_topology(fluid_vertices, False)
        solid_vertices = np.asarray(
            solid.parent.vertex_map.sub_topology_to_topology(parent_vertices, True))
        present = solid_vertices >= 0
        return fluid_vertices[present].astype(np.int32), solid_vertices[present].astype(np.int32)
