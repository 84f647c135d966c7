"""Meshes: gmsh builders (lengths in ℓ), physical tags, scene adapters and output.

Importing this package loads dolfinx; `soft_wetting.mesh.tags` and `.sizing` need neither
dolfinx nor gmsh.
"""

from soft_wetting.mesh.builders import box, read_msh, solid_layer, tube, tube_size_field
from soft_wetting.mesh.output import write_mesh, write_part
from soft_wetting.mesh.result import MeshResult, ParentMaps, TaggedMesh
from soft_wetting.mesh.scene import (
    ScaledGeometry,
    build_for_scene,
    scaled_geometry,
    sizes_from_scene,
    solid_layer_from_scene,
    tube_from_scene,
)
from soft_wetting.mesh.sizing import MeshSizes, SizeField
from soft_wetting.mesh.tags import CellTag, FacetTag, PointTag

__all__ = [
    "CellTag",
    "FacetTag",
    "MeshResult",
    "MeshSizes",
    "ParentMaps",
    "PointTag",
    "ScaledGeometry",
    "SizeField",
    "TaggedMesh",
    "box",
    "build_for_scene",
    "read_msh",
    "scaled_geometry",
    "sizes_from_scene",
    "solid_layer",
    "solid_layer_from_scene",
    "tube",
    "tube_from_scene",
    "tube_size_field",
    "write_mesh",
    "write_part",
]
