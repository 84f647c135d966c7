"""The finite-strain wall on the translating reference (`solid.finite_translating`).

1. V_f = 0 is the lab-frame finite layer (`FiniteStrainLayer`), step for step.
2. The linear limit in a moving frame: finite − linear translating ∝ load².
3. Galilean check of the transport at finite strain: a static load in the lab layer against the
   same load moving through the frame, up to the transport's time error, which halves with Δt.
4. Save/restore reproduce the steps through a change of the frame velocity's sign (the end
   where d = 0 moves).
5. The coupler's nodal forces act on the momentum rows (against the lab finite layer).
Plane strain, thick layer (α_s = 0.038), coarse meshes. Runs serially and on 2 ranks.
"""

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
import ufl
from dolfinx import fem, la

from soft_wetting.mesh.tags import FacetTag
from soft_wetting.solid.finite_strain import FiniteStrainLayer
from soft_wetting.solid.finite_translating import FiniteTranslatingLayer
from soft_wetting.solid.kelvin_voigt import LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh
from soft_wetting.solid.observables import value_at
from soft_wetting.solid.translating import TranslatingLayer

ALPHA_S = 0.038
H_S = 1.0 / ALPHA_S
LENGTH = 8.0 * H_S
CENTRE = 0.5 * LENGTH


def layer(comm, h=0.2, fine=(-2.0, 2.0)):
    spec = LayerMeshSpec(kind="planar", thickness=H_S, length=LENGTH, radius=H_S,
                         fine_from=CENTRE + fine[0], fine_to=CENTRE + fine[1], h_fine=h,
                         h_coarse=4.0, depth_fine=1.0, growth=1.2)
    return build_layer_mesh(spec, comm)


def global_max(comm, array):
    return comm.allreduce(float(np.max(np.abs(array), initial=0.0)), op=max)


def test_zero_frame_velocity_is_the_lab_finite_layer(comm):
    """V_f = 0 under a load moving at 0.5 in the lab (γ/γ_s = 1), with changes of
    Δt: the same displacement as `FiniteStrainLayer` to the Newton tolerance (3–4 iterations a
    step). Measured max |Δd| / max |d| ≤ 5.8e-12 over the steps; asserted 1e-9, for d and v
    (both Newtons stop at a residual of 1e-10, absolute or relative, so their iterates may
    differ at about that level)."""
    msh, tags = layer(comm)
    load = LoadSpec(kind="phase_field", start=CENTRE - 1.0, speed=0.5, gamma_ratio=1.0)
    lab = FiniteStrainLayer(msh, tags, SolidParameters(), load)
    frame = FiniteTranslatingLayer(msh, tags, SolidParameters(), load)
    on_frame_space = fem.Function(frame.V0)
    for dt in (0.1, 0.1, 0.2, 0.05):
        lab.step(dt)
        frame.step(dt)
        on_frame_space.interpolate(lab.d_n)
        scale = global_max(comm, on_frame_space.x.array)
        assert scale > 0.05
        rel = global_max(comm, frame.d_n.x.array - on_frame_space.x.array) / scale
        if comm.rank == 0:
            print(f"dt {dt}: |Δd|/|d| {rel:.2e}, Newton {frame.newton_iterations}")
        assert rel < 1e-9
    on_frame_space.interpolate(lab.v_n)
    assert global_max(comm, frame.v_n.x.array - on_frame_space.x.array) < 1e-9 * global_max(
        comm, on_frame_space.x.array)
    assert frame.newton_iterations >= 2  # it is Newton on a nonlinear problem
    lab.destroy()
    frame.destroy()


