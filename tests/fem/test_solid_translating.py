"""The Kelvin–Voigt layer on the translating reference (`soft_wetting.solid.translating`).

Issue 13's solid half of the translating frame: its steady state under a load fixed in the frame is
the co-moving steady solve (`ComovingRidge`), V_f = 0 is the lab-frame `KelvinVoigtLayer`, the
ridge rotation at V = 0.3 is the analytical model's, the state saves and restores, and 2 ranks give
the serial numbers. Plane strain, thick layer (α_s = 0.038), 8 h_s long, coarse meshes (0.1ℓ at
the load for the physics, 0.2–0.5ℓ for the identities). Measured numbers: docs/solid.md, "The
translating frame".
"""

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
import ufl
from dolfinx import fem, la

from soft_wetting.analytic import ridge
from soft_wetting.coupling.interface import InterfaceSolver
from soft_wetting.errors import SolverError
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.solid.comoving import ComovingRidge
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh
from soft_wetting.solid.observables import value_at
from soft_wetting.solid.translating import TranslatingLayer

ALPHA_S = 0.038
H_S = 1.0 / ALPHA_S
LENGTH = 8.0 * H_S
CENTRE = 0.5 * LENGTH


def layer(comm, kind="planar", h=0.1, radius=H_S, fine=(-1.0, 1.0)):
    spec = LayerMeshSpec(kind=kind, thickness=H_S, length=LENGTH, radius=radius,
                         fine_from=CENTRE + fine[0], fine_to=CENTRE + fine[1], h_fine=h,
                         h_coarse=4.0, depth_fine=1.0, growth=1.2)
    return build_layer_mesh(spec, comm)


def global_max(comm, array):
    return comm.allreduce(float(np.max(np.abs(array), initial=0.0)), op=max)


def rms_over_hmax(H, H_ref, mask=None):
    mask = np.ones(H.shape, bool) if mask is None else mask
    return float(np.sqrt(np.mean((H[mask] - H_ref[mask]) ** 2)) / np.max(H_ref))


@pytest.mark.parametrize("kind, radius", [("planar", H_S), ("axisymmetric", 10 * H_S)])
def test_fixed_point_is_the_comoving_solve(comm, kind, radius):
    """A steady state of the backward-Euler translating step is the co-moving solve itself.

    With d^{n+1} = d^n the step's equations are `comoving_forms` with the same SUPG weight, so the
    fixed point must agree to round-off on any mesh. Steps of Δt = 1e5 τ reach it fast (measured:
    rms/H_max 4e-6, 8e-10, 1e-12 after steps 1–3, then flat). After 5 steps, measured rms/H_max
    2.3e-12 (both geometries; 1e-13 at h = 0.1ℓ) and max |Δv|/max |v| 9.6e-11: v is the transport
    residual's derivative-like field, so it carries more of the solve's round-off. Asserted 1e-10
    and 1e-8, round-off bounds on 1 or 2 ranks: a wrong sign of the SUPG weight or of V_f, or the
    d = 0 datum on the wrong end, moves the profile by ≥ 1e-3.
    """
    V = 0.86
    msh, tags = layer(comm, kind, h=0.2, radius=radius)
    params = SolidParameters(kind=kind)
    load = LoadSpec(start=CENTRE, speed=V)
    steady = ComovingRidge(msh, tags, params, load)
    steady.solve()
    H_ref = steady.surface.values(steady.displacement)
    frame = TranslatingLayer(msh, tags, params, load, frame_velocity=V)
    for _ in range(5):
        frame.step(1e5)
    assert frame.frame_position == pytest.approx(5 * V * 1e5)
    assert frame.load_centre_in_frame() == pytest.approx(CENTRE)
    assert rms_over_hmax(frame.surface.values(frame.d_n), H_ref) < 1e-10
    # v = ḋ at steady state is the co-moving W = −V ∂_s D: the same field.
    assert global_max(comm, frame.v_n.x.array - steady.velocity.x.array) < 1e-8 * global_max(
        comm, steady.velocity.x.array)
    assert frame.solver.factorisations == 1
    frame.destroy()
    steady.destroy()


