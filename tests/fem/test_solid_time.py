"""Solid time stepping (VALIDATION.md solid rung 2 and the lab-frame half of rung 4).

Creep relaxes with τ = η_s/G0; the matrix is factorised once per step size; the coupler face
(read/solve/write/advance/save/restore) reproduces the prescribed-load run; a traction moving in the
lab frame, stepped to steady state, agrees with the co-moving steady solve.
"""

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
import ufl
from dolfinx import fem, la

from soft_wetting.coupling.interface import InterfaceSolver
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.solid.comoving import ComovingRidge
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh

H_S = 1.0 / 0.038


def small_layer(comm, h=0.25, length=4 * H_S, fine=(None, None)):
    centre = 0.5 * length
    lo, hi = fine
    spec = LayerMeshSpec(kind="planar", thickness=H_S, length=length,
                         fine_from=centre - 1.0 if lo is None else lo,
                         fine_to=centre + 1.0 if hi is None else hi,
                         h_fine=h, h_coarse=6.0, depth_fine=1.0, growth=1.3)
    return build_layer_mesh(spec, comm), centre


@pytest.mark.parametrize("scheme, tolerance", [("backward_euler", 0.04), ("bdf2", 0.004)])
def test_creep_relaxes_with_tau(comm, scheme, tolerance):
    """Step load at t = 0 without solid surface tension: H(t) = H_∞ (1 − e^{−t/τ}).

    With γ_s = 0 every mode of the layer relaxes at exactly 1/τ, so the fitted τ from
    −t/ln(1 − H/H_∞) is 1 up to the time error: backward Euler at Δt = 0.05 τ relaxes at
    ln(1 + Δt)/Δt, i.e. τ_fit = 1.025 (tolerance 4 %), BDF2 at O(Δt²) ≈ 0.25 % (tolerance 0.4 %).
    For backward Euler the discrete factor (1 + Δt)^(−n) is also checked to round-off.
    """
    (msh, tags), centre = small_layer(comm)
    load = LoadSpec(kind="gaussian", start=centre, width=0.5)
    elastic = KelvinVoigtLayer(msh, tags, SolidParameters(viscosity=0.0, surface_tension=0.0), load)
    elastic.step(1.0)
    h_inf = elastic.observables().height_at_centre
    assert h_inf > 0.1
    model = KelvinVoigtLayer(msh, tags, SolidParameters(surface_tension=0.0), load, scheme=scheme)
    dt = 0.05
    fitted = []
    for n in range(1, 61):
        model.step(dt)
        ratio = model.observables().height_at_centre / h_inf
        if scheme == "backward_euler":
            assert ratio == pytest.approx(1.0 - (1.0 + dt) ** (-n), rel=1e-8, abs=1e-10)
        if n % 10 == 0:
            fitted.append(-model.t / math.log(1.0 - ratio))
    assert np.all(np.abs(np.array(fitted) - 1.0) < tolerance), fitted
    assert model.solver.factorisations == (1 if scheme == "backward_euler" else 2)
    model.destroy()
    elastic.destroy()


@pytest.mark.parametrize("scheme, order", [("backward_euler", 1), ("bdf2", 2)])
def test_variable_step_orders(comm, scheme, order):
    """Creep with alternating steps Δt, 2Δt (step ratio ω = 2 and 1/2, the variable-step BDF2
    coefficients every step): the error of H(τ) against H_∞(1 − e^{−1}) falls at order 1 (BE)
    and 2 (BDF2) when the sequence is halved. Measured orders 0.96/0.98 and 2.21/2.10; asserted
    order > 0.9 and > 1.8 (the first BDF2 step is BE: a local O(Δt²) error, still second order
    globally)."""
    (msh, tags), centre = small_layer(comm, h=0.5)
    load = LoadSpec(kind="gaussian", start=centre, width=1.0)
    elastic = KelvinVoigtLayer(msh, tags, SolidParameters(viscosity=0.0, surface_tension=0.0), load)
    elastic.step(1.0)
    h_inf = elastic.observables().height_at_centre
    errors = []
    for scale in (1.0, 0.5, 0.25):
        model = KelvinVoigtLayer(msh, tags, SolidParameters(surface_tension=0.0), load,
                                 scheme=scheme)
        base = scale * 0.2 / 3.0
        for k in range(int(round(1.0 / (1.5 * base)))):
            model.step(base if k % 2 == 0 else 2 * base)
        assert model.t == pytest.approx(1.0)
        ratio = model.observables().height_at_centre / h_inf
        errors.append(abs(ratio - (1.0 - math.exp(-model.t))))
        model.destroy()
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"\n{scheme}: errors {errors}, orders {orders}")
    assert orders[-1] > order - 0.1 * order, (errors, orders)
    elastic.destroy()


