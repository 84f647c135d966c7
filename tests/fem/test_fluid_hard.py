"""Hard cases of the fluid step (issue 5): large steps, ε = h, Ca = 0.1 on a rigid wall, a long
run on a tiny mesh, and a clear error when a step cannot be taken."""

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
from mpi4py import MPI

from soft_wetting.errors import SolverError
from soft_wetting.fluid import forms
from soft_wetting.fluid import observables as obs
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag

R, L, Z_M = 2.0, 4.0, 1.5


def driven_tube(n_x, n_y, viscosity, speed, dt, eps, mode="linearised", band=0.25, fine=0.6):
    """Axisymmetric tube, meniscus at Z_M, Poiseuille inflow of mean speed `speed`; returns the
    solver and the z-cell size in the refined band."""
    msh, ft = tube_rectangle(MPI.COMM_WORLD, R, L, n_x, n_y, diagonal="right",
                             y_grading=band_grading(Z_M / L, band, fine))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=eps, mobility=eps**2 / viscosity,
                                     viscosity_liquid=viscosity, viscosity_ambient=viscosity,
                                     axisymmetric=True)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
    solver = FluidSolver(msh, coeffs, bnd, dt=dt, inflow_speed=speed,
                         newton=NewtonSettings(mode=mode))
    solver.set_initial(lambda x: np.tanh((Z_M - x[1]) / (math.sqrt(2.0) * eps)))
    return solver, 2.0 * band * L / (fine * n_y)


def march(solver, steps):
    """Steps with the mass balance ∫c - ∫c_0 + ∫flux dt (zero to round-off on a fixed mesh)."""
    mass0, outflow = solver.mass(), 0.0
    bounds = [1.0, -1.0]
    for _ in range(steps):
        solver.solve()
        outflow += float(solver.dt.value) * solver.boundary_flux()
        solver.advance()
        lo, hi = solver.c_bounds()
        bounds = [min(bounds[0], lo), max(bounds[1], hi)]
    return solver.mass() - mass0 + outflow, bounds


@pytest.mark.parametrize("mode", ["linearised", "newton"])
def test_step_far_beyond_explicit_capillary_limit(mode):
    """Paper ratios (η/η_s = 3.3e-4, ε = 0.125ℓ), V̄ = 1, Δt = 0.01τ = 364× the explicit bound
    ηh/γ (MODEL §12): bounded (measured c ∈ [-1.0001, 1.0002] after 20 steps), the contact line
    advances (measured 1.5 → 1.72), mass balanced to round-off (measured 1.5e-14)."""
    solver, h = driven_tube(8, 40, 3.3e-4, 1.0, 0.01, 0.125, mode)
    assert 0.01 / (3.3e-4 * h / 1.0) > 100.0
    steps = 20
    drift, (lo, hi) = march(solver, steps)
    assert abs(drift) < 1e-10 * abs(solver.mass())
    assert lo > -1.01 and hi < 1.01
    z_cl = obs.contact_points(solver)[0][1]
    # the rigid-wall contact line moves by CH diffusion and lags the mean flow in the first
    # steps; it must move forward and not farther than the mean displacement V̄ t (+ 2ε)
    assert Z_M < z_cl < Z_M + 1.0 * steps * 0.01 + 0.25
    assert obs.max_speed(solver) < 3.0  # Poiseuille peak 2 V̄ plus the meniscus' recirculation
    solver.destroy()


def test_huge_step_stays_bounded():
    """Δt = 0.2τ (≈ 7000× the explicit bound; the interface moves 1.6ε per step): inaccurate but
    bounded. Measured c ∈ [-0.90, 1.49] after 10 steps; asserted: finite, |c| < 2, mass kept."""
    solver, _ = driven_tube(8, 40, 3.3e-4, 1.0, 0.2, 0.125)
    drift, (lo, hi) = march(solver, 10)
    assert abs(drift) < 1e-10 * abs(solver.mass())
    assert -2.0 < lo and hi < 2.0
    solver.destroy()


def test_interface_on_one_cell():
    """ε ≈ h (h = 1.39ε here: the tanh width 2√2ε spans two cells), Ca = 0.1: stable, mass
    balanced, c within 1 % (measured [-1.0002, 1.0008]; at h = 3.3ε it was [-1.09, 1.08])."""
    solver, h = driven_tube(8, 12, 1.0, 0.1, 0.01, 0.2)
    assert 0.8 < h / 0.2 < 1.5
    drift, (lo, hi) = march(solver, 20)
    assert abs(drift) < 1e-10 * abs(solver.mass())
    assert lo > -1.01 and hi < 1.01
    solver.destroy()


def test_capillary_number_one_tenth():
    """Ca = ηv̄/γ = 0.1 on the rigid 90° wall, l_D = ε: stable, the contact line advances (it
    lags the mean speed), mass balanced, c bounded within 1 %."""
    solver, _ = driven_tube(8, 40, 1.0, 0.1, 0.01, 0.125)
    drift, (lo, hi) = march(solver, 30)
    assert abs(drift) < 1e-10 * abs(solver.mass())
    assert lo > -1.01 and hi < 1.01
    z_cl = obs.contact_points(solver)[0][1]
    apex = obs.axis_crossing(solver)
    assert Z_M < z_cl < apex  # advancing liquid: the centre leads, the interface bends
    solver.destroy()


@pytest.mark.serial
def test_long_run_ten_thousand_steps():
    """10⁴ linearised steps on a 3×8 mesh (3.3 ms each, 33 s measured): no NaN, mass balanced to
    round-off, c bounded, the meniscus still in the tube (it travels 0.1 at V̄ = 0.001)."""
    solver, _ = driven_tube(3, 8, 3.3e-4, 0.001, 0.01, 0.5)
    drift, (lo, hi) = march(solver, 10_000)
    assert abs(drift) < 1e-9 * abs(solver.mass()) + 1e-11
    assert lo > -1.05 and hi < 1.05
    assert obs.contact_points(solver)
    solver.destroy()


def test_failure_is_a_clear_error():
    """A NaN in the state must surface as SolverError naming the cause, not as garbage."""
    solver, _ = driven_tube(3, 8, 1.0, 0.1, 0.01, 0.5)
    solver.x_old.x.array[:] = np.nan
    with pytest.raises(SolverError, match="fluid"):
        solver.solve()
    solver.destroy()