def test_linear_limit_in_a_moving_frame_is_quadratic_in_the_load(comm):
    """A load carried by the frame at V_f = 0.5 (two steps of 0.5τ): max|d_finite − d_linear|
    at load amplitudes 0.01 and 0.02 has the ratio 4 (measured 4.0002, and 3.9998 without
    viscosity); asserted 4 ± 0.1 (a term that differed at first order gives 2), and the
    difference is < 2 % of |d|. Without γ_s, as the lab test, so that no prestress enters at first
    order. A Gaussian of width 1ℓ, resolved by the 0.2ℓ cells: the phase-field traction (width
    ≈ ε = 0.125ℓ) is not, and the two layers' quadratures of it (degree 4 here, UFL's estimate in
    the linear forms) then differ at first order (measured ratio 2.006)."""
    msh, tags = layer(comm)
    params = SolidParameters(viscosity=1.0, surface_tension=0.0)
    diffs, sizes = [], []
    for g in (0.01, 0.02):
        load = LoadSpec(kind="gaussian", start=CENTRE, speed=0.5, gamma_ratio=g, width=1.0)
        out = []
        for cls in (TranslatingLayer, FiniteTranslatingLayer):
            model = cls(msh, tags, params, load, frame_velocity=0.5)
            model.step(0.5)
            model.step(0.5)
            out.append(model.d_n.x.array.copy())
            model.destroy()
        diffs.append(global_max(comm, out[1] - out[0]))
        sizes.append(global_max(comm, out[0]))
    ratio = diffs[1] / diffs[0]
    if comm.rank == 0:
        print(f"\n|Δd| = {diffs[0]:.4e}, {diffs[1]:.4e}, ratio {ratio:.4f}, |d| = {sizes[1]:.4e}")
    assert ratio == pytest.approx(4.0, abs=0.1)
    assert diffs[1] < 0.02 * sizes[1]


def _carried_profiles(comm, dt, t_end=1.0, V=1.0):
    """A static load (γ/γ_s = 1) creeping in the lab finite layer against the same load moving
    at −V through the finite translating frame; profiles of H on ξ ∈ [−5, 5] about the load."""
    msh, tags = layer(comm, h=0.2, fine=(-1.0 - V * t_end, 1.0))
    load = LoadSpec(kind="phase_field", start=CENTRE, speed=0.0, gamma_ratio=1.0)
    lab = FiniteStrainLayer(msh, tags, SolidParameters(), load)
    frame = FiniteTranslatingLayer(msh, tags, SolidParameters(), load, frame_velocity=V)
    for _ in range(int(round(t_end / dt))):
        lab.step(dt)
        frame.step(dt)
    xi = np.linspace(-5.0, 5.0, 201)
    centre = frame.load_centre_in_frame()
    lab_profile = np.array([value_at(lab.surface.s, lab.surface.values(lab.d_n), CENTRE + x)
                            for x in xi])
    frame_profile = np.array([value_at(frame.surface.s, frame.surface.values(frame.d_n),
                                       centre + x) for x in xi])
    lab.destroy()
    frame.destroy()
    return centre, lab_profile, frame_profile


MEASURED_CARRIED_ERROR = 6.0e-3  # rms/H_max at Δt = 0.05τ (the test's docstring)


def test_load_fixed_in_the_material_is_carried_through_the_frame(comm):
    """Galilean check at finite strain (γ/γ_s = 1: after 1τ H_max 0.39ℓ, slopes up to
    0.29): over 1τ the frame's ridge about
    the load equals the lab's up to backward Euler's transport error. Measured rms/H_max over
    |ξ| ≤ 5ℓ at h = 0.2ℓ: 1.08e-2 (Δt = 0.1τ), 6.0e-3 (0.05τ), ratio 1.79 (the linear layer's
    test: 1.82). Asserted 2× the measured error at 0.05τ and a ratio above 1.6 (first order: 2;
    a transport that did not converge in Δt, e.g. a wrong rate of F, stays flat)."""
    errors = []
    for dt in (0.1, 0.05):
        centre, lab_profile, frame_profile = _carried_profiles(comm, dt)
        assert centre == pytest.approx(CENTRE - 1.0)  # the frame moved 1ℓ: the load −1ℓ in it
        errors.append(float(np.sqrt(np.mean((frame_profile - lab_profile) ** 2))
                            / np.max(lab_profile)))
    if comm.rank == 0:
        print(f"\nrms/H_max {errors[0]:.3e} (Δt 0.1), {errors[1]:.3e} (0.05), "
              f"ratio {errors[0] / errors[1]:.3f}")
    assert errors[1] < 2.0 * MEASURED_CARRIED_ERROR
    assert errors[0] / errors[1] > 1.6, errors


