"""The analytical ridge model (MODEL.md §5) against MODEL's tables, its limits and cross-checks.

MODEL's numbers come from an independent FFT solution and are printed to 3-5 significant digits,
so each comparison allows max(1e-3 relative, half a unit in the last printed digit). The default
quadrature reaches ~1e-12 (its own error estimate, asserted below), far inside these tolerances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from model_tables import PROFILE_TABLE, PROFILE_XI, TIP_TABLE, WALL_TABLE

from soft_wetting.analytic import ridge
from soft_wetting.analytic.quadrature import QuadratureSettings

pytestmark = pytest.mark.serial  # pure numpy: nothing to gain from running it on every rank

P = ridge.RidgeParameters


def _printed_tol(printed: str) -> float:
    """Half a unit in the last printed digit of a table entry."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0**-decimals


def _assert_table(computed: float, printed: str) -> None:
    expected = float(printed)
    tol = max(1e-3 * abs(expected), _printed_tol(printed))
    assert abs(computed - expected) <= tol, (computed, printed)




def test_tip_rotation_table():
    speeds = list(TIP_TABLE)
    res = ridge.rotation_result(speeds)
    assert res.error.max() < 1e-10
    for v, phi in zip(speeds, np.degrees(res.value), strict=True):
        _assert_table(phi, TIP_TABLE[v])


def test_interface_rotation_table():
    speeds = list(WALL_TABLE)
    res = ridge.interface_rotation_result(speeds)
    assert res.error.max() < 1e-10
    for v, phi in zip(speeds, np.degrees(res.value), strict=True):
        _assert_table(phi, WALL_TABLE[v])


def test_maxima_of_both_rotations():
    # MODEL: tip maximum 15.09° at V ≈ 0.86 (0.860 in the α_s list); φ_w maximum 12.59° at V ≈ 0.94.
    v_tip, phi_tip = ridge.maximum_rotation()
    v_w, phi_w = ridge.maximum_rotation(which="interface")
    _assert_table(v_tip, "0.860")
    _assert_table(math.degrees(phi_tip), "15.09")
    _assert_table(v_w, "0.94")
    _assert_table(math.degrees(phi_w), "12.59")


def test_profile_table():
    speeds = list(PROFILE_TABLE)
    res = ridge.profile_result(PROFILE_XI, speeds)
    assert res.error.max() < 1e-10
    expected = np.array([PROFILE_TABLE[v] for v in speeds])
    # 5 decimals printed on values ≥ 0.064: 1e-3 relative is the tighter bound everywhere.
    np.testing.assert_allclose(res.value, expected, rtol=1e-3, atol=0)


def test_static_profile_symmetric_and_no_rotation():
    xi = np.linspace(-4.0, 4.0, 161)
    h = ridge.profile(xi, 0.0)
    np.testing.assert_allclose(h, h[::-1], rtol=0, atol=1e-13)
    assert ridge.rotation(0.0) == 0.0
    assert ridge.interface_rotation(0.0) == 0.0
    assert abs(h[80] - 0.542) < 5e-4  # MODEL: H(0) = 0.542 ℓ
    # MODEL: the ridge is flanked by shallow dips, H(±20ℓ) ≈ −0.03ℓ (printed to one digit).
    dips = ridge.profile([-20.0, 20.0], 0.0)
    assert np.all(np.abs(dips + 0.03) < 0.005)


def test_rotation_linear_at_small_speed():
    # φ = aV + O(V³) (φ is odd in V); at V ≤ 2e-3 the cubic correction is ~(V/0.3)² ≈ 4e-5.
    v = np.array([1e-3, 2e-3])
    phi = ridge.rotation(v)
    slope = phi / v
    assert abs(slope[1] / slope[0] - 1.0) < 2e-4
    _assert_table(slope[0], "0.69")  # MODEL: φ ≈ 0.69 V
    # the large-V tail: φ·V = 0.70, 0.78, 0.80 at V = 10, 20, 30 (MODEL)
    big = np.array([10.0, 20.0, 30.0])
    for got, printed in zip(ridge.rotation(big) * big, ["0.70", "0.78", "0.80"], strict=True):
        _assert_table(got, printed)