@pytest.fixture(scope="module")
def relaxed_v03():
    """From rest to 8τ at V_f = V = 0.3, Δt = 0.25τ, load fixed in the frame; and the co-moving
    solve on the same mesh (planar, h = 0.1ℓ at the load)."""
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    msh, tags = layer(comm, h=0.1)
    load = LoadSpec(start=CENTRE, speed=0.3)
    steady = ComovingRidge(msh, tags, SolidParameters(), load)
    steady_obs = steady.solve()
    H_ref = steady.surface.values(steady.displacement)
    frame = TranslatingLayer(msh, tags, SolidParameters(), load, frame_velocity=0.3)
    for _ in range(32):
        frame.step(0.25)
    result = {"s": frame.surface.s, "H": frame.surface.values(frame.d_n), "H_ref": H_ref,
              "obs": frame.observables(), "steady_obs": steady_obs, "t": frame.t}
    frame.destroy()
    steady.destroy()
    return result


def test_relaxes_to_the_comoving_ridge(relaxed_v03):
    """Time-dependent run from rest (8τ, Δt = 0.25τ) against the co-moving ridge: H(ξ).

    Measured at 8τ: rms/H_max 2.9e-3 over the whole surface and 1.1e-3 for |ξ| ≤ 5ℓ; φ −1.6e-4,
    H(0) −1.1e-3. What is left is not the time step (halving Δt changes the window rms by 1e-4):
    it is the outflow end still relaxing, where v = 0 and d is only carried out of the layer, so
    its error feeds back over ~h_s/V ≈ 90τ (whole-surface rms still 1.6e-3 at 100τ). Tolerances
    2× the measured values: 6e-3 (all), 2.5e-3 (|ξ| ≤ 5), φ 4e-4, H(0) 2.5e-3.
    """
    r = relaxed_v03
    assert r["t"] == pytest.approx(8.0)
    window = np.abs(r["s"] - CENTRE) <= 5.0
    assert rms_over_hmax(r["H"], r["H_ref"]) < 6e-3
    assert rms_over_hmax(r["H"], r["H_ref"], window) < 2.5e-3
    assert r["obs"].phi_rad == pytest.approx(r["steady_obs"].phi_rad, rel=4e-4)
    assert r["obs"].height_at_centre == pytest.approx(r["steady_obs"].height_at_centre,
                                                      rel=2.5e-3)
    assert r["obs"].ridge_lag == pytest.approx(r["steady_obs"].ridge_lag, abs=0.05)


def test_rotation_v03_matches_the_analytical_model(relaxed_v03):
    """φ at V = 0.3 after 8τ in the translating frame against `ridge.rotation`: within 3 %, the
    tolerance of the moving-ridge tests (test_solid_ridge.py). Measured −1.0 % at h = 0.1ℓ (the
    co-moving solve has the same −1.0 %: the mesh, not the frame)."""
    phi_model = ridge.rotation(0.3, ALPHA_S, 0.125, 1.0)
    assert relaxed_v03["obs"].phi_rad == pytest.approx(phi_model, rel=0.03)
    assert relaxed_v03["obs"].ridge_lag < 0  # behind the load, on the liquid side


@pytest.mark.parametrize("scheme", ["backward_euler", "bdf2"])
def test_zero_frame_velocity_is_the_lab_layer(comm, scheme):
    """V_f = 0: the transport rows give ∂_t d = v exactly in the displacement's space, so every
    step equals the step of `KelvinVoigtLayer` with the same scheme (here under a load moving at
    0.5 in the lab, with changes of Δt) to round-off: measured max |Δd| / max |d| ≤ 1.3e-13 (BE);
    asserted 1e-10."""
    msh, tags = layer(comm, h=0.25, fine=(-2.0, 2.0))
    load = LoadSpec(start=CENTRE - 1.0, speed=0.5)
    lab = KelvinVoigtLayer(msh, tags, SolidParameters(), load, scheme=scheme)
    frame = TranslatingLayer(msh, tags, SolidParameters(), load, scheme=scheme)
    on_frame_space = fem.Function(frame.V0)
    for dt in (0.1, 0.1, 0.2, 0.2, 0.05):
        lab.step(dt)
        frame.step(dt)
        on_frame_space.interpolate(lab.d_n)  # P2 into P2 on one mesh: exact
        scale = global_max(comm, on_frame_space.x.array)
        assert scale > 1e-2
        assert global_max(comm, frame.d_n.x.array - on_frame_space.x.array) < 1e-10 * scale
    on_frame_space.interpolate(lab.v_n)
    assert global_max(comm, frame.v_n.x.array - on_frame_space.x.array) < 1e-10 * global_max(
        comm, on_frame_space.x.array)
    assert frame.frame_position == 0.0
    assert frame.inflow_tag is None
    assert frame.solver.factorisations == lab.solver.factorisations
    lab.destroy()
    frame.destroy()


