"""Scene adapters: SI geometry → lengths in ℓ, and the mesh a scene calls for."""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI

from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene
from soft_wetting.errors import SceneError
from soft_wetting.mesh.builders import solid_layer, tube
from soft_wetting.mesh.result import MeshResult
from soft_wetting.mesh.sizing import MeshSizes, scene_sizes


@dataclass(frozen=True, slots=True)
class ScaledGeometry:
    """The scene's geometry in units of ℓ = γ_s/G0."""

    kind: str
    radius: float
    wall_thickness: float
    length: float
    meniscus_z: float


def scaled_geometry(scene: Scene) -> ScaledGeometry:
    g = scene.geometry
    ell = derived_groups(scene).ell
    return ScaledGeometry(kind=g.kind, radius=g.radius / ell, wall_thickness=g.wall_thickness / ell,
                          length=g.length / ell, meniscus_z=g.meniscus_position * g.length / ell)


def sizes_from_scene(scene: Scene) -> MeshSizes:
    """The scene's `[mesh]` sizes (already in ℓ); see `soft_wetting.mesh.sizing.scene_sizes`."""
    return scene_sizes(scene)


def tube_from_scene(scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD,
                    parts: tuple[str, ...] = ("fluid", "solid")) -> MeshResult:
    geo = scaled_geometry(scene)
    if scene.mesh.file:
        from soft_wetting.mesh.from_file import read_mesh_file

        plan_kind = "fluid_only" if tuple(parts) == ("fluid",) else "coupled"
        return read_mesh_file(scene.mesh.file, geo.kind, plan_kind, comm,
                              geometry=(geo.radius, geo.wall_thickness, geo.length))
    return tube(geo.radius, geo.wall_thickness, geo.length, geo.meniscus_z,
                sizes_from_scene(scene), kind=geo.kind, conforming=scene.mesh.conforming,
                parts=parts, comm=comm)


def solid_layer_from_scene(scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD) -> MeshResult:
    """Planar: the layer 0 ≤ x ≤ L, 0 ≤ y ≤ h_s; axisymmetric: the tube's annulus."""
    geo = scaled_geometry(scene)
    return solid_layer(geo.wall_thickness, geo.length, geo.meniscus_z, sizes_from_scene(scene),
                       kind=geo.kind, inner_radius=geo.radius, comm=comm)


def build_for_scene(scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD) -> MeshResult:
    """Solid-only scene → solid layer; fluid on a rigid wall → the tube's fluid; else the tube."""
    fluid, solid = scene.fluid.model, scene.solid.model
    if fluid == "none":
        if solid == "rigid":
            raise SceneError("fluid.model = 'none' with solid.model = 'rigid': nothing to mesh "
                             "(allowed: a fluid, or an elastic/kelvin_voigt solid)")
        return solid_layer_from_scene(scene, comm)
    if solid == "rigid":
        return tube_from_scene(scene, comm, parts=("fluid",))
    return tube_from_scene(scene, comm)
