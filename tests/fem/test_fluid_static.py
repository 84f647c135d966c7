"""Fluid rungs 1-2 (VALIDATION.md): Poiseuille to round-off, the 1-D equilibrium carries γ, a
resting 90° meniscus loads the wall with ∫T = γ and the shape T(x) of MODEL §5.1."""

import math

import soft_wetting._petsc  # noqa: F401

import dolfinx.fem.petsc
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

from soft_wetting.fluid import forms
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag

R, L, Z_M, EPS = 2.0, 4.0, 2.0, 0.125


def tube_solver(axisymmetric: bool, n_y: int, capillary_form: str = "potential",
                inflow_speed: float = 0.0, n_x: int = 8, viscosity: float = 1e-2,
                inflow: str = "flux"):
    """A tube 0 ≤ r ≤ R, 0 ≤ z ≤ L whose z-cells are refined (70 % of them) in |z - Z_M| < 0.6."""
    msh, ft = tube_rectangle(MPI.COMM_WORLD, R, L, n_x, n_y,
                             y_grading=band_grading(Z_M / L, 0.15, 0.7))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=EPS, mobility=1.0,
                                     viscosity_liquid=viscosity, viscosity_ambient=viscosity,
                                     axisymmetric=axisymmetric, capillary_form=capillary_form)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
    solver = FluidSolver(msh, coeffs, bnd, dt=1.0, newton=NewtonSettings(mode="newton"),
                         inflow_speed=inflow_speed, inflow=inflow)
    return solver, msh, ft


def owned_sum(comm, values):
    return comm.allreduce(float(np.sum(values)), op=MPI.SUM)


def poiseuille_velocity_error(solver, msh, axisymmetric: bool) -> float:
    """max |u − u_Poiseuille| over the dofs, relative to the peak of the mean-speed-1 profile
    (axisymmetric 2(1 − r²/R²), planar 1.5(1 − x²/R²))."""
    u = solver.field("u")
    exact = fem.Function(u.function_space)
    peak = 2.0 if axisymmetric else 1.5
    exact.interpolate(lambda x: np.vstack([0.0 * x[0], peak * (1.0 - (x[0] / R) ** 2)]))
    err = msh.comm.allreduce(float(np.abs(u.x.array - exact.x.array).max()), op=MPI.MAX)
    return err / peak


@pytest.mark.parametrize("axisymmetric", [True, False])
def test_poiseuille_round_off(axisymmetric):
    """P2-P1 contains the quadratic Poiseuille profile and its linear pressure: the discrete
    solution is exact up to the LU solve's round-off (1e-14 measured; 1e-10 leaves MUMPS room)."""
    solver, msh, _ = tube_solver(axisymmetric, 12, inflow_speed=1.0, n_x=4, viscosity=1.0)
    solver.set_initial(lambda x: np.ones_like(x[0]))
    solver.solve()
    assert poiseuille_velocity_error(solver, msh, axisymmetric) < 1e-10
    # dp/dz = η Δu_z: axisymmetric -8v̄/R², planar -3v̄/R²; p = 0 at the outlet
    p = solver.field("p")
    dpdz = (8.0 if axisymmetric else 3.0) / R**2
    p_exact = fem.Function(p.function_space)
    p_exact.interpolate(lambda x: dpdz * (L - x[1]))
    err_p = msh.comm.allreduce(float(np.abs(p.x.array - p_exact.x.array).max()), op=MPI.MAX)
    assert err_p < 1e-9 * dpdz * L
    solver.destroy()


@pytest.mark.parametrize("axisymmetric", [True, False])
def test_pressure_driven_poiseuille_round_off(axisymmetric):
    """An open inlet at p_in = (dp/dz)·L drives the same Poiseuille flow as the imposed profile of
    mean speed 1 (the reservoir inlet of `fluid.reservoir`): exact in P2-P1, so the mean inlet
    speed is 1 to the LU solve's round-off (the imposed-profile test's bound)."""
    solver, msh, _ = tube_solver(axisymmetric, 12, n_x=4, viscosity=1.0, inflow="pressure")
    dpdz = (8.0 if axisymmetric else 3.0) / R**2
    solver.set_inlet_pressure(dpdz * L)
    solver.set_initial(lambda x: np.ones_like(x[0]))
    solver.solve()
    assert solver.inlet_mean_speed() == pytest.approx(1.0, abs=1e-10)
    assert poiseuille_velocity_error(solver, msh, axisymmetric) < 1e-10
    solver.destroy()


def resting_meniscus(axisymmetric: bool, n_y: int, capillary_form: str = "potential"):
    solver, msh, ft = tube_solver(axisymmetric, n_y, capillary_form)
    solver.set_initial(lambda x: np.tanh((Z_M - x[1]) / (math.sqrt(2.0) * EPS)))
    for _ in range(3):  # Newton to the discrete equilibrium, then two steps that must stay there
        solver.solve(dt=1.0)
        solver.advance()
    return solver, msh, ft


