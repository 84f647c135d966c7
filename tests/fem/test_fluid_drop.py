"""Fluid rung 3 (VALIDATION.md): a resting circular drop keeps its shape and mass and carries the
Laplace jump; spurious currents are reported and shrink under refinement."""

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
from mpi4py import MPI

from soft_wetting.fluid import observables as obs
from soft_wetting.testing import fluid_cases

EPS, R0 = 0.04, 0.5


def quarter_drop(n: int, axisymmetric: bool, capillary_form: str = "potential"):
    """A drop of radius R0 centred at the origin of [0, 1]²; x[0] = 0 and x[1] = 0 are symmetry
    lines (axisymmetric: a sphere cut by its equatorial symmetry plane), the other sides walls."""
    solver = fluid_cases.quarter_drop(MPI.COMM_WORLD, n, EPS, R0, axisymmetric, capillary_form)
    mass0 = solver.mass()
    for _ in range(10):
        solver.solve()
        solver.advance()
    return solver, mass0


def effective_radius(size: float, axisymmetric: bool) -> float:
    # quarter disc: πR²/4; half sphere per radian: R³/3
    return (3.0 * size) ** (1.0 / 3.0) if axisymmetric else math.sqrt(4.0 * size / math.pi)


@pytest.mark.parametrize("axisymmetric", [False, True])
def test_static_drop(axisymmetric):
    """Measured (planar / axisymmetric): Laplace jump error 10.7 % / 11.3 % at h = 1.56ε and
    3.6 % / 6.2 % at h = 0.78ε, max|u| η/γ 2.9e-3 → 8.6e-4 / 2.6e-3 → 1.0e-3. Asserted: the jump
    at the finer mesh within 8 % (the diffuse-interface and P1 errors, halving per refinement),
    the spurious velocity drops by more than 2×, mass to round-off, the c = 0 isoline stays on
    the circle (fitted radius within 2h of R0: the interface moves only by the Gibbs-Thomson
    shift), c within [-1, 1] up to the curvature shift of the bulk value (< 6 %)."""
    coarse, _ = quarter_drop(16, axisymmetric)
    u_coarse = obs.max_speed(coarse)
    coarse.destroy()
    solver, mass0 = quarter_drop(32, axisymmetric)
    assert abs(solver.mass() - mass0) < 1e-12
    u_fine = obs.max_speed(solver)
    assert u_fine < 0.5 * u_coarse
    assert u_fine < 2e-3  # γ/η = 1
    body = obs.phase_body(solver, 1)
    radius = effective_radius(body.size, axisymmetric)
    exact = (2.0 if axisymmetric else 1.0) * solver.coeffs.surface_tension / radius
    assert abs(obs.phase_pressure_jump(solver) / exact - 1.0) < 0.08
    pts = obs.isoline_points(solver)
    dist = np.hypot(pts[:, 0], pts[:, 1])
    assert np.abs(dist - R0).max() < 2.0 / 32
    lo, hi = solver.c_bounds()
    assert lo > -1.06 and hi < 1.06
    solver.destroy()


def test_korteweg_drop_spurious_currents_larger():
    """The bulk stress form on the same drop: measured max|u| 1.26e-2 against 8.6e-4 (≈ 15×)."""
    solver, _ = quarter_drop(32, False, "korteweg")
    assert obs.max_speed(solver) > 5e-3
    solver.destroy()
