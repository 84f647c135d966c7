"""The finite-strain Kelvin–Voigt wall (`solid.finite_strain`, `solid.finite_forms`).

1. The linear limit: at a small load the finite layer differs from the linear one by O(load²).
2. Manufactured finite-strain solutions (|Grad d| up to ≈ 0.4, with viscosity and γ_s): P2
   orders ≈ 3 (L2) and ≈ 2 (H1), planar and axisymmetric.
3. The stresses are the derivatives of the energies they claim (neo-Hookean, γ_s|da|).
4. The static ridge at the paper's α_s against the linear one (the numbers go to docs/solid.md).
5. Restart: save_state/restore_state reproduce a step exactly; Newton failure is a SolverError.
6. The solid-only driver with ``solid.kinematics = "finite"``.
Runs serially and on 2 ranks (MUMPS is direct).
"""

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import PETSc

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh

from soft_wetting.solid import finite_forms, forms
from soft_wetting.solid.finite_strain import FiniteStrainLayer
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters, mixed_space
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh
from soft_wetting.solid.linear_solver import DirectSolver
from soft_wetting.solid.observables import current_slope

QDEG = finite_forms.QUADRATURE_DEGREE


def small_layer(comm, kind="planar", thickness=4.0, h=0.1):
    length = 8.0 * thickness
    centre = 0.5 * length
    spec = LayerMeshSpec(kind=kind, thickness=thickness, length=length, radius=2.0 * thickness,
                         fine_from=centre - 1.0, fine_to=centre + 1.0, h_fine=h, h_coarse=1.0,
                         depth_fine=1.0, growth=1.3)
    msh, tags = build_layer_mesh(spec, comm)
    return msh, tags, centre


# ------------------------------------------------------------------------------ 1. linear limit
@pytest.mark.parametrize("kind, tension", [("planar", 1.0), ("axisymmetric", 0.0)])
def test_linear_limit_difference_is_quadratic_in_the_load(comm, kind, tension):
    """max|d_finite − d_linear| at loads γ/γ_s = 0.01 and 0.02: the ratio is 4 up to the next order.

    Kelvin–Voigt, two steps of Δt = 0.5 τ. The ratio is 4(1 + O(load)) (measured 4.004 planar,
    4.008 tube, docs/solid.md); asserted within 4 ± 0.1,
    and the difference must be small against the displacement (< 2 % of it at 0.02): a term that
    differed at first order (a wrong linearisation) gives a ratio of 2. The tube runs without γ_s:
    there the tension of the curved reference surface prestresses the bonded incompressible wall
    (p₀ = γ_s/R at zero load, d = 0), and the finite model's geometric stiffness of that
    prestress, p₀ Grad dᵀ, is first order in the load (measured ratio 2.03 with γ_s = 1), which the
    linear model does not have; the tube's γ_s term is checked by the manufactured solution and
    the energy test.
    """
    msh, tags, centre = small_layer(comm, kind)
    params = SolidParameters(kind=kind, viscosity=1.0, surface_tension=tension)
    diffs, sizes = [], []
    for g in (0.01, 0.02):
        load = LoadSpec(kind="phase_field", start=centre, gamma_ratio=g)
        out = []
        for cls in (KelvinVoigtLayer, FiniteStrainLayer):
            model = cls(msh, tags, params, load)
            model.step(0.5)
            model.step(0.5)
            out.append(model.d_n.x.array.copy())
            model.destroy()
        diffs.append(comm.allreduce(np.abs(out[1] - out[0]).max(initial=0.0), op=_max()))
        sizes.append(comm.allreduce(np.abs(out[0]).max(initial=0.0), op=_max()))
    ratio = diffs[1] / diffs[0]
    if comm.rank == 0:
        print(f"\n{kind}: |Δd| = {diffs[0]:.4e}, {diffs[1]:.4e}, ratio {ratio:.4f}, "
              f"|d| = {sizes[1]:.4e}")
    assert ratio == pytest.approx(4.0, abs=0.1)
    assert diffs[1] < 0.02 * sizes[1]


def _max():
    from mpi4py import MPI
    return MPI.MAX


