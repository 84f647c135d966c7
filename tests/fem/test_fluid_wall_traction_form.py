"""The wall's capillary traction takes ∂_n c from the wetting condition (`wetting_wall_traction`).

A contact line on the straight wall y = 0 of a unit square, with a phase field that is *not* in
equilibrium there (the isoline tilted, so the field's own ∂_n c ≠ 0). With ∂_n c from the wetting
condition σ̃ε ∂_n c = −γ_fs′(c), the tangential traction is γ_fs′(c) ∂_x c, whose integral along the
wall telescopes to the wall-energy difference γ_fs(c_right) − γ_fs(c_left) (Young's unbalanced
force γ cos θ between the two bulk phases) — exactly, for a P1 field and exact quadrature. At
θ = 90° it is zero, whatever the field does, while σ_K n with the field's own ∂_n c is not.
"""

from __future__ import annotations

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from soft_wetting.fluid import forms

EPS = 0.1


def wall_tangential_force(theta_deg: float, traction) -> tuple[float, float, float]:
    """∫_{y=0} t_x ds for a tilted tanh contact line; also γ_fs(c) at both ends of the wall."""
    comm = MPI.COMM_WORLD
    msh = mesh.create_unit_square(comm, 64, 64)
    V = fem.functionspace(msh, ("Lagrange", 1))
    c = fem.Function(V)
    c.interpolate(lambda x: np.tanh((x[0] - 0.5 + 0.4 * x[1]) / (math.sqrt(2.0) * EPS)))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=EPS, mobility=1.0,
                                     viscosity_liquid=1.0, viscosity_ambient=1.0,
                                     contact_angle_deg=theta_deg)
    fdim = msh.topology.dim - 1
    bottom = mesh.locate_entities_boundary(msh, fdim, lambda x: np.isclose(x[1], 0.0))
    tags = mesh.meshtags(msh, fdim, bottom, np.full(bottom.size, 1, dtype=np.int32))
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags, metadata={"quadrature_degree": 8})
    n = ufl.FacetNormal(msh)
    t_x = comm.allreduce(fem.assemble_scalar(fem.form(traction(c, n, coeffs)[0] * ds(1))),
                         op=MPI.SUM)

    def wall_energy(value: float) -> float:  # γ_fs(c) up to its constant
        return -0.25 * math.cos(math.radians(theta_deg)) * (3.0 * value - value**3)

    ends = [math.tanh((x - 0.5) / (math.sqrt(2.0) * EPS)) for x in (0.0, 1.0)]
    return t_x, wall_energy(ends[0]), wall_energy(ends[1])


@pytest.mark.parametrize("theta", [60.0, 90.0, 120.0])
def test_tangential_wall_force_is_the_wall_energy_difference(theta):
    t_x, left, right = wall_tangential_force(theta, forms.wetting_wall_traction)
    assert t_x == pytest.approx(right - left, abs=1e-12)
    if theta != 90.0:  # Young's force γ cos θ, up to the tanh tails at the ends of the wall
        assert abs(right - left) == pytest.approx(abs(math.cos(math.radians(theta))), rel=2e-3)


def test_the_field_s_own_normal_derivative_would_pull_along_the_wall():
    """What the wetting condition removes: at 90° σ_K n = σ̃[f n − ε(∂_n c)∇c] with the tilted
    field's ∂_n c has a tangential part of order γ·tilt (measured 0.40γ here), against 0."""
    t_x, _, _ = wall_tangential_force(90.0, forms.korteweg_wall_traction)
    assert abs(t_x) > 0.1