def test_exact_angle_differs_little():
    v = np.geomspace(1e-2, 1e2, 60)
    diff = np.degrees(ridge.rotation(v) - ridge.rotation_exact(v))
    assert np.all(diff >= 0.0)
    assert diff.max() < 0.36  # MODEL: ≤ 0.35°
    np.testing.assert_allclose(ridge.rotation_exact(v), np.arctan(ridge.rotation(v)), rtol=1e-14)


def test_incompressible_layer_has_zero_mean_displacement():
    # ∫H dξ = Ĥ(0) = 0. A thin layer (h_s = 2.6ℓ) and a wide traction keep the integral cheap.
    # On [−40, 40] the trapezoid rule (step 0.1 = ε/5) is exact to ~e^{−70}: the integrand is
    # analytic within 1.1ℓ of the real axis (the poles of sech⁴). Beyond ±40 the bonded layer's far
    # field decays exponentially (decay length ≈ 3.5ℓ here); that tail, H(±L)·λ with λ fitted from
    # H(±L) and H(±(L−5)), is added.
    p = P(alpha_s=0.38, eps_over_ell=0.5)
    xi = np.linspace(-40.0, 40.0, 801)
    for v in (0.0, 1.0):
        h = ridge.profile_result(xi, [v], p).value[0]
        inner = h[50:-50]  # ξ = ±35
        assert np.all(h[[0, -1]] < 0.0) and np.all(inner[[0, -1]] < 0.0)
        lam = 5.0 / np.log(inner[[0, -1]] / h[[0, -1]])
        tail = float(np.sum(h[[0, -1]] * lam))
        total = np.trapezoid(h, xi) + tail
        assert abs(tail) > 1e-6  # the tail correction matters at this tolerance ...
        assert abs(total) < 1e-7 * np.trapezoid(np.abs(h), xi)  # ... and closes the balance


def test_ridge_maximum_lags_behind_the_contact_line():
    xi = np.linspace(-3.0, 3.0, 1201)
    speeds = [0.0, 0.1, 0.3, 1.0, 3.0]
    h = ridge.profile_result(xi, speeds, P()).value
    x_peak = xi[np.argmax(h, axis=1)]
    assert x_peak[0] == 0.0
    assert np.all(x_peak[1:] < 0.0)
    assert np.all(np.diff(x_peak[1:]) < 0.0)  # the lag grows with speed


def test_rotation_matches_finite_difference_of_profile():
    # Central difference with δ = 1e-3: truncation δ²H‴/6 with H‴ ~ H″/ε ~ 25 gives ~4e-6.
    delta = 1e-3
    for v in (0.3, 1.0, 3.0):
        h = ridge.profile([-delta, delta], v)
        fd = -(h[1] - h[0]) / (2.0 * delta)
        assert abs(fd - ridge.rotation(v)) < 2e-5


def test_interface_rotation_is_traction_weighted_slope():
    # φ_w = −∫T H′ dξ/γ = ∫T′ H dξ/γ (T vanishes at ±3ℓ like e^{−68}). The trapezoid rule with
    # step 0.005 = ε/25 on this smooth decaying integrand is accurate far below 1e-7.
    eps = 0.125
    xi = np.linspace(-3.0, 3.0, 1201)
    s = xi / (math.sqrt(2.0) * eps)
    t = ridge.traction(xi, eps)
    dt = t * (-4.0 * np.tanh(s)) / (math.sqrt(2.0) * eps)
    for v in (0.3, 1.0):
        h = ridge.profile(xi, v, eps_over_ell=eps)
        assert abs(np.trapezoid(dt * h, xi) - ridge.interface_rotation(v)) < 1e-7


