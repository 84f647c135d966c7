"""Meshes: gmsh builders (lengths in ℓ), physical tags, scene adapters and output.

The builders, scene adapters and output load gmsh and dolfinx on first use (a module
``__getattr__``), so that `soft_wetting.mesh.tags` and `.sizing` — which `validate`'s a-priori
cost estimate uses — load neither.
"""

from importlib import import_module

from soft_wetting.mesh.sizing import MeshSizes, SizeField, tube_size_field
from soft_wetting.mesh.tags import CellTag, FacetTag, PointTag

_LAZY = {
    "box": "builders", "read_msh": "builders", "solid_layer": "builders", "tube": "builders",
    "write_mesh": "output", "write_part": "output",
    "MeshResult": "result", "ParentMaps": "result", "TaggedMesh": "result",
    "ScaledGeometry": "scene", "build_for_scene": "scene", "scaled_geometry": "scene",
    "sizes_from_scene": "scene", "solid_layer_from_scene": "scene", "tube_from_scene": "scene",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(f"soft_wetting.mesh.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'soft_wetting.mesh' has no attribute {name!r}")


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
