"""soft_wetting.analysis on a live coupled system: the gatherers hand the pure functions the right
arrays (the unit tests check the functions themselves on synthetic inputs).

The tiny tube (`soft_wetting.testing.cases.TINY`) after three steps of 0.1τ, at rest, at V̄ = 0.3
and at V̄ = 0.3 in the translating frame (whose mesh has moved by X_f: the analysis must find the
wall under the contact line at z_cl − X_f). The references are the system's own observables (the
same quantities computed another way) and the line force of the ideal traction, ∫ r T dz = γR in
the tube (R = 4ℓ).
"""

from __future__ import annotations

import math

import pytest

from soft_wetting.analysis.isoline import isoline_profile
from soft_wetting.analysis.material_frame import material_frame
from soft_wetting.analysis.wall_load import (
    meniscus_balance,
    meniscus_pressure,
    model_under_wall_load,
    wall_load,
    wall_pressure_step,
)
from soft_wetting.testing.cases import tiny_scene

RADIUS = 4.0  # ℓ, the tiny tube


def _stepped(*keys: str):
    """The tiny tube's coupled system with ``keys`` set, after three accepted steps of 0.1τ."""
    from mpi4py import MPI

    from soft_wetting.coupling.system import CoupledSoftWetting

    scene = tiny_scene("time.dt_over_tau=0.1", "time.dt_max_over_tau=0.1", *keys)
    system = CoupledSoftWetting(scene, MPI.COMM_WORLD)
    t = 0.0
    for _ in range(3):
        system.try_step(t, 0.1)
        system.accept()
        t += 0.1
    return system


@pytest.fixture(scope="module", params=[(0.0, "lab"), (0.3, "lab"), (0.3, "translating")],
                ids=["rest", "moving", "translating"])
def analysed(request):
    speed, frame = request.param
    system = _stepped(f"forcing.speed_ratio={speed!r}", f"frame.kind={frame}")
    if frame == "translating":
        assert system.frame_position > 0.05  # the mesh has moved by more than the tolerances
    out = (speed, system.observables(), wall_load(system), material_frame(system),
           isoline_profile(system), model_under_wall_load(system))
    system.close()
    return out


def test_the_nodal_load_reproduces_the_observed_force_angle(analysed):
    # The same capillary forces summed after the transfer instead of before: round-off
    # (measured 5e-14 relative), bounded with room for another summation order on 2 ranks.
    _, obs, load, _, _, _ = analysed
    assert load["phi_force_nodal_deg"] == pytest.approx(obs["phi_force_deg"], rel=1e-11)


def test_the_nodal_load_is_the_ideal_line_force_centred_at_the_material_point(analysed):
    # ∫ r T dz = γR: measured 1.1–1.2% low on this coarse mesh (one cell per ε), bounded at
    # 2.5×; centroid within 1e-3ℓ of s_cl (ε = 0.125ℓ), bounded at 3×; rms width 1.7–2.6%
    # below the ideal T's, bounded at 2.5×.
    _, _, load, _, _, _ = analysed
    assert load["capillary_force_normal_sum"] == pytest.approx(RADIUS, rel=0.03)
    assert abs(load["load_centroid_minus_s_cl_over_ell"]) < 3e-3
    assert load["load_rms_width_over_eps"] == pytest.approx(
        load["load_rms_width_ideal_over_eps"], rel=0.065)


def test_moving_meniscus_sees_a_braking_slope(analysed):
    # At rest the weighted slope is ~0.007°; at V̄ = 0.3 the ridge tilts the wall under the
    # load by ~0.8° (braking: positive), the current-frame value within 1% of it.
    speed, _, load, _, _, _ = analysed
    if speed == 0.0:
        assert abs(load["phi_w_sim_deg"]) < 0.05
    else:
        assert load["phi_w_sim_deg"] > 0.5
        assert load["phi_w_sim_current_frame_deg"] == pytest.approx(load["phi_w_sim_deg"],
                                                                    rel=0.02)


def test_material_frame_agrees_with_the_system_observables(analysed):
    # Both solve s_cl + d_z(s_cl) = z_cl − X_f on the wall's P2 edges: equal to round-off. (With
    # chords between nodes the two differed by up to 8e-5ℓ in the translating case, and a lab z_cl
    # in the translating mesh by X_f = 0.09ℓ.)
    _, obs, _, frame, _, _ = analysed
    assert frame["wall_dz_at_cl_over_ell"] == pytest.approx(obs["wall_dz_at_cl_over_ell"],
                                                            abs=1e-12)
    assert frame["ridge_lag_material_over_ell"] == pytest.approx(obs["ridge_lag_over_ell"],
                                                                 abs=1e-12)


