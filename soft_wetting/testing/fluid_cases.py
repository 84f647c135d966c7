"""Standard small fluid problems on structured rectangles, built the same way by the tests and
the benchmarks that measure them (`soft_wetting.mesh.structured.tube_rectangle`; lengths in the
units of the problem, surface tension 1).

- `quarter_drop`: a drop centred at the origin of [0, 1]² (symmetry lines x[0] = 0 and x[1] = 0,
  walls elsewhere; axisymmetric: a sphere cut by its equatorial plane), full Newton, Δt = 0.1;
- `wetting_drop`: a planar half drop on the wall x[1] = 0 with angle θ, started as a semicircle,
  l_D = √(Mη) = ε, linearised steps (relax it with `relax_adaptively`);
- `meniscus_in_tube`: the flat meniscus in an axisymmetric rigid tube with Poiseuille inflow on
  a mesh graded toward the meniscus;
- `resting_meniscus`: a flat meniscus at rest in an open tube R = 1, L = 3, ε = 0.125 (full
  Newton by default), for the moving-mesh (ALE) checks that slide the nodes under it
  (`slide_mesh`, in `variable_steps`).
"""

from __future__ import annotations

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.factor_reuse import FactorisationSettings
from soft_wetting.fluid import forms
from soft_wetting.fluid.observables import max_phase_change
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.fluid.timestep import StepController
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag


def _circle(radius: float, eps: float, centre: tuple[float, float] = (0.0, 0.0)):
    return lambda x: np.tanh((radius - np.hypot(x[0] - centre[0], x[1] - centre[1]))
                             / (math.sqrt(2.0) * eps))


def quarter_drop(comm: MPI.Comm, n: int, eps: float, radius: float, axisymmetric: bool,
                 capillary_form: str = "potential") -> FluidSolver:
    """The quarter drop of `radius` on an n × n mesh of [0, 1]² (see the module docstring)."""
    msh, ft = tube_rectangle(comm, 1.0, 1.0, n, n, diagonal="right")
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=eps, mobility=1e-3,
                                     viscosity_liquid=1.0, viscosity_ambient=1.0,
                                     axisymmetric=axisymmetric, capillary_form=capillary_form)
    bnd = Boundaries(ft, no_slip=(FacetTag.INTERFACE, FacetTag.OUTLET), axis=(FacetTag.AXIS,),
                     free_slip={int(FacetTag.INLET): 1})
    solver = FluidSolver(msh, coeffs, bnd, dt=0.1, newton=NewtonSettings(mode="newton"))
    solver.set_initial(_circle(radius, eps))
    return solver


def wetting_drop(comm: MPI.Comm, width: float, height: float, h: float, eps: float,
                 theta_deg: float, radius: float, viscosity: float = 1.0) -> FluidSolver:
    """The half drop on the wall of a width × height box with cells of h (module docstring)."""
    msh, ft = tube_rectangle(comm, width, height, round(width / h), round(height / h),
                             diagonal="right")
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=eps, mobility=eps**2 / viscosity,
                                     viscosity_liquid=viscosity, viscosity_ambient=viscosity,
                                     axisymmetric=False, contact_angle_deg=theta_deg)
    bnd = Boundaries(ft, wall=(FacetTag.INLET,), axis=(FacetTag.AXIS,),
                     no_slip=(FacetTag.INTERFACE, FacetTag.OUTLET))
    solver = FluidSolver(msh, coeffs, bnd, dt=0.01, newton=NewtonSettings(mode="linearised"))
    solver.set_initial(_circle(radius, eps))
    return solver


def relax_adaptively(solver: FluidSolver, t_end: float, dt: float = 0.01) -> int:
    """Step to `t_end` with the fluid's own |Δc| rule (`StepController`); the steps taken."""
    ctrl = StepController(dt=dt, dt_min=1e-6, dt_max=0.5)
    steps = 0
    while solver.t < t_end - 1e-12:
        while True:
            solver.solve(min(ctrl.dt, t_end - solver.t))
            dc = max_phase_change(solver)
            if ctrl.accept(dc):
                break
            ctrl.reject()
        solver.advance()
        steps += 1
        ctrl.next_dt(dc, solver.report.iterations)
    return steps