# ------------------------------------------------------------------- 2. manufactured solution
AMPLITUDE = {"planar": 0.03, "axisymmetric": 0.05}  # max |Grad d| ≈ 0.4 on the unit square


def exact(kind, x):
    """A finite displacement (not isochoric: the constraint gets the source ln J of it) and p."""
    a = AMPLITUDE[kind]
    if kind == "planar":
        d = a * ufl.as_vector((ufl.sin(2.0 * x[0]) * ufl.sin(3.0 * x[1]) * 3.0 + x[0] ** 2,
                               ufl.cos(2.0 * x[0]) * ufl.cos(3.0 * x[1]) * 2.0 - 2 * x[0] * x[1]))
    else:
        r, z = x[0], x[1]
        d = a * ufl.as_vector((ufl.sin(r) * ufl.cos(2.0 * z) * 2.0 * r,
                               -ufl.cos(r) * ufl.sin(2.0 * z) * r + z * z))
    p = 0.3 * ufl.cos(x[0]) * ufl.sin(x[1])
    return d, p


def reference_divergence(kind, P, x):
    """Div P on the reference configuration, written out (cylindrical: hoop terms by hand)."""
    if kind == "planar":
        return ufl.div(P)
    R = x[0]
    g = ufl.grad
    return ufl.as_vector((g(P[0, 0])[0] + g(P[0, 1])[1] + (P[0, 0] - P[2, 2]) / R,
                          g(P[1, 0])[0] + g(P[1, 1])[1] + P[1, 0] / R))


def newton(comm, R_form, J_form, w, bcs, prefix):
    """A plain Newton loop (the layer's, without its mesh tags and load) to 1e-11."""
    A = fem_petsc.create_matrix(J_form)
    b = fem_petsc.create_vector(w.function_space)
    dw = fem_petsc.create_vector(w.function_space)
    solver = DirectSolver(comm, prefix=prefix)
    fem_petsc.set_bc(w.x.petsc_vec, bcs)  # the iterate carries the Dirichlet data
    w.x.scatter_forward()
    first = None
    for _ in range(30):
        with b.localForm() as local:
            local.set(0.0)
        fem_petsc.assemble_vector(b, R_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(b, bcs, x0=w.x.petsc_vec, alpha=-1.0)
        norm = b.norm()
        first = norm if first is None else first
        if norm < 1e-11 or norm < 1e-11 * first:
            break
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, J_form, bcs=bcs)
        A.assemble()
        solver.set_matrix(A)
        solver.solve(b, dw)
        w.x.petsc_vec.axpy(-1.0, dw)
        w.x.scatter_forward()
    else:
        raise AssertionError(f"manufactured Newton did not converge: {norm:.3e}")
    solver.destroy()
    A.destroy()
    b.destroy()
    dw.destroy()


