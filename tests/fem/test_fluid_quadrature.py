"""The fluid step's stated cell quadrature (`forms.cell_quadrature_degree`). UFL's estimate
counts the mixed state's P1 components at the P2 velocity's degree and integrated the step at
degree 8 (planar) or 9 (with the weight r); the stated degree must give the answer of a much
higher one."""

from __future__ import annotations

import dolfinx.fem.petsc as fem_petsc
import pytest
import ufl
from dolfinx import fem

from soft_wetting.fluid import forms
from soft_wetting.testing import fluid_cases


def drop(comm, axisymmetric: bool, capillary_form: str, steps: int):
    """The quarter drop (viscosity 1, so the viscous and hoop terms weigh) `steps` steps on."""
    solver = fluid_cases.quarter_drop(comm, 8, 0.1, 0.5, axisymmetric, capillary_form)
    for _ in range(steps):
        solver.solve()
        solver.advance()
    return solver


def jacobian(solver, degree: int | None):
    """The step's Jacobian at the solver's state, Dirichlet rows and columns removed, at a
    quadrature degree (None: the solver's own measure)."""
    dx = solver.dx if degree is None else ufl.Measure(
        "dx", domain=solver.mesh, metadata={"quadrature_degree": degree})
    F = forms.residual(ufl.split(solver.x), ufl.TestFunctions(solver.W), solver.step_data,
                       solver.coeffs, dx)
    A = fem_petsc.assemble_matrix(fem.form(ufl.derivative(F, solver.x)), bcs=solver.bcs)
    A.assemble()
    return A


def relative_difference(A, B) -> float:
    diff = A.copy()
    diff.axpy(-1.0, B)
    return diff.norm() / B.norm()


@pytest.mark.parametrize("capillary_form", ["potential", "korteweg"])
def test_planar_the_stated_degree_integrates_the_jacobian_exactly(comm, capillary_form):
    """Planar, every term is a polynomial on affine cells: the stated degree's Jacobian is
    degree 12's to rounding (measured 9e-16 and 3e-16 on 1 rank), one degree less is not
    (3e-5 and 2e-5)."""
    solver = drop(comm, False, capillary_form, 2)
    stated = forms.cell_quadrature_degree(solver.coeffs)
    assert solver.quadrature == {"quadrature_degree": stated}
    exact = jacobian(solver, 12)
    assert relative_difference(jacobian(solver, None), exact) < 1e-13
    assert relative_difference(jacobian(solver, stated - 1), exact) > 3e-6
    solver.destroy()


@pytest.mark.parametrize("capillary_form", ["potential", "korteweg"])
def test_axisymmetric_the_stated_degree_gives_the_high_degree_state(comm, capillary_form):
    """With the weight r the hoop terms' 1/r is no polynomial: three steps at the stated degree
    against degree 12 differ by 4.1e-6 (potential) and 6.9e-6 (Korteweg) of the state (2-norm,
    1 rank; UFL's estimate, degree 9: 1.8e-7 and 1.8e-6; degree 3: 2.5e-3 and 4.1e-3)."""
    solver = drop(comm, True, capillary_form, 3)
    assert solver.quadrature == {"quadrature_degree":
                                 forms.cell_quadrature_degree(solver.coeffs)}
    stated = solver.x.x.petsc_vec.copy()
    solver.destroy()

    original = forms.cell_quadrature_degree
    try:
        forms.cell_quadrature_degree = lambda coeffs: 12
        high = drop(comm, True, capillary_form, 3)
    finally:
        forms.cell_quadrature_degree = original
    assert high.quadrature == {"quadrature_degree": 12}
    stated.axpy(-1.0, high.x.x.petsc_vec)
    assert stated.norm() < 2e-5 * high.x.x.petsc_vec.norm()
    high.destroy()


def test_the_degree_follows_the_forms_terms():
    """4 for P1 c³ against P1 (planar), 5 for W(c) against ∇ψ (Korteweg), 6 for the inertial
    ρ(c)(∇u·u)·ψ; the weight r adds one."""
    def degree(**kw):
        base = dict(surface_tension=1.0, width=0.1, mobility=1e-3, viscosity_liquid=1.0,
                    viscosity_ambient=1.0)
        return forms.cell_quadrature_degree(forms.FluidCoefficients(**(base | kw)))

    assert degree(axisymmetric=False) == 4
    assert degree(axisymmetric=True) == 5
    assert degree(axisymmetric=False, capillary_form="korteweg") == 5
    assert degree(axisymmetric=True, inertia=True, density_liquid=1.0) == 7
    assert degree(axisymmetric=False, inertia=True) == 6