def meniscus_in_tube(comm: MPI.Comm, radius: float, length: float, z_m: float, n_x: int,
                     n_y: int, eps: float, viscosity: float, mode: str, dt: float,
                     factorisation: FactorisationSettings | None = None) -> FluidSolver:
    """The flat meniscus at z_m in a rigid axisymmetric tube, inflow speed 1 (module docstring);
    the mesh is graded toward z_m (band 0.1 L, 0.6 of the cells)."""
    msh, ft = tube_rectangle(comm, radius, length, n_x, n_y, diagonal="right",
                             y_grading=band_grading(z_m / length, 0.1, 0.6))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=eps, mobility=eps**2 / viscosity,
                                     viscosity_liquid=viscosity, viscosity_ambient=viscosity,
                                     axisymmetric=True)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=radius)
    solver = FluidSolver(msh, coeffs, bnd, dt=dt, inflow_speed=1.0,
                         newton=NewtonSettings(mode=mode), factorisation=factorisation)
    solver.set_initial(lambda x: np.tanh((z_m - x[1]) / (math.sqrt(2.0) * eps)))
    return solver


RESTING_MENISCUS = {"radius": 1.0, "length": 3.0, "z_m": 1.5, "eps": 0.125}


def resting_meniscus(comm: MPI.Comm, scheme: str = "backward_euler",
                     mode: str = "newton") -> FluidSolver:
    """The flat meniscus at z_m of `RESTING_MENISCUS` in an open axisymmetric tube (4 × 48 cells
    graded toward it), no inflow: nothing moves it but the mesh (module docstring)."""
    radius, length, z_m, eps = (RESTING_MENISCUS[k] for k in ("radius", "length", "z_m", "eps"))
    msh, ft = tube_rectangle(comm, radius, length, 4, 48, diagonal="right",
                             y_grading=band_grading(z_m / length, 0.2, 0.7))
    coeffs = forms.FluidCoefficients(surface_tension=1.0, width=eps, mobility=0.01,
                                     viscosity_liquid=0.1, viscosity_ambient=0.1,
                                     axisymmetric=True)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=radius)
    solver = FluidSolver(msh, coeffs, bnd, dt=0.1, newton=NewtonSettings(mode=mode),
                         scheme=scheme)
    solver.set_initial(lambda x: np.tanh((z_m - x[1]) / (math.sqrt(2.0) * eps)))
    return solver


SLIDE_AMPLITUDE, SLIDE_PERIOD = 0.15, 1.0  # 1.2ε at the meniscus, one period


def variable_steps(steps: int) -> list[float]:
    """`steps` steps over one slide period, alternately 0.7 and 1.3 times the mean (so the
    variable-step coefficients and the BDF2 mesh velocity are exercised)."""
    mean = SLIDE_PERIOD / steps
    return [mean * (0.7 if k % 2 == 0 else 1.3) for k in range(steps)]


def slide_mesh(solver: FluidSolver, steps: list[float], reference: np.ndarray) -> float:
    """Step `resting_meniscus` through `steps` while its nodes slide along z by
    A sin(πz/L) sin(2πt/T) from `reference`; returns the largest |∫c − ∫c⁰ + outflow| on the
    way (the outflow booked as the time scheme balances it)."""
    length = RESTING_MENISCUS["length"]
    t, mass0, outflow, balance = solver.t, solver.mass(), 0.0, 0.0
    for dt in steps:
        t += dt
        moved = reference.copy()
        moved[:, 1] += SLIDE_AMPLITUDE * np.sin(math.pi * reference[:, 1] / length) * math.sin(
            2.0 * math.pi * t / SLIDE_PERIOD)
        solver.set_geometry(moved, dt)
        solver.solve(dt)
        outflow += solver.outflow_increment()
        solver.advance()
        balance = max(balance, abs(solver.mass() - mass0 + outflow))
    return balance