def solve_level(comm, kind, n):
    """One Kelvin–Voigt step (Δt = 1 τ from d = 0, so ḋ = d) with η = 1 and γ_s = 1."""
    lo = np.array([0.0, 0.0]) if kind == "planar" else np.array([1.0, 0.0])
    msh = mesh.create_rectangle(comm, [lo, lo + 1.0], [n, n])
    x = ufl.SpatialCoordinate(msh)
    kin = forms.Kinematics(kind, x)
    d_ex, p_ex = exact(kind, x)
    one = fem.Constant(msh, PETSc.ScalarType(1.0))
    P_ex = finite_forms.first_piola(kin, d_ex, p_ex, d_ex, one)
    f = -reference_divergence(kind, P_ex, x)
    surface = (lambda y: np.isclose(y[1], 1.0)) if kind == "planar" else (
        lambda y: np.isclose(y[0], 1.0))
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, fdim + 1)
    free = mesh.locate_entities_boundary(msh, fdim, surface)
    everything = mesh.locate_entities_boundary(msh, fdim, lambda y: np.full(y.shape[1], True))
    dirichlet = np.setdiff1d(everything, free)
    tags = mesh.meshtags(msh, fdim, free, np.full(free.size, 1, dtype=np.int32))
    W = mixed_space(msh)
    V0, _ = W.sub(0).collapse()
    d_bc = fem.Function(V0)
    d_bc.interpolate(fem.Expression(d_ex, V0.element.interpolation_points))
    bcs = [fem.dirichletbc(d_bc, fem.locate_dofs_topological((W.sub(0), V0), fdim, dirichlet),
                           W.sub(0))]
    meta = {"quadrature_degree": QDEG}
    dx = ufl.Measure("dx", domain=msh, metadata=meta)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags, metadata=meta)(1)
    nrm = ufl.FacetNormal(msh)
    w = fem.Function(W)
    # Initial iterate: the interpolated exact displacement (zero inside with the Dirichlet data on
    # the boundary inverts boundary cells, J < 0, on the finer meshes); Newton then finds the
    # discrete solution, which differs from it at O(h³).
    w.x.array[W.sub(0).collapse()[1]] = d_bc.x.array
    d, p = ufl.split(w)
    psi, q = ufl.TestFunctions(W)
    zero2 = ufl.as_vector((0.0, 0.0))
    R = finite_forms.step_residual(kin, d, p, psi, q, d, one, one, nrm, dx, ds, zero2)
    N3 = ufl.as_vector((nrm[0], nrm[1], 0)) if kind == "axisymmetric" else nrm
    psi3 = ufl.as_vector((psi[0], psi[1], 0)) if kind == "axisymmetric" else psi
    lnJ_ex = ufl.ln(ufl.det(finite_forms.deformation_gradient(kin, d_ex)))
    R -= (ufl.dot(f, psi) * kin.weight * dx + ufl.dot(P_ex * N3, psi3) * kin.weight * ds
          + finite_forms.surface_tension_residual(kin, d_ex, psi, nrm, one, ds)
          - q * lnJ_ex * kin.weight * dx)
    R_form = fem.form(R)
    J_form = fem.form(ufl.derivative(R, w, ufl.TrialFunction(W)))
    newton(comm, R_form, J_form, w, bcs, "sw_solid_fmms_")
    d_h = w.sub(0).collapse()
    e = d_h - d_ex
    dx_err = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 8})
    l2 = fem.assemble_scalar(fem.form(ufl.dot(e, e) * kin.weight * dx_err))
    h1 = fem.assemble_scalar(fem.form(ufl.inner(kin.grad(e), kin.grad(e)) * kin.weight * dx_err))
    grad_max = fem.assemble_scalar(fem.form(ufl.inner(kin.grad(d_ex), kin.grad(d_ex))
                                            * dx_err))
    return (np.sqrt(comm.allreduce(l2)), np.sqrt(comm.allreduce(h1)),
            np.sqrt(comm.allreduce(grad_max)))


@pytest.mark.parametrize("kind", ["planar", "axisymmetric"])
def test_manufactured_finite_strain_orders(comm, kind):
    """L2 and H1 orders of the P2 displacement at h = 1/4, 1/8, 1/16 (as the linear rung 1).

    The last pair must exceed 2.7 (L2) and 1.8 (H1), the bounds of the linear test: the asymptotic
    orders are 3 and 2, and a P1-accurate term (a wrong surface or hoop variation) would give ≤ 2
    and ≤ 1. The solution is genuinely finite: its RMS |Grad d| is asserted > 0.15.
    """
    levels = [4, 8, 16]
    errors = np.array([solve_level(comm, kind, n) for n in levels])
    orders = np.log2(errors[:-1, :2] / errors[1:, :2])
    if comm.rank == 0:
        print(f"\n{kind} (RMS |Grad d| = {errors[0, 2]:.3f}): h, L2, H1, L2 order, H1 order")
        for i, n in enumerate(levels):
            o = orders[i - 1] if i else (np.nan, np.nan)
            print(f"  1/{n:<3d} {errors[i, 0]:.3e} {errors[i, 1]:.3e} {o[0]:.2f} {o[1]:.2f}")
    assert errors[0, 2] > 0.15
    assert orders[-1, 0] > 2.7
    assert orders[-1, 1] > 1.8