def test_rotations_under_a_given_load():
    # Handed the phase-field transform, the general integrals are the model's own (same rule:
    # round-off). A load centred at +d makes the ridge H(ξ − d), so −H′(0) becomes −H′(−d) of
    # the centred ridge: a central difference with δ = 1e-3 (truncation ~4e-6, as above). A
    # Gaussian handed as a transform equals kind="gaussian".
    V, a, e, d = 0.3, ridge.PAPER_ALPHA_S, ridge.PAPER_EPS_OVER_ELL, 0.01
    q_max = ridge.RidgeParameters().q_max()
    tip, phi_w = ridge.rotations_under_load(V, lambda Q: ridge.traction_hat(Q, e), q_max, a)
    assert float(tip.value) == pytest.approx(ridge.rotation(V), rel=1e-12)
    assert float(phi_w.value) == pytest.approx(ridge.interface_rotation(V), rel=1e-12)
    assert float(tip.error) < 1e-9 and float(phi_w.error) < 1e-9

    shifted, _ = ridge.rotations_under_load(
        V, lambda Q: ridge.traction_hat(Q, e) * np.exp(-1j * Q * d), q_max, a)
    h = ridge.profile([-d - 1e-3, -d + 1e-3], V)
    assert abs(float(shifted.value) + (h[1] - h[0]) / 2e-3) < 2e-5
    assert float(shifted.value) < 0.9 * ridge.rotation(V)  # 0.01ℓ = ε/12 moves it by −14 %

    w = 0.08
    gauss, gauss_w = ridge.rotations_under_load(V, lambda Q: np.exp(-0.5 * (Q * w) ** 2),
                                                ridge.RidgeParameters(kind="gaussian",
                                                                      width_over_ell=w).q_max(), a)
    assert float(gauss.value) == pytest.approx(
        ridge.rotation(V, kind="gaussian", width_over_ell=w), rel=1e-10)
    assert float(gauss_w.value) == pytest.approx(
        ridge.interface_rotation(V, kind="gaussian", width_over_ell=w), rel=1e-10)


def test_fixed_rule_agrees_with_adaptive_quad_and_error_estimates_bound_the_error():
    coarse = QuadratureSettings(points_per_panel=4, panels_per_decade=1)
    for v in (0.1, 1.0, 10.0):
        for weighted in (False, True):
            ref, ref_err = ridge.rotation_quad(v, weighted=weighted)
            assert ref_err < 1e-11
            f = ridge.interface_rotation_result if weighted else ridge.rotation_result
            fine = f(v)
            assert abs(fine.value[0] - ref) < 1e-11
            rough = f(v, quadrature=coarse)
            actual = abs(rough.value[0] - ref)
            assert actual > 1e-10  # the crude rule is visibly off ...
            assert rough.error[0] >= actual  # ... and its estimate covers that


@pytest.mark.parametrize("alpha_s,eps", [(0.38, 0.01), (0.0038, 0.01), (0.038, 0.125)])
def test_error_estimate_covers_extreme_parameters(alpha_s, eps):
    # The default rule against adaptive quad (its abserr ≤ 1e-13) at thin/thick layers, a narrow
    # interface and speeds spanning 1e-3 … 100: the estimate must not be below the difference.
    for v in (1e-3, 1.0, 100.0):
        for weighted in (False, True):
            ref, ref_err = ridge.rotation_quad(v, alpha_s, eps, weighted=weighted)
            assert ref_err < 1e-13
            f = ridge.interface_rotation_result if weighted else ridge.rotation_result
            res = f(v, alpha_s, eps)
            assert abs(res.value[0] - ref) <= res.error[0] + ref_err
            assert res.error[0] < 1e-12  # and the default rule is near round-off there


def test_gamma_ratio_scales_linearly():
    np.testing.assert_allclose(ridge.rotation([0.3, 3.0], gamma_ratio=2.0),
                               2.0 * ridge.rotation([0.3, 3.0]), rtol=1e-13)
    np.testing.assert_allclose(ridge.profile([0.0, 1.0], 1.0, gamma_ratio=0.5),
                               0.5 * ridge.profile([0.0, 1.0], 1.0), rtol=1e-13)


def test_maximum_speed_nearly_independent_of_alpha_s():
    # MODEL §5.4: V_max = 0.861, 0.861, 0.860, 0.849, 0.802 for α_s = 0.0038 … 0.38 at ε/ℓ = 0.125;
    # thick layer 0.861.
    alphas = [0.0038, 0.012, 0.038, 0.12, 0.38]
    for a, printed in zip(alphas, ["0.861", "0.861", "0.860", "0.849", "0.802"], strict=True):
        _assert_table(ridge.maximum_rotation(P(alpha_s=a))[0], printed)
    _assert_table(ridge.maximum_rotation(P(thick_layer=True))[0], "0.861")
    # at fixed ε = 4.75 µm, ε/ℓ = 0.125·0.038/α_s: 2.16, 1.21, 0.86, 0.71, 0.63
    for a, printed in zip(alphas, ["2.16", "1.21", "0.86", "0.71", "0.63"], strict=True):
        _assert_table(ridge.maximum_rotation(P(alpha_s=a, eps_over_ell=0.125 * 0.038 / a))[0],
                      printed)


