"""Solid rung 1 (VALIDATION.md): manufactured solutions, plane strain and axisymmetric.

The exact displacement is divergence-free (a stream function), the pressure smooth. The body force
is the strong divergence of the exact stress, written independently of `forms.Kinematics` (the
cylindrical (div σ)_r = ∂_r σ_rr + ∂_z σ_rz + (σ_rr − σ_θθ)/r by hand), so a wrong hoop term or
weight in the library fails here. The free surface carries the exact σn plus the exact
surface-tension stiffness of the exact solution (γ = 1), so the γ_s operator is included
consistently; the other sides are Dirichlet. Taylor–Hood P2–P1 converges at order 3 in L2 and 2 in
H1: with three levels (h = 1/4, 1/8, 1/16) the last pair must exceed 2.7 and 1.8, which leaves room
for the pre-asymptotic drift on such coarse meshes (a P1 displacement, or a broken operator,
gives ≤ 2 / ≤ 1 or no convergence at all).
"""

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import PETSc

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh

from soft_wetting.solid import forms
from soft_wetting.solid.kelvin_voigt import mixed_space
from soft_wetting.solid.linear_solver import DirectSolver


def exact(kind, x):
    if kind == "planar":
        psi = ufl.sin(2.0 * x[0]) * ufl.cos(3.0 * x[1]) + x[0] ** 2 * x[1]
        d = ufl.as_vector((_dy(psi, x), -_dx(psi, x)))
    else:
        r, z = x[0], x[1]
        psi = ufl.sin(r) * ufl.sin(2.0 * z) * r**2
        d = ufl.as_vector((-_dy(psi, x) / r, _dx(psi, x) / r))
    p = ufl.cos(x[0]) * ufl.sin(x[1])
    return d, p


def _dx(f, x):
    return ufl.grad(f)[0]


def _dy(f, x):
    return ufl.grad(f)[1]


def strong_divergence(kind, sigma, x):
    """div σ for a 2×2 (planar) or 3×3 (r, z, θ) stress, written out independently."""
    if kind == "planar":
        return ufl.div(sigma)
    r = x[0]
    srr, srz, szz, stt = sigma[0, 0], sigma[0, 1], sigma[1, 1], sigma[2, 2]
    return ufl.as_vector((_dx(srr, x) + _dy(srz, x) + (srr - stt) / r,
                          _dx(srz, x) + _dy(szz, x) + srz / r))


def solve_level(comm, kind, n):
    lo = np.array([0.0, 0.0]) if kind == "planar" else np.array([1.0, 0.0])
    msh = mesh.create_rectangle(comm, [lo, lo + 1.0], [n, n])
    x = ufl.SpatialCoordinate(msh)
    kin = forms.Kinematics(kind, x)
    d_ex, p_ex = exact(kind, x)
    sigma_ex = -p_ex * ufl.Identity(3 if kind == "axisymmetric" else 2) + 2 * kin.eps(d_ex)
    f = -strong_divergence(kind, sigma_ex, x)
    surface_marker = (lambda y: np.isclose(y[1], 1.0)) if kind == "planar" else (
        lambda y: np.isclose(y[0], 1.0))
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, fdim + 1)
    free = mesh.locate_entities_boundary(msh, fdim, surface_marker)
    everything = mesh.locate_entities_boundary(msh, fdim, lambda y: np.full(y.shape[1], True))
    dirichlet = np.setdiff1d(everything, free)
    tags = mesh.meshtags(msh, fdim, free, np.full(free.size, 1, dtype=np.int32))
    W = mixed_space(msh)
    V0, _ = W.sub(0).collapse()
    d_bc = fem.Function(V0)
    d_bc.interpolate(fem.Expression(d_ex, V0.element.interpolation_points))
    bcs = [fem.dirichletbc(d_bc, fem.locate_dofs_topological((W.sub(0), V0), fdim, dirichlet),
                           W.sub(0))]
    dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 8})
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags, metadata={"quadrature_degree": 8})(1)
    nrm = ufl.FacetNormal(msh)
    (d, p), (psi, q) = ufl.TrialFunctions(W), ufl.TestFunctions(W)
    zero = fem.Constant(msh, PETSc.ScalarType(0.0))
    one = fem.Constant(msh, PETSc.ScalarType(1.0))
    a, L = forms.time_step_forms(kin, (d, p), (psi, q), ufl.as_vector((zero, zero)),
                                 ufl.as_vector((zero, zero)), zero, one, one, nrm, dx, ds,
                                 reference_tension=False)
    n3 = ufl.as_vector((nrm[0], nrm[1], 0)) if kind == "axisymmetric" else nrm
    psi3 = ufl.as_vector((psi[0], psi[1], 0)) if kind == "axisymmetric" else psi
    L = (ufl.dot(f, psi) * kin.weight * dx + ufl.dot(sigma_ex * n3, psi3) * kin.weight * ds
         + forms.surface_tension_stiffness(kin, d_ex, psi, nrm, one, ds))
    a_form, L_form = fem.form(a), fem.form(L)
    A = fem_petsc.assemble_matrix(a_form, bcs=bcs)
    A.assemble()
    b = fem_petsc.assemble_vector(L_form)
    fem_petsc.apply_lifting(b, [a_form], bcs=[bcs])
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    fem_petsc.set_bc(b, bcs)
    w = fem.Function(W)
    solver = DirectSolver(comm, prefix="sw_solid_mms_")
    solver.set_matrix(A)
    solver.solve(b, w.x.petsc_vec)
    d_h = w.sub(0).collapse()
    e = d_h - d_ex
    l2 = fem.assemble_scalar(fem.form(ufl.dot(e, e) * kin.weight * dx))
    h1 = fem.assemble_scalar(fem.form(ufl.inner(kin.grad(e), kin.grad(e)) * kin.weight * dx))
    solver.destroy()
    A.destroy()
    b.destroy()
    return np.sqrt(comm.allreduce(l2)), np.sqrt(comm.allreduce(h1))


@pytest.mark.parametrize("kind", ["planar", "axisymmetric"])
def test_manufactured_solution_orders(comm, kind):
    levels = [4, 8, 16]
    errors = np.array([solve_level(comm, kind, n) for n in levels])
    orders = np.log2(errors[:-1] / errors[1:])
    if comm.rank == 0:
        print(f"\n{kind}: h, L2 error, H1 error, L2 order, H1 order")
        for i, n in enumerate(levels):
            o = orders[i - 1] if i else (np.nan, np.nan)
            print(f"  1/{n:<3d} {errors[i, 0]:.3e} {errors[i, 1]:.3e} {o[0]:.2f} {o[1]:.2f}")
    assert orders[-1, 0] > 2.7
    assert orders[-1, 1] > 1.8