# --------------------------------------------------------------- 3. the stresses' definitions
def _unit_square_state(comm, kind):
    lo = np.array([0.0, 0.0]) if kind == "planar" else np.array([1.0, 0.0])
    msh = mesh.create_rectangle(comm, [lo, lo + 1.0], [6, 6])
    x = ufl.SpatialCoordinate(msh)
    W = mixed_space(msh)
    w = fem.Function(W)
    d_ex, p_ex = exact(kind, x)
    for sub, expr in ((0, 4.0 * d_ex), (1, p_ex)):  # |Grad d| up to ≈ 1.5: far from linear
        V, dofs = W.sub(sub).collapse()
        f = fem.Function(V)
        f.interpolate(fem.Expression(expr, V.element.interpolation_points))
        w.x.array[dofs] = f.x.array
    fdim = msh.topology.dim - 1
    top = mesh.locate_entities_boundary(msh, fdim, lambda y: np.isclose(y[1], 1.0))
    tags = mesh.meshtags(msh, fdim, top, np.full(top.size, 1, dtype=np.int32))
    return msh, x, W, w, tags


@pytest.mark.parametrize("kind", ["planar", "axisymmetric"])
def test_elastic_and_surface_residuals_are_derivatives_of_their_energies(comm, kind):
    """P_e = ∂/∂F[½ tr C − (1 + p) ln J] and the γ_s term = δ(γ∫|da|), at a large strain.

    The energy's derivative is taken by UFL from the energy alone (|da| = |F t₀| λ_θ W ds₀ with
    λ_θ = r/R in the tube), so a wrong Piola stress, constraint sign, or a missing hoop stretch in
    the surface variation fails. Both vectors are assembled with the same quadrature: equal to
    round-off (relative 1e-12).
    """
    msh, x, W, w, tags = _unit_square_state(comm, kind)
    kin = forms.Kinematics(kind, x)
    meta = {"quadrature_degree": QDEG}
    dx = ufl.Measure("dx", domain=msh, metadata=meta)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags, metadata=meta)(1)
    n = ufl.FacetNormal(msh)
    d, p = ufl.split(w)
    psi, q = ufl.TestFunctions(W)
    gamma = 0.7
    F = finite_forms.deformation_gradient(kin, d)
    t = ufl.as_vector((-n[1], n[0]))
    Ft = t + ufl.grad(d) * t
    hoop = (x[0] + d[0]) / x[0] if kind == "axisymmetric" else 1.0
    energy = ((0.5 * ufl.tr(F.T * F) - (1.0 + p) * ufl.ln(ufl.det(F))) * kin.weight * dx
              + gamma * ufl.sqrt(ufl.dot(Ft, Ft)) * hoop * kin.weight * ds)
    by_energy = fem_petsc.assemble_vector(fem.form(ufl.derivative(energy, w, ufl.TestFunction(W))))
    R = finite_forms.step_residual(kin, d, p, psi, q, d, None, gamma, n, dx, ds,
                                   ufl.as_vector((0.0, 0.0)))
    library = fem_petsc.assemble_vector(fem.form(R))
    for v in (by_energy, library):
        v.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    scale = library.norm()
    library.axpy(-1.0, by_energy)
    assert scale > 1.0
    assert library.norm() < 1e-12 * scale
    by_energy.destroy()
    library.destroy()


def test_viscous_stress_vanishes_for_a_rigid_rotation_rate(comm):
    """D = sym(Ḟ F^{-1}) is objective: at F = Q (rotation by 0.6) and Ḟ = Ω Q (Ω skew) the
    Kelvin–Voigt stress is zero, where sym(Ḟ) (the small-strain rate) is not; a stretching rate
    Ḟ = diag(1, −1) F gives a nonzero stress."""
    msh = mesh.create_unit_square(comm, 2, 2)
    x = ufl.SpatialCoordinate(msh)
    kin = forms.Kinematics("planar", x)
    c, s = np.cos(0.6), np.sin(0.6)
    Q = ufl.as_matrix([[c, -s], [s, c]])
    d = (Q - ufl.Identity(2)) * x
    spin = ufl.as_matrix([[0.0, -1.0], [1.0, 0.0]])
    stretch = ufl.as_matrix([[1.0, 0.0], [0.0, -1.0]])
    eta = fem.Constant(msh, PETSc.ScalarType(1.0))

    def viscous_norm(rate_gradient):
        P = (finite_forms.first_piola(kin, d, 0.0, rate_gradient * Q * x, eta)
             - finite_forms.first_piola(kin, d, 0.0, rate_gradient * Q * x, None))
        return comm.allreduce(fem.assemble_scalar(fem.form(ufl.inner(P, P) * ufl.dx)))

    assert viscous_norm(spin) < 1e-24
    assert viscous_norm(stretch) > 1.0


