"""The coupled run's scene adapter: a `Scene` → its parts (the fluid problem, the Kelvin–Voigt
wall, the interface transfers and the mesh motion), built on one conforming tube or on two meshes
whose walls need not match (paired by their reference wall coordinate z)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from soft_wetting.config.schema import Scene
from soft_wetting.coupling.mesh_motion import HarmonicMeshMotion
from soft_wetting.coupling.transfer import LineInterfaceTransfer
from soft_wetting.errors import SolverError
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.reporting import LOG

WALL_AXIS = 1  # the reference wall coordinate is z = x[1] in the tube


def _node_coordinate(coords: np.ndarray, per_node: int) -> np.ndarray:
    """The wall coordinate of each interface node from rows that may repeat per component."""
    rows = coords[::per_node]
    if per_node > 1 and not np.allclose(coords.reshape(-1, per_node, coords.shape[1]),
                                        rows[:, None, :]):
        raise ValueError("interface coordinates do not repeat per component as expected")
    return rows[:, WALL_AXIS].copy()


@dataclass
class CoupledParts:
    fluid_problem: object  # soft_wetting.fluid.scene.Problem
    # KelvinVoigtLayer (lab frame) or translating.TranslatingLayer (frame.kind = "translating"),
    # or their finite-strain forms (solid.kinematics = "finite")
    solid: object
    mesh_motion: HarmonicMeshMotion
    force_transfer: LineInterfaceTransfer  # solid P2 trace <-> fluid P2 wall dofs
    mesh_transfer: LineInterfaceTransfer  # solid P2 trace -> fluid P1 wall nodes (mesh motion)


def build_parts(scene: Scene, comm, meshes=None) -> CoupledParts:
    """Mesh the tube and build both modules, the transfers and the mesh motion.

    `meshes` = (fluid TaggedMesh, solid TaggedMesh) replaces the scene's tube (e.g. two meshes
    whose walls do not match). With `mesh.conforming` the wall dofs must coincide (the transfer
    is then a permutation); separately meshed walls need not.
    """
    from soft_wetting.fluid.scene import build_problem
    from soft_wetting.mesh import tube_from_scene
    from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer
    from soft_wetting.solid.scene import factorisation_from_scene, solid_parameters
    from soft_wetting.solid.translating import TranslatingLayer

    if meshes is None:
        tube = tube_from_scene(scene, comm)
        meshes = (tube.parts["fluid"], tube.parts["solid"])
    fluid_part, solid_part = meshes
    problem = build_problem(scene, comm, mesh_and_tags=(fluid_part.mesh, fluid_part.facet_tags))
    params = solid_parameters(scene, wall=True)
    if scene.solid.kinematics == "finite":  # the whole force, on the current wall (finite_forms)
        params = replace(params, load_direction="vector")
    solid_options = dict(msh=solid_part.mesh, facet_tags=solid_part.facet_tags,
                         params=params, scheme=scene.time.scheme,
                         interface_load="force",
                         petsc_options=dict(scene.petsc.get("solid", {})))
    factorisation = factorisation_from_scene(scene)
    if scene.frame.kind == "translating" and scene.solid.kinematics == "finite":
        from soft_wetting.solid.finite_translating import FiniteTranslatingLayer

        solid = FiniteTranslatingLayer(**solid_options,
                                       frame_velocity=problem.solver.inflow_speed)
    elif scene.frame.kind == "translating":
        # V_f of each step is set by the system's FrameMotion before the step
        solid = TranslatingLayer(**solid_options, frame_velocity=problem.solver.inflow_speed,
                                 factorisation=factorisation)
    elif scene.solid.kinematics == "finite":
        from soft_wetting.solid.finite_strain import FiniteStrainLayer

        solid = FiniteStrainLayer(**solid_options)
    else:
        solid = KelvinVoigtLayer(**solid_options, factorisation=factorisation)
    s_solid = _node_coordinate(solid.interface_coordinates(), 2)
    s_fluid = _node_coordinate(problem.solver.interface_coordinates(), 1)
    force_transfer = LineInterfaceTransfer(s_solid, s_fluid, 2, comm)
    if scene.mesh.conforming and not force_transfer.is_permutation:
        raise SolverError("the fluid and solid wall dofs of the conforming tube do not coincide")
    LOG.info("interface transfer: %s (%d fluid, %d solid wall dofs)",
             "conforming (a permutation)" if force_transfer.is_permutation else "non-matching",
             force_transfer.matrix.shape[0], force_transfer.matrix.shape[1])
    motion = HarmonicMeshMotion(fluid_part.mesh, fluid_part.facet_tags,
                                wall_tags=[FacetTag.INTERFACE], axis_tags=[FacetTag.AXIS],
                                end_tags=[FacetTag.INLET, FacetTag.OUTLET],
                                petsc_options=scene.petsc.get("mesh", {}))
    mesh_transfer = LineInterfaceTransfer(s_solid, motion.wall_coordinates()[:, WALL_AXIS], 2,
                                          comm)
    return CoupledParts(problem, solid, motion, force_transfer, mesh_transfer)