def test_uniform_pressure_moves_nothing(comm):
    """A uniform pressure cannot deform a bonded, clamped incompressible layer (MODEL §7): it only
    shifts p. |d| stays at the solver's round-off (1e-10 of the pressure-scaled 1 ℓ)."""
    (msh, tags), _ = small_layer(comm, h=0.5)
    model = KelvinVoigtLayer(msh, tags, SolidParameters(),
                             LoadSpec(kind="uniform", pressure=0.7), scheme="bdf2")
    for _ in range(3):
        model.step(0.1)
    local = float(np.max(np.abs(model.d_n.x.array)))
    assert comm.allreduce(local, op=max) < 1e-10
    model.destroy()


def test_refactorise_only_when_dt_changes(comm):
    (msh, tags), centre = small_layer(comm, h=0.5)
    model = KelvinVoigtLayer(msh, tags, SolidParameters(), LoadSpec(start=centre))
    for dt in (0.1, 0.1, 0.1, 0.05, 0.05, 0.1):
        model.step(dt)
    assert model.solver.factorisations == 3
    elastic = KelvinVoigtLayer(msh, tags, SolidParameters(viscosity=0.0), LoadSpec(start=centre))
    for dt in (0.1, 0.05, 0.2):
        elastic.step(dt)
    assert elastic.solver.factorisations == 1  # η = 0: the matrix does not depend on Δt
    model.destroy()
    elastic.destroy()


def test_coupler_face_reproduces_prescribed_load(comm):
    """Reading the prescribed traction through `read` gives the prescribed-load step; a repeated
    `solve` starts from the accepted state; save/restore round-trips; `force` mode with the
    assembled nodal forces equals `traction` mode."""
    (msh, tags), centre = small_layer(comm, h=0.25)
    load = LoadSpec(kind="gaussian", start=centre, width=0.5)
    reference = KelvinVoigtLayer(msh, tags, SolidParameters(), load)
    reference.step(0.1)
    reference.step(0.1)
    face = KelvinVoigtLayer(msh, tags, SolidParameters(), None)
    assert isinstance(face, InterfaceSolver)
    xy = face.interface_coordinates()  # one row per interface value
    gauss = 1.0 / (math.sqrt(2 * math.pi) * 0.5) * np.exp(-((xy[:, 0] - centre) ** 2) / 0.5)
    traction = np.zeros(face.interface_dofs().size)
    traction[1::2] = gauss[1::2]  # interleaved (x, y): the load pulls toward the fluid, +y
    state0 = face.save_state()
    np.testing.assert_array_equal(face.write(), 0.0)
    for _ in range(2):
        face.set_time_step(0.1)
        face.read(0.3 * traction)
        face.solve()  # a first coupling iteration with a wrong load ...
        face.read(traction)
        face.solve()  # ... and the converged one, from the same accepted state
        face.advance()
    diff = np.max(np.abs(face.d_n.x.array - reference.d_n.x.array), initial=0.0)
    scale = np.max(np.abs(reference.d_n.x.array), initial=0.0)
    # The P2 interpolant of the Gaussian (width 2h) differs from the exact one at O(h³): 1e-2.
    assert comm.allreduce(diff, op=max) < 1e-2 * comm.allreduce(scale, op=max)
    np.testing.assert_allclose(face.write(), face.v_n.x.array[face.interface_dofs()])
    saved = face.save_state()
    face.step(0.1)
    face.restore_state(saved)
    np.testing.assert_array_equal(face.d_n.x.array, saved["d_n"])
    face.restore_state(state0)
    assert face.t == 0.0
    # Force mode: the nodal forces ∫ t·ψ ds of the same P2 traction give the same step.
    forced = KelvinVoigtLayer(msh, tags, SolidParameters(), None, interface_load="force")
    t_h = fem.Function(forced.V0)
    t_h.x.array[forced.interface_dofs()] = traction
    t_h.x.scatter_forward()
    psi = ufl.TestFunction(forced.V0)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)(int(FacetTag.FREE_SURFACE))
    nodal = fem.assemble_vector(fem.form(ufl.dot(t_h, psi) * ds))
    nodal.scatter_reverse(la.InsertMode.add)
    forced.set_time_step(0.1)
    forced.read(nodal.array[forced.interface_dofs()])
    forced.solve()
    face.set_time_step(0.1)
    face.read(traction)
    face.solve()
    np.testing.assert_allclose(forced.d_new.x.array, face.d_new.x.array, atol=1e-12)
    forced.destroy()
    face.destroy()
    reference.destroy()