# ------------------------------------------------------------------------ 4. the static ridge
ALPHA_S = 0.038


def paper_layer(comm, h):
    thickness = 1.0 / ALPHA_S
    length = 8.0 * thickness
    centre = 0.5 * length
    spec = LayerMeshSpec(kind="planar", thickness=thickness, length=length, radius=thickness,
                         fine_from=centre - 1.0, fine_to=centre + 1.0, h_fine=h, h_coarse=4.0,
                         depth_fine=1.0, growth=1.2)
    msh, tags = build_layer_mesh(spec, comm)
    return msh, tags, centre


def ridge_numbers(model, centre, eps=0.125, finite=True):
    """H(0) and the largest slope of the deformed surface over 0 < ξ < 8ε (on the dry side)."""
    s = model.surface.s
    H = model.surface.values(model.d_n)
    U = model.surface.tangential_values(model.d_n) if finite else 0.0 * H
    xi = np.arange(0.02, 8.0, 0.02) * eps
    slopes = [abs(current_slope(s, H, U, centre + x, 0.4 * eps)) for x in xi]
    return model.observables().height_at_centre, max(slopes)


@pytest.mark.slow  # a paper-size layer at 0.1ℓ: ~20 s alone, the number is the benchmark's
def test_static_ridge_finite_against_linear(comm):
    """Elastic layer, γ = γ_s, α_s = 0.038, ε/ℓ = 0.125 at h = 0.1ℓ (benchmarks/solid_finite.py).

    Measured (docs/solid.md, "The finite-strain wall"): H(0) 0.5417 → 0.5504 ℓ (+1.6 %), the
    largest slope 0.285 → 0.302 (+5.8 %), both within 0.2 % of their h = 0.05ℓ values. The
    Neumann construction of a sharp tip (γ = γ_s) says the finite side slope tan 30° exceeds the
    linear γ/2γ_s = 0.5 by 15.5 %; the diffuse load at ε/ℓ = 0.125 shows a part of that. Asserted:
    the finite ridge is higher by 1.6 ± 0.3 % and steeper by 5.7 ± 1 % (a few times the mesh
    dependence), below the sharp-tip ratio 1.155, in ≤ 8 Newton iterations.
    """
    msh, tags, centre = paper_layer(comm, 0.1)
    params = SolidParameters(viscosity=0.0)
    load = LoadSpec(kind="phase_field", start=centre)
    linear = KelvinVoigtLayer(msh, tags, params, load)
    linear.step(1.0)
    finite = FiniteStrainLayer(msh, tags, params, load)
    finite.solve_static()
    h_lin, slope_lin = ridge_numbers(linear, centre, finite=False)
    h_fin, slope_fin = ridge_numbers(finite, centre)
    if comm.rank == 0:
        print(f"\nH(0) {h_lin:.5f} → {h_fin:.5f}, max slope {slope_lin:.4f} → {slope_fin:.4f}, "
              f"{finite.newton_iterations} Newton iterations")
    assert h_fin / h_lin - 1.0 == pytest.approx(0.016, abs=0.003)
    assert slope_fin / slope_lin - 1.0 == pytest.approx(0.057, abs=0.01)
    assert slope_fin / slope_lin < np.tan(np.radians(30.0)) / 0.5
    assert finite.newton_iterations <= 8
    linear.destroy()
    finite.destroy()


