"""The coupler's per-iteration fluid work is restricted to what changes, without changing results.

* The wall force is assembled over the cells that hold a wall velocity dof only; it must equal
  the whole-mesh assembly of the same reaction forms (different summation order: round-off).
* A repeated solve of one linearised step with new wall velocity keeps the step's right-hand
  side and adds only the lifting of the changed wall values; it must equal the whole-mesh
  right-hand side and solution.

On 2 ranks the partition cuts the wall, so wall dofs are ghosts on one rank and their cells are
owned by the other: the check covers the ghost accumulation.
"""

import math

import soft_wetting._petsc  # noqa: F401

import dolfinx.fem.petsc
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from soft_wetting.fluid import forms
from soft_wetting.fluid.solver import Boundaries, FluidSolver
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag

R, L, Z_M, EPS = 1.0, 3.0, 1.5, 0.125
# round-off of sums of O(10²–10⁴) cell contributions in another order, relative to the norm
ROUND_OFF = 1e-12


def make_solver(contact_angle_deg=60.0):
    msh, ft = tube_rectangle(MPI.COMM_WORLD, R, L, 8, 40, diagonal="right",
                             y_grading=band_grading(Z_M / L, 0.2, 0.7))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=EPS, mobility=0.01,
                                     viscosity_liquid=0.1, viscosity_ambient=0.05,
                                     contact_angle_deg=contact_angle_deg, axisymmetric=True)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
    solver = FluidSolver(msh, coeffs, bnd, dt=0.05, inflow_speed=0.05)
    solver.set_initial(lambda x: np.tanh((Z_M - x[1]) / (math.sqrt(2.0) * EPS)))
    # a moved mesh: the ALE terms (mesh velocity) are part of the forms checked
    moved = msh.geometry.x.copy()
    moved[:, 1] += 0.02 * np.sin(math.pi * moved[:, 1] / L) * moved[:, 0]
    solver.set_geometry(moved, 0.05)
    return solver


def wall_velocity(solver, amplitude):
    """A smooth wall velocity with both components (owned wall dofs, read/write layout)."""
    z = solver.interface_coordinates()[:, 1]
    values = np.zeros((z.size, 2))
    values[:, 0] = 0.1 * amplitude * np.sin(math.pi * z / L)
    values[:, 1] = amplitude * np.cos(math.pi * z / L)
    return values.ravel()


def whole_mesh_reaction_forms(solver):
    """The solver's wall reaction forms over the whole mesh (it assembles them over the cells
    holding a wall dof): the full one and the capillary part."""
    state = ufl.split(solver.x)
    tests = ufl.TestFunctions(solver.W)
    full = forms.wall_reaction_form(state, tests, solver.step_data, solver.coeffs, solver.dx,
                                    solver.ds_wall)
    capillary = forms.capillary_reaction_form(state, tests, solver.coeffs, solver.dx,
                                              solver.ds_wall)
    return fem.form(full), fem.form(capillary)


def whole_mesh_wall_rows(solver, form):
    vec = dolfinx.fem.petsc.assemble_vector(form)
    vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    out = vec.array_r[solver.wall_dofs_mixed].copy()
    vec.destroy()
    return out


def global_norm(values):
    return math.sqrt(MPI.COMM_WORLD.allreduce(float(np.sum(values**2)), op=MPI.SUM))


def test_wall_force_from_wall_cells_equals_whole_mesh():
    solver = make_solver()
    solver.read(wall_velocity(solver, 0.3))
    solver.solve()
    n_cells = solver.mesh.topology.index_map(2).size_global
    n_wall = MPI.COMM_WORLD.allreduce(solver.wall_cells.indices.size, op=MPI.SUM)
    assert 0 < n_wall < n_cells / 4  # a thin layer of cells, not the mesh
    reaction_form, capillary_form = whole_mesh_reaction_forms(solver)
    for capillary_only, full in ((False, reaction_form), (True, capillary_form)):
        new = solver.wall_reaction(capillary_only=capillary_only)
        old = whole_mesh_wall_rows(solver, full)
        assert global_norm(old) > 1e-3  # a real force, not zero against zero
        assert global_norm(new - old) < ROUND_OFF * global_norm(old)
    solver.destroy()


@pytest.mark.parametrize("change_inflow", [False, True])
def test_repeated_solve_with_kept_rhs_equals_whole_mesh(change_inflow):
    solver = make_solver()
    solver.read(wall_velocity(solver, 0.3))
    solver.solve()  # assembles, factorises, keeps the right-hand side
    solver.read(wall_velocity(solver, -0.2))
    if change_inflow:  # not a wall change: the kept right-hand side must not be used
        solver.set_inflow_speed(0.08)
    solver.solve()
    assert solver.step_cache.factorised_for is not None
    kept_rhs = solver.b.copy()
    x_kept = solver.x.x.array.copy()
    solver.step_cache.forget_rhs()  # the whole-mesh right-hand side, same factorisation
    solver.solve()
    b_norm = solver.b.norm()
    diff = kept_rhs.copy()
    diff.axpy(-1.0, solver.b)
    assert b_norm > 1e-3
    assert diff.norm() < ROUND_OFF * b_norm
    # the same factors applied to right-hand sides equal to round-off: the solutions agree to
    # round-off times the growth of the back-substitution (measured ~1e-14 relative)
    n_owned = solver.W.dofmap.index_map.size_local * solver.W.dofmap.index_map_bs
    dx = x_kept[:n_owned] - solver.x.x.array[:n_owned]
    assert global_norm(dx) < 1e-10 * global_norm(solver.x.x.array[:n_owned])
    for vec in (kept_rhs, diff):
        vec.destroy()
    solver.destroy()
