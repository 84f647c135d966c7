"""The fluid's face for the coupler: read a wall velocity, solve, write the wall load (with the
capillary stress), save/restore the accepted state."""

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.coupling.interface import InterfaceNorm, InterfaceSolver
from soft_wetting.fluid import forms
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag

R, L, Z_M, EPS = 2.0, 4.0, 2.0, 0.125


def meniscus_solver():
    msh, ft = tube_rectangle(MPI.COMM_WORLD, R, L, 6, 36, diagonal="right",
                             y_grading=band_grading(Z_M / L, 0.15, 0.7))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=EPS, mobility=0.05,
                                     viscosity_liquid=0.01, viscosity_ambient=0.01,
                                     axisymmetric=True)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
    solver = FluidSolver(msh, coeffs, bnd, dt=0.05, newton=NewtonSettings(mode="linearised"))
    solver.set_initial(lambda x: np.tanh((Z_M - x[1]) / (math.sqrt(2.0) * EPS)))
    return solver


def test_protocol_and_layout():
    solver = meniscus_solver()
    assert isinstance(solver, InterfaceSolver)
    coords = solver.interface_coordinates()
    assert np.allclose(coords[:, 0], R)  # owned wall velocity nodes, two entries each
    assert solver.write().size == 2 * coords.shape[0]
    solver.destroy()


def test_wall_velocity_is_imposed_and_load_balances_gamma():
    """A wall sliding along z at U: the wall dofs take exactly U (Dirichlet); the load on the wall
    integrates to -γR in r (the meniscus pulls it toward the axis; ∫T = γ per unit length, r = R;
    the viscous/pressure part adds O(ηU) = 1e-3 here) and carries the viscous drag along z."""
    solver = meniscus_solver()
    comm = solver.comm
    coords = solver.interface_coordinates()
    speed = 0.1
    values = np.zeros(2 * coords.shape[0])
    values[1::2] = speed
    solver.read(values)
    solver.solve()
    u = solver.x.x.array[solver.wall_dofs_mixed]
    assert np.allclose(u, values, atol=1e-12)
    load = solver.write()
    norm = InterfaceNorm(comm)
    f_r = comm.allreduce(float(load[0::2].sum()), op=MPI.SUM)
    assert abs(f_r / R + 1.0) < 0.01
    capillary = solver.wall_reaction(capillary_only=True)
    assert abs(comm.allreduce(float(capillary[0::2].sum()), op=MPI.SUM) / R - 1.0) < 5e-3
    assert norm.global_size(load) == 2 * comm.allreduce(coords.shape[0], op=MPI.SUM)
    solver.destroy()


def test_solve_is_repeatable_and_state_restores():
    """`solve` starts from the accepted state each time (a coupling iteration or a retry gives the
    same result for the same input), `restore_state` reinstates an earlier accepted state."""
    solver = meniscus_solver()
    n = solver.write().size
    solver.read(np.full(n, 0.0))
    solver.solve()
    first = solver.write().copy()
    solver.read(np.linspace(0.0, 0.01, n))
    solver.solve()
    solver.read(np.full(n, 0.0))
    solver.solve()
    assert np.allclose(solver.write(), first, rtol=1e-12, atol=1e-14)
    state = solver.save_state()
    solver.advance()
    solver.solve()
    solver.advance()
    solver.restore_state(state)
    solver.solve()
    assert np.allclose(solver.write(), first, rtol=1e-12, atol=1e-14)
    solver.destroy()