# ------------------------------------------------------------------------------- 5. restart
def test_restore_state_reproduces_the_step(comm):
    """Kelvin–Voigt, BDF2, a moving load: step, save, two more steps; restore, the same two
    steps again: the same displacement and velocity (the Newton path starts from the state).

    Equal to round-off, not bitwise: on 2 ranks MUMPS schedules its parallel factorisation by
    the load of the machine, so a repeated solve may sum in another order. Measured under load
    (a fresh-clone CI beside a 2-rank run): 5.5e-17 absolute, 9e-14 of max|d|. A restore that
    takes d_n, d_{n−1} or t from the later state instead differs by ≥ 0.19 of max|d| (measured
    serially, one key at a time; a stale Newton start w by 7e-13, since Newton converges from
    either). The tolerance, 1e-11 of max|d|, is 100× the round-off and far below a lost state."""
    msh, tags, centre = small_layer(comm, h=0.2)
    model = FiniteStrainLayer(msh, tags, SolidParameters(),
                              LoadSpec(kind="phase_field", start=centre, speed=0.5,
                                       gamma_ratio=0.5),
                              scheme="bdf2")
    model.step(0.2)
    state = model.save_state()
    for _ in range(2):
        model.step(0.2)
    first = (model.d_n.x.array.copy(), model.v_n.x.array.copy(), model.t)
    model.restore_state(state)
    for _ in range(2):
        model.step(0.2)
    d_scale = np.abs(first[0]).max()
    v_scale = np.abs(first[1]).max()
    np.testing.assert_allclose(model.d_n.x.array, first[0], rtol=0, atol=1e-11 * d_scale)
    np.testing.assert_allclose(model.v_n.x.array, first[1], rtol=0, atol=1e-11 * v_scale)
    assert model.t == first[2]
    assert d_scale > 1e-3
    model.destroy()


# ------------------------------------------------------------------------------- 6. the driver
def test_solid_only_run_with_finite_kinematics(comm, mpi_tmp_path):
    """`solid.kinematics = "finite"` in a solid-only scene runs the finite layer (Newton counts
    in the summary, no co-moving linear solve), and its ridge is close to the linear run's."""
    from pathlib import Path

    from soft_wetting.config import load_scene
    from soft_wetting.io.rundir import RunDirectory
    from soft_wetting.solid.driver import run

    scene_file = (Path(__file__).resolve().parents[2] / "demos" / "scenes"
                  / "solid_moving_traction.toml")
    # a thin short layer (h_s = 5ℓ, 40ℓ long): the driver's path, not the paper's ridge
    coarse = ("geometry.wall_thickness=1.9e-4", "geometry.length=1.52e-3",
              "mesh.contact_line_size_over_ell=0.2", "mesh.bulk_size_over_ell=2.0",
              "time.dt_over_tau=0.5", "time.end_time_over_tau=1.0", "output.fields_every=0",
              "output.figures=false", "forcing.speed_ratio=2.0")
    summaries = {}
    for kinematics in ("linear", "finite"):
        scene = load_scene(scene_file, overrides=(*coarse, f"solid.kinematics={kinematics}",
                                                  f"output.run_id={kinematics}"))
        rundir = RunDirectory.create(scene, comm, root=mpi_tmp_path)
        summaries[kinematics] = run(scene, rundir, comm)
        rundir.close()
    fin, lin = summaries["finite"], summaries["linear"]
    assert fin["kinematics"] == "finite" and "steady_phi_deg" not in fin
    assert fin["steps"] == 2 and fin["newton_iterations"] >= 2
    # A ridge of slope ≈ 0.2: finite and linear differ at O(slope²), a few per cent at most.
    h_fin, h_lin = fin["final_ridge_height_over_ell"], lin["final_ridge_height_over_ell"]
    assert h_fin != h_lin
    assert h_fin == pytest.approx(h_lin, rel=0.05)


def test_newton_failure_is_a_solver_error_on_every_rank(comm):
    """A load far beyond what the wall can carry in one step (γ/γ_s = 200 on a ε = 0.05ℓ band,
    applied at once) ends in `SolverError` (collective: the residual norms are global), and the
    layer's accepted state is untouched."""
    from soft_wetting.errors import SolverError

    msh, tags, centre = small_layer(comm, h=0.2)
    model = FiniteStrainLayer(msh, tags, SolidParameters(viscosity=0.0),
                              LoadSpec(kind="phase_field", start=centre, gamma_ratio=200.0,
                                       eps_over_ell=0.05))
    model.set_time_step(1.0)
    with pytest.raises(SolverError, match="solid Newton"):
        model.solve()
    assert model.steps == 0 and not np.any(model.d_n.x.array)
    model.destroy()
