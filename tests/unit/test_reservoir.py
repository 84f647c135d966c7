"""The reservoir inlet (soft_wetting.fluid.reservoir) makes a narrow tube's meniscus rotate as a
meniscus across the equivalent radius would, while the contact line is pinned.

The check is geometric and independent of the module's algebra: the stored volume per rotation
of a spherical cap is integrated numerically, the narrow tube's own cap and the reservoir's
volume K⁻¹·p share the imposed flux, and the rotation rate must be the wide tube's
A(R_eff)·V̄/m(R_eff).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_wetting.fluid.reservoir import Reservoir, stiffness


def cap_volume(radius: float, phi: float, axisymmetric: bool) -> float:
    """The volume between a flat meniscus and one rotated by φ at the wall (a circular cap of
    radius ρ = R/sin φ), in the forms' measure: ∫ h r dr (2π dropped), or ∫ h dx (half-channel)."""
    rho = radius / math.sin(phi)
    x = np.linspace(0.0, radius, 20001)
    h = np.sqrt(rho**2 - x**2) - math.sqrt(rho**2 - radius**2)
    return float(np.trapezoid(h * x if axisymmetric else h, x))


def section(radius: float, axisymmetric: bool) -> float:
    """A(R) = ∫ w ds over the cross-section."""
    return radius**2 / 2.0 if axisymmetric else radius


@pytest.mark.parametrize("axisymmetric", [True, False])
def test_pinned_rotation_rate_is_the_wide_tubes(axisymmetric):
    R_s, R_eff, gamma, speed, phi = 5.0, 80.0, 1.3, 2.0, 1e-3
    k = 2.0 if axisymmetric else 1.0  # Laplace pressure of the flat meniscus: kγφ/R_s
    m = {R: cap_volume(R, phi, axisymmetric) / phi for R in (R_s, R_eff)}
    K = stiffness(R_s, R_eff, gamma, axisymmetric)
    # pinned contact line: A_s·V̄ = A_s·dL/dt + m_s·dφ/dt with K·L = kγφ/R_s
    rate = section(R_s, axisymmetric) * speed / (
        section(R_s, axisymmetric) * k * gamma / (K * R_s) + m[R_s])
    wide = section(R_eff, axisymmetric) * speed / m[R_eff]
    # the cap's volume is linear in φ to O(φ²) = 1e-6 and the quadrature is exact to 1e-8
    assert rate == pytest.approx(wide, rel=1e-5)
    assert wide == pytest.approx((4.0 if axisymmetric else 3.0) * speed / R_eff, rel=1e-5)


def test_the_lag_integrates_the_missing_inflow_and_survives_a_restart():
    res = Reservoir(mean_speed=2.0, stiffness=0.5)
    assert res.pressure == 0.0
    res.accepted(0.1, 0.5)  # 0.1·(2 − 0.5)
    res.accepted(0.2, 2.5)  # 0.2·(2 − 2.5)
    assert res.lag == pytest.approx(0.05)
    assert res.pressure == pytest.approx(0.025)
    again = Reservoir(mean_speed=2.0, stiffness=0.5)
    again.restore(res.state())
    assert again.pressure == res.pressure
    with pytest.raises(ValueError, match="inflow speed"):
        res.accepted(0.1, math.nan)


def test_the_equivalent_radius_must_exceed_the_tube():
    with pytest.raises(ValueError, match="must exceed the tube radius"):
        stiffness(5.0, 5.0, 1.0, True)
    with pytest.raises(ValueError, match="positive"):
        Reservoir(1.0, 0.0)


def test_spring_windows_finds_the_wide_tubes_rate_in_a_record_made_with_it():
    """A synthetic record whose cap rotates at exactly 4(V̄ − v)/R_eff gives the ratio 1; one at
    twice that rate gives 2 (the check can fail)."""
    from soft_wetting.analysis.reservoir_spring import spring_windows

    R_s, R_eff, gamma, speed, v = 5.0, 100.0, 1.0, 2.0, 0.5
    t = np.linspace(0.0, 2.0, 201)
    for factor in (1.0, 2.0):
        cap = factor * 4.0 * (speed - v) / R_eff * t
        rows = [{"t_over_tau": ti, "inlet_pressure": 2.0 * gamma * math.sin(ci) / R_s,
                 "z_cl": v * ti, "phi_iso_deg": math.degrees(0.8 * ci)}
                for ti, ci in zip(t, cap, strict=True)]
        (w,) = spring_windows(rows, R_s, R_eff, speed, gamma, True, [(0.5, 1.5)])
        assert w["v_cl_mean"] == pytest.approx(v)
        assert w["ratio"] == pytest.approx(factor, rel=1e-9)
        assert w["phi_iso_deg_mean"] == pytest.approx(0.8 * w["phi_cap_deg_mean"], rel=1e-9)
    with pytest.raises(ValueError, match="outside the record"):
        spring_windows(rows, R_s, R_eff, speed, gamma, True, [(1.0, 3.0)])
