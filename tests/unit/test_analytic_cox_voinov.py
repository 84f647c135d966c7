"""Cox-Voinov relations of MODEL §6."""

from __future__ import annotations

import math

import pytest

from soft_wetting.analytic import cox_voinov as cv

pytestmark = pytest.mark.serial  # pure Python


def test_equal_viscosity_slope_at_ninety_degrees():
    # MODEL §6: f(π/2, 1) = 2π/(π²/4 − 1) = 4.28
    assert cv.cox_function(math.pi / 2, 1.0) == pytest.approx(cv.COX_EQUAL_VISCOSITY_SLOPE,
                                                             rel=1e-14)
    assert cv.COX_EQUAL_VISCOSITY_SLOPE == pytest.approx(4.28, abs=5e-3)
    # at v = v_ℓ (Ca = 3.3e-4), ln(L/λ) = 5…10: 0.4–0.8° (MODEL)
    lo, hi = (math.degrees(cv.cox_voinov_rotation(3.3e-4, r)) for r in (5.0, 10.0))
    assert lo == pytest.approx(0.4, abs=0.05) and hi == pytest.approx(0.8, abs=0.05)


def test_general_form_reduces_to_linear_rotation_near_ninety_degrees():
    # g(θ) − g(π/2) = Ca ln: for Ca ln = 1e-3 the rotation is f·x + O(x²) with f′/f ~ 1,
    # so the linear form is accurate to ~1e-3 relative.
    x = 1e-3
    theta = cv.cox_voinov_angle(math.pi / 2, 1e-4, x / 1e-4)
    assert (theta - math.pi / 2) == pytest.approx(cv.cox_voinov_rotation(1e-4, x / 1e-4),
                                                  rel=3e-3)


def test_inviscid_ambient_small_angle_limit():
    # λ = 0, small angles: θ³ − θ_m³ = 9 Ca ln(L/λ); corrections are O(θ²) ≈ 1e-2 at θ ≈ 0.1.
    theta_m, ca, log_ratio = 0.05, 1e-5, 10.0
    theta = cv.cox_voinov_angle(theta_m, ca, log_ratio, viscosity_ratio=0.0)
    expected = (theta_m**3 + 9 * ca * log_ratio) ** (1 / 3)
    assert theta == pytest.approx(expected, rel=5e-3)
    with pytest.raises(ValueError):
        cv.cox_voinov_angle(math.pi / 2, 10.0, 10.0)


def test_equal_viscosities_are_symmetric_about_ninety_degrees():
    # λ = 1: swapping the fluids maps θ to π − θ; f(π/2, 0) = 4/π is Cox's inviscid-ambient value.
    for theta in (1e-3, 0.3, 1.2, 2.9, math.pi - 1e-6):
        assert cv.cox_function(theta, 1.0) == pytest.approx(cv.cox_function(math.pi - theta, 1.0),
                                                            rel=1e-9)
    assert cv.cox_function(math.pi / 2, 0.0) == pytest.approx(4.0 / math.pi, rel=1e-14)