def test_isoline_profile_contains_the_observed_phi_iso(analysed):
    # MODEL §8's φ_iso is the 4–8ε window: the same fit on the same points.
    _, obs, _, _, iso, _ = analysed
    assert iso["phi_iso_4_8eps_deg"] == pytest.approx(obs["phi_iso_deg"], rel=1e-12)


def test_the_model_under_the_runs_own_load(analysed):
    # On this coarse mesh the fluid's load is nearly T (rms width 0.78–0.79ε against 0.80ε), so
    # the model under it is near the model's own: measured φ_w +2.1 % (lab), +0.8 %
    # (translating), bounded at 5 %; at rest 0.0000° (symmetric load), bounded at 0.01°. (Where
    # the window sits is checked by the material-frame and line-force tests above.)
    speed, _, _, _, _, model = analysed
    if speed == 0.0:
        assert abs(model["phi_w_model_sim_load_deg"]) < 0.01
    else:
        assert model["phi_w_model_sim_load_deg"] == pytest.approx(model["phi_w_model_deg"],
                                                                  rel=0.05)


def test_the_wall_carries_the_laplace_pressure_of_a_resting_meniscus():
    # At rest at θ = 60° the meniscus is a cap of rotation φ = −30° (φ_iso reads −26°) and
    # Laplace pressure 2γ sin φ/R = −0.25 G0 (R = 4ℓ): the wetting liquid, on the ξ < 0 side,
    # presses the wall less than the gas. The wall's non-capillary step across the contact line
    # after three steps of 0.1τ: measured −0.2475 (−1.0 %), bounded at 3 %. (Without the tube's
    # weight r = R it read 4× that.)
    system = _stepped("forcing.speed_ratio=0.0", "fluid.contact_angle_deg=60",
                      "mesh.interface_band_over_ell=1.2")
    laplace = meniscus_pressure("axisymmetric", RADIUS, 1.0, math.radians(-30.0))
    assert laplace == pytest.approx(-0.25, rel=1e-12)
    assert wall_pressure_step(system) == pytest.approx(laplace, rel=0.03)
    # The same balance on the axis, at rest: the isoline's own curvature gives 2γκ = −0.2519
    # (+0.8 %), the chemical potential 2μ = −0.2486, the pressure's jump between ±2ℓ −0.2484
    # (μ uniform across the interface: the jump is μ[c] to 0.08 %), and the potential force on
    # the central meniscus is the Korteweg stress's of the same c to 0.25 %. Bounds 3 %, 0.25 %
    # and 1 %.
    balance = meniscus_balance(system)
    assert balance["potential_over_korteweg"] == pytest.approx(1.0, abs=0.01)
    assert balance["laplace_axis_over_g0"] == pytest.approx(laplace, rel=0.03)
    assert balance["two_mu_axis_over_g0"] == pytest.approx(laplace, rel=0.03)
    assert balance["pressure_jump_axis_over_g0"] == pytest.approx(
        balance["two_mu_axis_over_g0"], rel=0.0025)
    system.close()


def test_the_korteweg_form_carries_the_meniscus_curvature_s_pressure():
    # The resting 60° meniscus with the bulk stress σ_K:∇ψ: its pressure jumps by its own
    # geometry's Laplace pressure (γκ from the isoline −0.2462, the jump −0.2425: −1.5 %), not by
    # 2μ (−0.2338) as the potential form's does; the wall's step −0.2396 (−4.2 % of −0.25).
    # Bounds 4 % and 10 %.
    system = _stepped("forcing.speed_ratio=0.0", "fluid.contact_angle_deg=60",
                      "mesh.interface_band_over_ell=1.2", "fluid.capillary_form=korteweg")
    assert system.fluid.coeffs.capillary_form == "korteweg"
    balance = meniscus_balance(system)
    assert balance["pressure_jump_axis_over_g0"] == pytest.approx(
        balance["laplace_axis_over_g0"], rel=0.04)
    assert balance["wall_pressure_step_over_g0"] == pytest.approx(-0.25, rel=0.10)
    system.close()