def _carried_profiles(comm, V, dt, t_end, scheme):
    """A load fixed in the lab (and in the material) seen from a frame moving at V: the frame's
    profile around the load against the lab layer's at the same time, on ξ ∈ [−5, 5]."""
    msh, tags = layer(comm, h=0.1, fine=(-1.0 - V * t_end, 1.0))  # fine along the load's path
    load = LoadSpec(start=CENTRE, speed=0.0)
    lab = KelvinVoigtLayer(msh, tags, SolidParameters(), load, scheme=scheme)
    frame = TranslatingLayer(msh, tags, SolidParameters(), load, frame_velocity=V, scheme=scheme)
    for _ in range(int(round(t_end / dt))):
        lab.step(dt)
        frame.step(dt)
    xi = np.linspace(-5.0, 5.0, 201)
    s_lab, H_lab = lab.surface.s, lab.surface.values(lab.d_n)
    s_fr, H_fr = frame.surface.s, frame.surface.values(frame.d_n)
    centre = frame.load_centre_in_frame()
    lab_profile = np.array([value_at(s_lab, H_lab, CENTRE + x) for x in xi])
    frame_profile = np.array([value_at(s_fr, H_fr, centre + x) for x in xi])
    lab.destroy()
    frame.destroy()
    return centre, lab_profile, frame_profile


@pytest.mark.parametrize("scheme, tolerance, ratio", [("backward_euler", 9e-3, 1.6),
                                                     ("bdf2", 1.8e-3, 2.6)])
def test_load_fixed_in_the_material_is_carried_through_the_frame(comm, scheme, tolerance, ratio):
    """Galilean check of the transport: a static load creeping in the lab (2τ) equals the same
    load moving at −V = −1 through the translating frame (same scheme in both), up to the
    transport's time error. Measured at h = 0.1ℓ, rms/H_max over |ξ| ≤ 5ℓ at Δt = 0.1, 0.05,
    0.025, 0.0125τ: BE 8.1e-3, 4.4e-3, 2.4e-3, 1.2e-3 (order 0.9); BDF2 2.8e-3, 8.7e-4, 2.3e-4,
    6.5e-5 (orders 1.7, 1.9, 1.8). Asserted at Δt = 0.05: 2× the measured error, and a ratio
    from Δt = 0.1 to 0.05 above 1.6 (BE, measured 1.82) or 2.6 (BDF2, measured 3.24)."""
    errors = []
    for dt in (0.1, 0.05):
        centre, lab_profile, frame_profile = _carried_profiles(comm, 1.0, dt, 2.0, scheme)
        assert centre == pytest.approx(CENTRE - 2.0)  # the frame moved 2ℓ: the load −2ℓ in it
        errors.append(float(np.sqrt(np.mean((frame_profile - lab_profile) ** 2))
                            / np.max(lab_profile)))
    assert errors[1] < tolerance
    assert errors[0] / errors[1] > ratio, errors


def _run(model, schedule):
    for dt, speed in schedule:
        model.frame_velocity = speed
        model.step(dt)


# Δt and V_f per step: a frame that speeds up, stops, and reverses (the d = 0 end switches).
SCHEDULE = [(0.2, 0.5), (0.2, 0.5), (0.1, 0.8), (0.1, 0.0), (0.2, -0.3), (0.2, -0.3)]