def test_normal_load_direction_keeps_only_the_reference_normal_part(comm):
    """`load_direction="normal"` (the coupled run's default, MODEL §3.3): of an interface load
    only the component along the reference normal acts. A load along the wall then moves
    nothing, and a mixed load acts as its normal part does in `"vector"` mode, to round-off."""
    (msh, tags), centre = small_layer(comm, h=0.25)
    normal = KelvinVoigtLayer(msh, tags, SolidParameters(load_direction="normal"), None)
    vector = KelvinVoigtLayer(msh, tags, SolidParameters(), None)
    xy = normal.interface_coordinates()
    bump = np.exp(-((xy[:, 0] - centre) ** 2))
    along, across = np.zeros_like(bump), np.zeros_like(bump)
    along[0::2], across[1::2] = bump[0::2], bump[1::2]  # layer: x along the wall, y normal

    def solved(model, load):
        model.set_time_step(0.1)
        model.read(load)
        model.solve()
        return model.d_new.x.array.copy()

    moved = comm.allreduce(np.max(np.abs(solved(vector, along)), initial=0.0), op=max)
    assert moved > 1e-3  # a load along the wall does strain the layer in "vector" mode ...
    still = comm.allreduce(np.max(np.abs(solved(normal, along)), initial=0.0), op=max)
    assert still < 1e-14  # ... and is dropped in "normal" mode (round-off of the flat γ_s load)
    np.testing.assert_allclose(solved(normal, along + across), solved(vector, across), atol=1e-13)
    with pytest.raises(ValueError, match="load_direction 'tangent' not in"):
        SolidParameters(load_direction="tangent")
    normal.destroy()
    vector.destroy()


def _lab_vs_comoving(comm, V, dt, t_end):
    length = 8 * H_S
    centre = 0.5 * length
    start = centre - 0.5 * V * t_end
    (msh, tags), _ = small_layer(comm, h=0.1, length=length,
                                 fine=(start - 1.0, start + V * t_end + 1.0))
    steady = ComovingRidge(msh, tags, SolidParameters(), LoadSpec(start=centre, speed=V)).solve()
    lab = KelvinVoigtLayer(msh, tags, SolidParameters(), LoadSpec(start=start, speed=V),
                           scheme="bdf2")
    for _ in range(int(round(t_end / dt))):
        lab.step(dt)
    moving = lab.observables()
    lab.destroy()
    return steady, moving


@pytest.mark.parametrize("V, dt", [(0.3, 0.1), (2.0, 0.025)])
def test_lab_frame_reaches_comoving_steady_state(comm, V, dt):
    """BDF2 from rest to t = 7τ (transients decay at least like e^{−t/τ}: 1e-3) vs co-moving.

    Measured at h = 0.1ℓ (docs/solid.md, "Tolerances"): H(0) agrees to 0.16 % (V = 0.3) and
    0.20 % (V = 2), φ to 0.01 % and 1.6 % (V = 2, where the load moves VΔt = 0.05ℓ per step and
    the BDF2 error O((VΔt)²) dominates: 5 % at Δt = 0.05). Tolerances: 0.5 % for H(0), 3 % for φ
    (≈ 2.5× and 1.8×); the lag to one fine cell (the maximum sits on a node).
    """
    steady, moving = _lab_vs_comoving(comm, V, dt, 7.0)
    assert moving.height_at_centre == pytest.approx(steady.height_at_centre, rel=0.005)
    assert moving.phi_rad == pytest.approx(steady.phi_rad, rel=0.03)
    assert moving.ridge_lag == pytest.approx(steady.ridge_lag, abs=0.1)


@pytest.mark.slow
@pytest.mark.parametrize("V", [0.1, 0.3, 0.86, 2.0, 5.0])
def test_lab_frame_all_speeds(comm, V):
    """The issue's speed list in the lab frame: Δt = min(0.1τ, 0.025ℓ/V) (the load moves at most
    0.025ℓ per step, the 1 % setting of docs/solid.md), h = 0.1ℓ along the path, 7τ from rest.
    Same tolerances as above (1 % H(0), 3 % φ against the co-moving solve on the same mesh) and
    φ within 3 % of MODEL §5.4 (the co-moving φ error at h = 0.1ℓ is ≤ 1.4 %)."""
    steady, moving = _lab_vs_comoving(comm, V, min(0.1, 0.025 / V), 7.0)
    assert moving.height_at_centre == pytest.approx(steady.height_at_centre, rel=0.01)
    assert moving.phi_rad == pytest.approx(steady.phi_rad, rel=0.03)
    phi_model = {0.1: 3.86, 0.3: 10.08, 0.86: 15.09, 2.0: 12.07, 5.0: 6.89}[V]
    assert math.degrees(moving.phi_rad) == pytest.approx(phi_model, rel=0.03)
