"""BDF2 in the fluid (`time.scheme = "bdf2"`): the phase field's ∂_t c and the ALE mesh velocity by
variable-step BDF2, second order on a moving mesh, ∫c balanced to round-off, restartable."""

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
from mpi4py import MPI

from soft_wetting.fluid import forms
from soft_wetting.fluid.solver import Boundaries, FluidSolver
from soft_wetting.mesh.structured import tube_rectangle
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.testing.fluid_cases import resting_meniscus, slide_mesh, variable_steps


def owned_c(solver: FluidSolver) -> np.ndarray:
    return solver.x_old.x.array[solver.maps[0][:solver.V_c.dofmap.index_map.size_local]].copy()


def max_difference(a: np.ndarray, b: np.ndarray) -> float:
    local = float(np.abs(a - b).max()) if a.size else 0.0
    return MPI.COMM_WORLD.allreduce(local, op=MPI.MAX)


@pytest.mark.parametrize("scheme, low, high", [("backward_euler", 0.6, 1.2),
                                               ("bdf2", 1.6, 2.4)])
def test_the_phase_field_converges_at_the_schemes_order_on_a_moving_mesh(scheme, low, high):
    """c(T) after 10, 20 and 40 variable steps; the observed order log₂(|c₁₀ − c₂₀|/|c₂₀ − c₄₀|).
    Measured: 0.84 (BE) and 1.85 (BDF2); the BDF2 rate of the mesh position matters (w = Δx/Δt
    with BDF2's ∂_t c would leave a first-order error). Asserted: BE in [0.6, 1.2] (not second
    order), BDF2 in [1.6, 2.4]. ∫c balanced to round-off on the way (measured ≤ 5e-15)."""
    finals = []
    for steps in (10, 20, 40):
        solver = resting_meniscus(MPI.COMM_WORLD, scheme)
        reference = solver.mesh.geometry.x.copy()
        balance = slide_mesh(solver, variable_steps(steps), reference)
        assert balance < 1e-12
        finals.append(owned_c(solver))
        solver.destroy()
    order = math.log2(max_difference(finals[0], finals[1]) / max_difference(finals[1], finals[2]))
    assert low < order < high, f"observed order {order:.2f}"


def test_the_bdf2_mesh_velocity_is_exact_for_a_quadratic_motion():
    """Nodes at z₀ + a g(r) t² over variable steps: the first move is BE (w = a g t₁), every later
    one BDF2, which is exact for a quadratic: w_z = 2a g(r) tⁿ⁺¹ to round-off."""
    solver = resting_meniscus(MPI.COMM_WORLD, "bdf2")
    x0 = solver.mesh.geometry.x.copy()
    a, g = 0.2, lambda r: 1.0 + r
    t = 0.0
    for k, dt in enumerate((0.1, 0.05, 0.12, 0.08)):
        t += dt
        moved = x0.copy()
        moved[:, 1] += a * g(x0[:, 0]) * t * t
        solver.set_geometry(moved, dt)
        w_z = solver.mesh_velocity.x.array.reshape(-1, 2)[:, 1]
        r = solver.mesh_velocity.function_space.tabulate_dof_coordinates()[:, 0]
        error = max_difference(w_z, 2.0 * a * g(r) * t)
        if k == 0:
            assert error > 0.1 * a * t  # BE: w = a g t₁, half the exact rate
        else:
            assert error < 1e-10
    solver.destroy()


def test_a_restored_bdf2_state_repeats_the_steps():
    """Save after 3 steps, take 2 more, restore, take them again: the same c to round-off (a
    restore that lost Δt_prev would take a BE step: measured 0.25 apart)."""
    solver = resting_meniscus(MPI.COMM_WORLD, "bdf2")
    reference = solver.mesh.geometry.x.copy()
    steps = variable_steps(10)
    slide_mesh(solver, steps[:3], reference)
    state = solver.save_state()
    slide_mesh(solver, steps[3:5], reference)
    first = owned_c(solver)
    solver.restore_state(state)
    slide_mesh(solver, steps[3:5], reference)
    assert max_difference(first, owned_c(solver)) < 1e-11
    solver.destroy()


def test_bdf2_with_inertia_is_refused():
    msh, ft = tube_rectangle(MPI.COMM_WORLD, 1.0, 1.0, 2, 2)
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=0.1, mobility=0.01,
                                     viscosity_liquid=1.0, viscosity_ambient=1.0,
                                     axisymmetric=False, inertia=True)
    bnd = Boundaries(ft, no_slip=(FacetTag.INTERFACE, FacetTag.OUTLET, FacetTag.INLET),
                     axis=(FacetTag.AXIS,))
    with pytest.raises(ValueError, match="time.scheme='backward_euler'"):
        FluidSolver(msh, coeffs, bnd, dt=0.1, scheme="bdf2")