@pytest.mark.parametrize("scheme", ["backward_euler", "bdf2"])
def test_save_restore_and_coupler_face(comm, scheme):
    """Save after three steps of a varying V_f; the next three steps, repeated after a restore
    into the same object and into a fresh one, give the same state: bit-for-bit serially; on 2
    ranks MUMPS's parallel factorisation is reproducible only to round-off (measured 1.9e-14 of d,
    1.0e-13 of v); asserted 1e-12, a decade above that round-off and far below any state left
    unrestored (the velocity changes by O(1) per step). The coupler face: `read` of the
    prescribed traction's values reproduces the prescribed-load step, `solve` restarts from the
    accepted state, `wall_velocity` is ḋ − V_f e_s, `mesh_velocity` is ∂_t d."""
    msh, tags = layer(comm, h=0.5, fine=(-3.0, 3.0))
    load = LoadSpec(kind="gaussian", start=CENTRE, speed=0.3, width=0.75)
    model = TranslatingLayer(msh, tags, SolidParameters(), load, scheme=scheme)
    assert isinstance(model, InterfaceSolver)
    _run(model, SCHEDULE[:3])
    saved = model.save_state()
    _run(model, SCHEDULE[3:])
    first = (model.d_n.x.array.copy(), model.v_n.x.array.copy(), model.t, model.frame_position)
    assert model.frame_position == pytest.approx(0.2 * 0.5 * 2 + 0.1 * 0.8 - 0.2 * 0.3 * 2)
    model.restore_state(saved)
    assert model.t == pytest.approx(0.5) and model.frame_velocity == 0.8
    _run(model, SCHEDULE[3:])
    fresh = TranslatingLayer(msh, tags, SolidParameters(), load, scheme=scheme)
    fresh.restore_state(saved)
    _run(fresh, SCHEDULE[3:])
    scale = global_max(comm, first[0])
    assert scale > 1e-2
    for again in (model, fresh):
        assert global_max(comm, again.d_n.x.array - first[0]) < 1e-12 * scale
        assert global_max(comm, again.v_n.x.array - first[1]) < 1e-12 * global_max(comm,
                                                                                  first[1])
        assert (again.t, again.frame_position) == pytest.approx(first[2:])
    # Coupler face: the Gaussian's values on the interface dofs, read as a traction, act as the
    # prescribed load (the P2 interpolant differs at O(h³) of a 1.5h-wide bump: 5e-2 at most).
    face = TranslatingLayer(msh, tags, SolidParameters(), None, scheme=scheme)
    face.restore_state(saved)
    model.restore_state(saved)
    model.frame_velocity = face.frame_velocity = 0.4
    model.step(0.1)
    xy = face.interface_coordinates()
    centre = load.centre(0.6) - face.frame_position - 0.4 * 0.1  # in the frame, at t + Δt
    gauss = np.exp(-((xy[:, 0] - centre) ** 2) / (2 * 0.75**2)) / (math.sqrt(2 * math.pi) * 0.75)
    traction = np.zeros(face.interface_dofs().size)
    traction[1::2] = gauss[1::2]  # interleaved (x, y): toward the fluid is +y
    face.set_time_step(0.1)
    face.read(0.2 * traction)
    face.solve()
    face.read(traction)
    face.solve()
    np.testing.assert_allclose(face.wall_velocity()[0::2], face.write()[0::2] - 0.4)
    np.testing.assert_allclose(face.wall_velocity()[1::2], face.write()[1::2])
    iface = face.interface_dofs()
    c0 = face.rate_coefficients(0.1)[0]
    rate = (c0 * face.interface_displacement() + face.c1.value
            * face.d_n.x.array[iface] + face.c2.value * face.d_nm1.x.array[iface])
    assert (scheme == "bdf2") == (face.c2.value != 0.0)  # the restored dt_prev switches BDF2 on
    np.testing.assert_allclose(face.mesh_velocity(), rate)
    face.advance()
    diff = global_max(comm, face.d_n.x.array - model.d_n.x.array)
    assert diff < 5e-2 * global_max(comm, model.d_n.x.array - saved["d_n"])
    with pytest.raises(SolverError, match="frame_velocity must be finite"):
        face.frame_velocity = float("nan")
    # "force" mode (the coupled run's): the nodal forces ∫ t·ψ ds of the same P2 traction, added
    # to the momentum rows, give the traction-mode step to round-off.
    forced = TranslatingLayer(msh, tags, SolidParameters(), None, scheme=scheme,
                              interface_load="force")
    forced.restore_state(saved)
    t_h = fem.Function(forced.V0)
    t_h.x.array[iface] = traction
    t_h.x.scatter_forward()
    ds = ufl.Measure("ds", domain=msh, subdomain_data=tags)(int(FacetTag.FREE_SURFACE))
    nodal = fem.assemble_vector(fem.form(ufl.dot(t_h, ufl.TestFunction(forced.V0)) * ds))
    nodal.scatter_reverse(la.InsertMode.add)
    face.restore_state(saved)
    for m in (face, forced):
        m.frame_velocity = 0.4
        m.set_time_step(0.1)
    face.read(traction)
    forced.read(nodal.array[iface])
    face.solve()
    forced.solve()
    assert global_max(comm, forced.d_new.x.array - face.d_new.x.array) < 1e-12 * global_max(
        comm, face.d_new.x.array)
    for m in (model, fresh, face, forced):
        m.destroy()


