"""ALE: the fluid accepts a moved geometry each step and carries the mesh velocity in the transport
term, so that a resting meniscus stays where it is in space while the nodes slide under it, and
conserves ∫c on the moving mesh."""

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
from mpi4py import MPI

from soft_wetting.fluid import observables as obs
from soft_wetting.testing.fluid_cases import RESTING_MENISCUS, resting_meniscus

L, Z_M = RESTING_MENISCUS["length"], RESTING_MENISCUS["z_m"]
AMPLITUDE, PERIOD, STEPS = 0.15, 1.0, 20


def oscillate(with_mesh_velocity: bool):
    """Nodes move along z by A sin(πz/L) sin(2πt/T) (tangential on axis and wall, zero at the
    ends); returns the largest distance of the contact line and apex from Z_M over one period,
    the final max|u| and the largest mass-balance error."""
    solver = resting_meniscus(MPI.COMM_WORLD)
    dt = PERIOD / STEPS
    msh = solver.mesh
    reference = msh.geometry.x.copy()
    worst = 0.0
    mass0, outflow, balance = solver.mass(), 0.0, 0.0
    for k in range(1, STEPS + 1):
        moved = reference.copy()
        moved[:, 1] += AMPLITUDE * np.sin(math.pi * reference[:, 1] / L) * math.sin(
            2.0 * math.pi * k * dt / PERIOD)
        solver.set_geometry(moved, dt)
        if not with_mesh_velocity:
            solver.mesh_velocity.x.array[:] = 0.0
        solver.solve(dt)
        outflow += dt * solver.boundary_flux()
        solver.advance()
        balance = max(balance, abs(solver.mass() - mass0 + outflow))
        z_cl = obs.contact_points(solver)[0][1]
        worst = max(worst, abs(z_cl - Z_M), abs(obs.axis_crossing(solver) - Z_M))
    u_max = obs.max_speed(solver)
    solver.destroy()
    return worst, u_max, balance


@pytest.mark.parametrize("with_mesh_velocity", [True, False])
def test_resting_meniscus_on_moving_mesh(with_mesh_velocity):
    """The node displacement at the meniscus is 0.15 (1.2ε) at its peak. With w in the transport
    term the meniscus stays put up to the first-order (backward Euler) transport error: measured
    0.0097 (0.08ε; h_z = 0.018) and max|u| 9.6e-4; without it, it rides along with the nodes
    (measured 0.159). Asserted: < 0.03 and max|u| < 0.01 with w, > 0.1 without."""
    worst, u_max, balance = oscillate(with_mesh_velocity)
    if with_mesh_velocity:
        assert worst < 0.03
        assert u_max < 0.01  # the fluid itself stays (nearly) at rest
        # the conservative ALE form: ∫c on the moving mesh balanced by the end fluxes to
        # round-off (measured 3.6e-15; the non-conservative form drifted by 6.7e-4)
        assert balance < 1e-12
    else:
        assert worst > 0.1