def traction_load_vector(solver, msh, ft, axisymmetric):
    """b_i = ∫_Γ T(z) φ_i^r (r) ds: the consistent load of the exact traction of MODEL §5.1."""
    x = ufl.SpatialCoordinate(msh)
    s = (x[1] - Z_M) / (math.sqrt(2.0) * EPS)
    traction = 3.0 / (4.0 * math.sqrt(2.0) * EPS) * (1.0 - ufl.tanh(s) ** 2) ** 2
    v = ufl.TestFunction(solver.V_u)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=ft)
    form = fem.form(traction * v[0] * forms.weight(msh, axisymmetric)
                    * ds(int(FacetTag.INTERFACE)))
    vec = dolfinx.fem.petsc.assemble_vector(form)
    vec.ghostUpdate(addv=dolfinx.fem.petsc.PETSc.InsertMode.ADD,
                    mode=dolfinx.fem.petsc.PETSc.ScatterMode.REVERSE)
    out = vec.array_r[solver.wall_dofs[0::2]].copy()
    vec.destroy()
    return out


@pytest.mark.parametrize("axisymmetric", [True, False])
def test_equilibrium_profile_carries_gamma(axisymmetric):
    """The relaxed flat meniscus' free energy per unit wall area is γ. P1 with h = 0.38ε at the
    interface has an energy error O((h/ε)²) ≈ 1e-2 on the tanh profile a priori; measured
    +0.086 %, axi and planar, 1 and 2 ranks (docs/fluid.md, "Tolerances"): asserted within
    0.25 %, ≈ 3× that."""
    solver, msh, _ = resting_meniscus(axisymmetric, 36)
    energy = msh.comm.allreduce(
        fem.assemble_scalar(fem.form(forms.free_energy(ufl.split(solver.x)[0], solver.coeffs,
                                                       solver.dx))), op=MPI.SUM)
    area = R**2 / 2.0 if axisymmetric else R  # ∫_0^R r dr (2π dropped) or the width
    assert abs(energy / area - 1.0) < 2.5e-3
    solver.destroy()


@pytest.mark.parametrize("axisymmetric", [True, False])
def test_resting_meniscus_wall_traction(axisymmetric):
    """The wall reaction of a resting 90° meniscus integrates to γ (per unit wall length, i.e.
    divided by R when axisymmetric) and matches the consistent load of T(z). At the standard
    mesh (h = 0.05ℓ = 0.38ε) the measured shape error is 1.1 % (integral 0.23 %): tolerances
    2 % (the issue's bound) and 0.5 %. The fluid stays at rest (spurious |u| < 1e-8 γ/η)."""
    solver, msh, ft = resting_meniscus(axisymmetric, 36)
    comm = msh.comm
    weight = R if axisymmetric else 1.0
    reaction = solver.wall_reaction()
    capillary = solver.wall_reaction(capillary_only=True)
    exact = traction_load_vector(solver, msh, ft, axisymmetric)
    assert abs(owned_sum(comm, reaction[0::2]) / weight - 1.0) < 5e-3
    assert abs(owned_sum(comm, capillary[0::2]) / weight - 1.0) < 5e-3
    assert abs(owned_sum(comm, reaction[1::2])) < 1e-8  # no tangential pull at rest
    diff = math.sqrt(owned_sum(comm, (reaction[0::2] - exact) ** 2))
    ref = math.sqrt(owned_sum(comm, exact**2))
    assert diff / ref < 0.02
    # the coupler's load is minus the reaction: it pulls the wall toward the axis
    assert owned_sum(comm, solver.write()[0::2]) < 0
    u_max = comm.allreduce(float(np.abs(solver.field("u").x.array).max()), op=MPI.MAX)
    assert u_max < 1e-8 * solver.coeffs.surface_tension / solver.coeffs.viscosity_liquid
    solver.destroy()


def test_korteweg_form_has_larger_spurious_currents():
    """MODEL §12: the bulk stress form σ_K:∇ψ has no discrete balance with the P1 pressure, so even
    a flat resting meniscus flows (measured max|u| η/γ = 1.0e-3 here, planar 6.8e-4), while the
    potential form μ∇c stays at rest to 1e-10. Both still integrate the wall load to γ."""
    solver, msh, _ = resting_meniscus(True, 36, "korteweg")
    comm = msh.comm
    u_max = comm.allreduce(float(np.abs(solver.field("u").x.array).max()), op=MPI.MAX)
    scale = solver.coeffs.surface_tension / solver.coeffs.viscosity_liquid
    assert u_max > 1e-5 * scale
    reaction = solver.wall_reaction()
    assert abs(owned_sum(comm, reaction[0::2]) / R - 1.0) < 5e-3
    solver.destroy()