def test_two_ranks_give_the_serial_numbers(comm):
    """A coarse run at V_f = 0.86 (load fixed in the frame, 10 steps of 0.2τ) against the digits of
    the serial run: MUMPS is direct, so 2 ranks differ by assembly-order round-off only (1e-9)."""
    msh, tags = layer(comm, h=0.2)
    frame = TranslatingLayer(msh, tags, SolidParameters(), LoadSpec(start=CENTRE, speed=0.86),
                             frame_velocity=0.86)
    for _ in range(10):
        frame.step(0.2)
    obs = frame.observables()
    assert obs.height_at_centre == pytest.approx(SERIAL_H0, rel=1e-9)
    assert obs.phi_rad == pytest.approx(SERIAL_PHI, rel=1e-9)
    frame.destroy()


SERIAL_H0 = 0.41447402255699384
SERIAL_PHI = 0.2482220738168389


def test_reused_factors_give_the_fresh_answer(comm):
    """`solver.solid_factorisation = "reuse"`: a frame whose V_f and Δt change every step, as a
    following frame's do, gives the fresh-factorisation answer to the linear tolerance, with one
    factorisation per sign of V_f instead of one per step.

    V_f swings between 0.7 and 1.3 and Δt between 0.02 and 0.025τ (ratio 1.25 < the refactor
    ratio 2), then V_f turns negative (the inflow datum d = 0 moves to the other end) and positive
    again: 3 factorisations against 10. Measured on 1 rank at FGMRES rtol 1e-10: max |Δd|/max |d|
    1.9e-9, max |Δv|/max |v| 2.9e-9, 5–6 iterations per solve with old factors; asserted 5e-9
    and 8e-9. Keeping the old factors across the sign change would not fail the solve, only
    the count; refactorising every step would fail the count too.
    """
    from soft_wetting.factor_reuse import FactorisationSettings

    msh, tags = layer(comm, h=0.2)
    speeds = [1.0 + 0.3 * math.sin(0.4 * k) for k in range(8)] + [-0.2, 0.5]
    states = {}
    for mode in ("fresh", "reuse"):
        frame = TranslatingLayer(msh, tags, SolidParameters(), LoadSpec(start=CENTRE, speed=1.0),
                                 frame_velocity=1.0,
                                 factorisation=FactorisationSettings(mode=mode, max_krylov=10))
        iterations = []
        for k, speed in enumerate(speeds):
            frame.frame_velocity = speed
            frame.step(0.025 if k % 3 == 0 else 0.02)
            iterations.append(frame.solver.krylov_iterations)
        states[mode] = (frame.d_n.x.array.copy(), frame.v_n.x.array.copy(),
                        frame.solver.factorisations, iterations)
        frame.destroy()
    (d0, v0, n_fresh, _), (d1, v1, n_reuse, its) = states["fresh"], states["reuse"]
    assert n_fresh == len(speeds) and n_reuse == 3
    assert 1 <= max(its) <= 10
    assert global_max(comm, d1 - d0) < 5e-9 * global_max(comm, d0)
    assert global_max(comm, v1 - v0) < 8e-9 * global_max(comm, v0)