def test_maximum_rotation_grows_as_interface_width_shrinks():
    # MODEL §5.4: V_max = 0.63, 0.69, 0.86, 1.09; φ_max = 35.6°, 26.2°, 15.1°, 9.5°.
    eps = [0.01, 0.03, 0.125, 0.3]
    maxima = [ridge.maximum_rotation(P(eps_over_ell=e)) for e in eps]
    phis = [math.degrees(m[1]) for m in maxima]
    assert all(a > b for a, b in zip(phis, phis[1:], strict=False))
    for (v, _), phi, pv, pphi in zip(maxima, phis, ["0.63", "0.69", "0.86", "1.09"],
                                     ["35.6", "26.2", "15.1", "9.5"], strict=True):
        _assert_table(v, pv)
        _assert_table(phi, pphi)


def test_layer_kernel_limits_and_stability():
    x_thin = np.array([1e-8, 1e-4, 1e-3])
    # K = (2/3)x³(1 − (8/15)… x²): relative deviation ≤ x² ≤ 1e-6 here.
    np.testing.assert_allclose(ridge.layer_kernel(x_thin), (2.0 / 3.0) * x_thin**3, rtol=2e-6)
    assert abs(ridge.layer_kernel(40.0) - 1.0) < 1e-15
    big = ridge.layer_kernel(np.array([1e3, 1e6]))
    assert np.all(big == 1.0)
    # series (x < 0.5) and exponential form (x ≥ 0.5) against the closed form where it is
    # accurate (cancellation error ~1e-16·6/(2x)² ≤ 1e-14 for x ≥ 0.2)
    x = np.array([0.2, 0.3, 0.45, 0.4999, 0.5, 0.5001, 0.8, 2.0, 8.0])
    closed = (np.sinh(2 * x) - 2 * x) / (np.cosh(2 * x) + 2 * x**2 + 1)
    np.testing.assert_allclose(ridge.layer_kernel(x), closed, rtol=1e-13)
    xs = np.geomspace(1e-6, 50.0, 2000)
    assert np.all(np.diff(ridge.layer_kernel(xs)) >= 0.0)


def test_traction_transforms():
    for kind in ridge.TRACTION_KINDS:
        assert ridge.traction_hat(0.0, 0.125, kind) == pytest.approx(1.0, abs=1e-15)
    # the phase-field transform against direct quadrature of T(ξ)cos(Qξ): the integrand is
    # smooth and decays like e^{−4|ξ|/(√2ε)}; trapezoid on 4001 points over ±4ℓ is exact to ~1e-13.
    eps = 0.125
    xi = np.linspace(-4.0, 4.0, 4001)
    t = ridge.traction(xi, eps)
    assert np.trapezoid(t, xi) == pytest.approx(1.0, rel=1e-12)
    q = np.array([0.5, 3.0, 10.0, 25.0])
    direct = np.trapezoid(t[None, :] * np.cos(q[:, None] * xi[None, :]), xi, axis=1)
    np.testing.assert_allclose(ridge.traction_hat(q, eps), direct, rtol=1e-9, atol=1e-13)
    # the Gaussian's default width matches the second moment: T̂ differ only at O(Q⁴)
    # (ratio 16 for doubled Q, up to an O(Q²ε²) ≈ 1e-3 correction; Q this large beats round-off)
    small = np.array([0.1, 0.2])
    d = ridge.traction_hat(small, eps, "gaussian") - ridge.traction_hat(small, eps)
    assert abs(d[1] / d[0] / 16.0 - 1.0) < 1e-2
    # 2·gamma_ratio doubles the traction
    assert ridge.traction(0.1, eps, 2.0) == pytest.approx(2.0 * ridge.traction(0.1, eps))