def _run(model, schedule):
    for dt, speed in schedule:
        model.frame_velocity = speed
        model.step(dt)


# Δt and V_f per step: the frame speeds up, stops and reverses (the d = 0 end switches).
SCHEDULE = [(0.2, 0.5), (0.2, 0.5), (0.1, 0.8), (0.1, 0.0), (0.2, -0.3), (0.2, -0.3)]


def test_save_restore_through_a_reversal_of_the_frame(comm):
    """Save after three steps of a varying V_f; the next three (through V_f = 0 and a reversal,
    where the end with d = 0 moves) repeated after a restore into the same object and into a
    fresh one give the same state to round-off (measured: bitwise serially; on 2 ranks 4e-16 of
    |d| and 4e-15 of |v|, MUMPS's parallel sums; asserted 1e-11: a state left unrestored changes
    d by O(1) of itself)."""
    msh, tags = layer(comm, h=0.5, fine=(-3.0, 3.0))
    load = LoadSpec(kind="gaussian", start=CENTRE, speed=0.3, width=0.75, gamma_ratio=1.0)
    model = FiniteTranslatingLayer(msh, tags, SolidParameters(), load)
    _run(model, SCHEDULE[:3])
    saved = model.save_state()
    _run(model, SCHEDULE[3:])
    first = (model.d_n.x.array.copy(), model.v_n.x.array.copy(), model.t, model.frame_position)
    model.restore_state(saved)
    _run(model, SCHEDULE[3:])
    fresh = FiniteTranslatingLayer(msh, tags, SolidParameters(), load)
    fresh.restore_state(saved)
    _run(fresh, SCHEDULE[3:])
    scale = global_max(comm, first[0])
    assert scale > 1e-2
    for again in (model, fresh):
        assert global_max(comm, again.d_n.x.array - first[0]) < 1e-11 * scale
        assert global_max(comm, again.v_n.x.array - first[1]) < 1e-11 * global_max(comm,
                                                                                  first[1])
        assert (again.t, again.frame_position) == pytest.approx(first[2:])
    for m in (model, fresh):
        m.destroy()


def _nodal_force(layer_model, msh, tags):
    """The coupler's nodal forces ∫ t·ψ ds of a smooth traction toward the fluid (γ/γ_s ≈ 0.3
    over ≈ 1ℓ) on the layer's own interface dofs."""
    x = ufl.SpatialCoordinate(msh)
    t = ufl.as_vector((0.0, 0.3 * ufl.exp(-((x[0] - CENTRE) ** 2) / (2 * 0.75**2))))
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)(int(FacetTag.FREE_SURFACE))
    nodal = fem.assemble_vector(fem.form(ufl.dot(t, ufl.TestFunction(layer_model.V0)) * ds))
    nodal.scatter_reverse(la.InsertMode.add)
    return nodal.array[layer_model.interface_dofs()]


def test_the_coupler_force_acts_on_the_momentum_rows(comm):
    """interface_load = "force" (the coupled run's face): at V_f = 0 the coupler's nodal forces
    move the translating finite layer as they move the lab finite layer (measured 2e-15 of |d|,
    1 and 2 ranks; asserted 1e-9, the Newton tolerance): the forces reach the momentum (v-slot)
    rows, not the transport rows, whose wrong choice would leave d at rest or move it by another
    field altogether."""
    msh, tags = layer(comm, h=0.5, fine=(-3.0, 3.0))
    lab = FiniteStrainLayer(msh, tags, SolidParameters(), None, interface_load="force")
    frame = FiniteTranslatingLayer(msh, tags, SolidParameters(), None, interface_load="force")
    on_frame_space = fem.Function(frame.V0)
    for model in (lab, frame):
        model.read(_nodal_force(model, msh, tags))
    for _ in range(3):
        for model in (lab, frame):
            model.step(0.2)
    on_frame_space.interpolate(lab.d_n)
    scale = global_max(comm, on_frame_space.x.array)
    assert scale > 1e-2
    assert global_max(comm, frame.d_n.x.array - on_frame_space.x.array) < 1e-9 * scale
    lab.destroy()
    frame.destroy()
