"""ALE motion of the fluid mesh: the wall displacement extended harmonically into the fluid.

The extension is solved for the *total* displacement m from the reference mesh,

    −∇·(k ∇m) = 0 in Ω_f(ref),  m = d on the wall,  m_r = 0 on the axis,  m_z = 0 at the ends,

with k = |K_ref|⁻¹ (cells stiffened in inverse proportion to their reference area, so the small
cells at the contact line move almost rigidly and the large bulk cells absorb the deformation).
Because it lives on the reference mesh, the matrix is assembled and factorised once per run; each
step costs one right-hand side and one back-substitution. The mesh is moved by setting its geometry
to X_ref + m, after a quality check that refuses a step which would invert or crush a cell.
"""

from __future__ import annotations

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import make_ksp

import dolfinx
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc

from soft_wetting.errors import SolverError

DEFAULT_PETSC_OPTIONS = {"ksp_type": "preonly", "pc_type": "lu",
                         "pc_factor_mat_solver_type": "mumps"}


def cell_areas(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Signed areas of triangles given node coordinates (n × ≥2) and cell node lists (c × 3)."""
    a, b, c = (x[cells[:, i], :2] for i in range(3))
    ab, ac = b - a, c - a
    return 0.5 * (ab[:, 0] * ac[:, 1] - ab[:, 1] * ac[:, 0])


class HarmonicMeshMotion:
    """Moves a triangle mesh so that its wall follows a prescribed displacement.

    Args:
        mesh: the fluid mesh (moved in place).
        facet_tags: its facet tags.
        wall_tags: facets that follow the solid (Dirichlet m = d).
        axis_tags: facets with m_r = 0 (the axis or a symmetry line at x[0] = 0).
        end_tags: facets with m_z = 0 (tube ends).
        min_area_ratio: a cell may shrink to this fraction of its reference area, no further.
        petsc_options: the scene's options under `prefix` (over the MUMPS LU defaults, under
            the command line's: `soft_wetting._petsc.make_ksp`).
    """

    def __init__(self, mesh: dolfinx.mesh.Mesh, facet_tags, wall_tags, axis_tags=(),
                 end_tags=(), min_area_ratio: float = 0.05, prefix: str = "sw_mesh_",
                 petsc_options: dict | None = None):
        if mesh.topology.cell_type != dolfinx.mesh.CellType.triangle:
            raise ValueError("HarmonicMeshMotion supports triangle meshes")
        self.mesh = mesh
        self.min_area_ratio = min_area_ratio
        self.V = fem.functionspace(mesh, ("Lagrange", 1, (2,)))
        self.m = fem.Function(self.V, name="mesh_displacement")
        self.m_old = fem.Function(self.V)
        self.w = fem.Function(self.V, name="mesh_velocity")
        self.wall_displacement = fem.Function(self.V)
        self.x_ref = mesh.geometry.x.copy()
        self._dof_ref = self.V.tabulate_dof_coordinates().copy()
        self._cells = mesh.geometry.dofmaps[0]
        self._area_ref = cell_areas(self.x_ref, self._cells)
        # geometry node -> P1 dof (same local ordering in every cell for P1 Lagrange)
        self._node_to_dof = np.empty(self.x_ref.shape[0], dtype=np.int32)
        self._node_to_dof[self._cells.ravel()] = self.V.dofmap.list.ravel()

        fdim = mesh.topology.dim - 1
        mesh.topology.create_connectivity(fdim, mesh.topology.dim)

        def facets(tags):
            found = [facet_tags.find(t) for t in tags]
            return np.unique(np.concatenate(found)) if found else np.zeros(0, np.int32)

        wall = facets(wall_tags)
        self._wall_dofs = fem.locate_dofs_topological(self.V, fdim, wall)
        self.bcs = [fem.dirichletbc(self.wall_displacement, self._wall_dofs)]
        zero = fem.Constant(mesh, PETSc.ScalarType(0.0))
        for comp, tags in ((0, axis_tags), (1, end_tags)):
            sub = self.V.sub(comp)
            dofs = fem.locate_dofs_topological(sub, fdim, facets(tags))
            self.bcs.append(fem.dirichletbc(zero, dofs, sub))
        self._bc_dofs = np.unique(np.concatenate([bc.dof_indices()[0] for bc in self.bcs]))

        u, v = ufl.TrialFunction(self.V), ufl.TestFunction(self.V)
        k = 1.0 / abs(ufl.JacobianDeterminant(mesh))  # ∝ 1/|K| on the reference mesh
        form = fem.form(k * ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx)
        self._A_free = fem_petsc.assemble_matrix(form)  # without BCs: for the right-hand side
        self._A_free.assemble()
        self._A = fem_petsc.assemble_matrix(form, bcs=self.bcs)
        self._A.assemble()
        self._b = self._A.createVecLeft()
        self._g = self._A.createVecRight()
        self.ksp = make_ksp(mesh.comm, prefix, DEFAULT_PETSC_OPTIONS, petsc_options,
                            operator=self._A)

    @property
    def wall_dofs(self) -> np.ndarray:
        """Block indices of the wall dofs in `self.V` (local, owned and ghost)."""
        return self._wall_dofs

    def wall_coordinates(self) -> np.ndarray:
        """Reference coordinates (n × 2) of the local wall dofs, in the order `extend` takes."""
        return self._dof_ref[self._wall_dofs, :2].copy()

    def extend(self, wall_displacement) -> fem.Function:
        """Solve for m given the wall displacement.

        `wall_displacement` is either an array (n × 2) of values at `wall_coordinates()` (local
        wall dofs, owned and ghost) or a callable x -> (2, n) evaluated at the reference positions.
        """
        if callable(wall_displacement):  # evaluated at reference, not current, positions
            wall_displacement = np.asarray(wall_displacement(self._dof_ref[self._wall_dofs].T)).T
        values = self.wall_displacement.x.array.reshape(-1, 2)
        values[self._wall_dofs] = np.asarray(wall_displacement).reshape(-1, 2)
        g = fem.Function(self.V)
        for bc in self.bcs:  # Dirichlet values, zero elsewhere
            bc.set(g.x.array)
        owned = self.V.dofmap.index_map.size_local * self.V.dofmap.index_map_bs
        self._g.array[:] = g.x.array[:owned]
        self._A_free.mult(self._g, self._b)
        self._b.scale(-1.0)
        bc_owned = self._bc_dofs[self._bc_dofs < owned]
        self._b.array[bc_owned] = g.x.array[bc_owned]
        self.ksp.solve(self._b, self.m.x.petsc_vec)
        reason = self.ksp.getConvergedReason()
        if reason < 0:
            raise SolverError(f"mesh-motion solve failed (KSP reason {reason})")
        self.m.x.scatter_forward()
        return self.m

    def area_ratios(self, x: np.ndarray) -> np.ndarray:
        """This rank's cell areas at node coordinates `x` against the reference mesh's."""
        return cell_areas(x, self._cells) / self._area_ref

    def quality_of(self, x: np.ndarray) -> float:
        """Smallest area ratio at coordinates `x` (global); ≤ 0 means an inverted cell."""
        ratio = self.area_ratios(x)
        local = float(ratio.min()) if ratio.size else np.inf
        return self.mesh.comm.allreduce(local, op=_min_op())

    def candidate_quality(self) -> float:
        """The quality (`quality_of`) of the mesh that the last `extend` asks for."""
        return self.quality_of(self.moved_coordinates())

    def move(self, dt: float) -> fem.Function:
        """Apply m to the mesh (after the quality check); return the mesh velocity (m−m_old)/dt."""
        quality = self.candidate_quality()
        if quality < self.min_area_ratio:
            raise SolverError(f"mesh motion would crush a fluid cell to {quality:.3g} of its "
                              f"reference area (limit {self.min_area_ratio:g}); reduce the time "
                              "step or remesh")
        self.mesh.geometry.x[:, :2] = self.moved_coordinates()[:, :2]
        self.w.x.array[:] = (self.m.x.array - self.m_old.x.array) / dt
        self.m_old.x.array[:] = self.m.x.array
        return self.w

    def moved_coordinates(self) -> np.ndarray:
        """X_ref + m at every geometry node (the mesh the current m asks for)."""
        return self.coordinates_for(self.m.x.array)

    def coordinates_for(self, m_values: np.ndarray) -> np.ndarray:
        """X_ref + m at every geometry node for the values of an m (local array of `self.V`)."""
        disp = np.asarray(m_values).reshape(-1, 2)[self._node_to_dof]
        x = self.x_ref.copy()
        x[:, :2] += disp
        return x

    def state(self) -> dict[str, np.ndarray]:
        """What a checkpoint needs (owned+ghost arrays of this rank)."""
        return {"m": self.m.x.array.copy(), "m_old": self.m_old.x.array.copy()}

    def restore(self, state: dict[str, np.ndarray]) -> None:
        self.m.x.array[:] = state["m"]
        self.m_old.x.array[:] = state["m_old"]
        self.mesh.geometry.x[:, :2] = self.moved_coordinates()[:, :2]


def _min_op():
    from mpi4py import MPI

    return MPI.MIN