def test_delta_traction_cutoff_is_log_equivalent():
    # The stated cut-off makes ∫[T̂ₙ − Θ(Q_c − Q)] dQ/Q vanish, so the δ rotation approaches the
    # phase-field one at large V, where φ ∝ ∫T̂ₙ dQ/Q (MODEL §5.4, "why it must be regularised").
    eps = 0.125
    qc = ridge.delta_cutoff(eps)
    from scipy import integrate

    def f(q: float) -> float:
        return (ridge.traction_hat(q, eps)[()] - (1.0 if q <= qc else 0.0)) / q

    val = sum(integrate.quad(f, a, b, limit=200)[0] for a, b in [(0, qc), (qc, 400.0)])
    assert abs(val) < 1e-10
    ratio = ridge.rotation([10.0, 30.0], kind="delta") / ridge.rotation([10.0, 30.0])
    np.testing.assert_allclose(ratio, 1.0, atol=2e-4)
    assert abs(ridge.rotation(1.0, kind="delta") / ridge.rotation(1.0) - 1.0) > 5e-3


def test_thick_layer_profile_is_relative_to_origin():
    xi = np.array([-1.0, 0.0, 1.0])
    h = ridge.profile(xi, 0.0, thick_layer=True)
    assert h[1] == 0.0
    assert h[0] == pytest.approx(h[2], abs=1e-13) and h[0] < 0.0


def test_pressure_step_rotation_is_the_step_load_integrated_directly():
    """The reciprocity shortcut against the step load's own transform, −iΔp T̂ₙ/Q, integrated
    with scipy's adaptive quadrature: −H′(0) = (1/π)∫ Q Im Ĥ dQ = −(Δp/π)∫ Re(T̂ₙ/D) dQ."""
    from scipy import integrate

    a, eps, dp = ridge.PAPER_ALPHA_S, ridge.PAPER_EPS_OVER_ELL, 0.0064
    for V in (0.1, 1.0):
        def integrand(Q, weighted, V=V):
            kernel = ridge.layer_kernel(np.array([Q / a]))[0]
            d = Q * Q + 2.0 * Q * (1.0 - 1j * V * Q) / kernel
            h = ridge.traction_hat(np.array([Q]), eps)[0]
            step = -1j * dp * h / Q  # the smoothed step −Δp Θ(−ξ), transformed
            return Q * ((step * (h if weighted else 1.0)) / d).imag

        for which, weighted in (("tip", False), ("interface", True)):
            direct = sum(integrate.quad(integrand, lo, hi, args=(weighted,), limit=400)[0]
                         for lo, hi in ((0, 1e-2), (1e-2, 1), (1, 10), (10, 100), (100, 2e3)))
            got = ridge.pressure_step_rotation(V, dp, P(), which)
            assert got == pytest.approx(direct / math.pi, rel=1e-6), (V, which)
            # an overpressure on the wetted side lowers the wall behind the line: less rotation
            assert got < 0.0
    # linear in Δp, and at the tip Δp times the ridge's height at the contact line
    assert ridge.pressure_step_rotation(0.3, 0.02) == pytest.approx(
        -0.02 * ridge.profile([0.0], 0.3)[0], rel=1e-9)
    with pytest.raises(ValueError, match="which"):
        ridge.pressure_step_rotation(0.3, 0.01, which="apex")


def test_si_wrappers():
    si = ridge.SIParameters()
    assert si.ell == pytest.approx(38e-6)
    assert si.velocity_scale == pytest.approx(0.038 / 3.0)
    assert ridge.rotation_si(si.velocity_scale) == pytest.approx(ridge.rotation(1.0), rel=1e-13)
    assert ridge.rotation_si([si.velocity_scale], which="interface")[0] == pytest.approx(
        ridge.interface_rotation(1.0), rel=1e-13)
    h0 = ridge.profile_si([0.0], 0.0)[0]
    assert h0 == pytest.approx(0.54213 * 38e-6, rel=1e-4)  # MODEL: ≈ 20.6 µm


def test_invalid_inputs_are_rejected():
    with pytest.raises(ValueError):
        ridge.rotation(-1.0)
    with pytest.raises(ValueError):
        ridge.traction_hat(1.0, 0.1, kind="box")
    with pytest.raises(ValueError):
        P(alpha_s=0.0)
    with pytest.raises(ValueError):
        ridge.maximum_rotation(v_bounds=(1e-2, 0.1))  # the maximum lies outside
