"""soft_wetting.analysis.isoline on synthetic isolines of known angle (numpy points, no mesh)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_wetting.analysis.isoline import BANDS_OVER_EPS, isoline_angles

EPS = 0.125
CONTACT = (4.0, 6.0)  # (r, z) of the contact point on the tube wall r = R


def line(angle_deg: float, delta: np.ndarray) -> np.ndarray:
    """Points at distance δ from the wall (inside the tube) on a line through the contact point
    leaning toward +z by ``angle_deg`` from the wall normal."""
    return np.column_stack([CONTACT[0] - delta, CONTACT[1] + delta * math.tan(
        math.radians(angle_deg))])


def test_a_straight_isoline_has_its_angle_in_every_band():
    # A straight line through the contact point: the least-squares fit is exact (round-off).
    delta = np.linspace(0.01, 40 * EPS, 500)
    angles = isoline_angles(line(3.0, delta), CONTACT, EPS)
    assert list(angles) == [f"phi_iso_{lo:g}_{hi:g}eps_deg" for lo, hi in BANDS_OVER_EPS]
    assert list(angles)[2] == "phi_iso_4_8eps_deg"
    assert angles == pytest.approx(dict.fromkeys(angles, 3.0), rel=1e-12)


def test_a_bent_isoline_shows_where_it_bends_and_empty_bands_are_nan():
    # Angle 1° within 3ε of the wall, 5° beyond (continuous at 3ε): the inner bands see 1°, the
    # bands beyond 4ε a mean between (the fit goes through the contact point), and bands with
    # no points are NaN rather than a fit of nothing.
    delta = np.linspace(0.01, 14 * EPS, 400)
    inner, outer = math.tan(math.radians(1.0)), math.tan(math.radians(5.0))
    dz = np.where(delta <= 3 * EPS, inner * delta, inner * 3 * EPS + outer * (delta - 3 * EPS))
    points = np.column_stack([CONTACT[0] - delta, CONTACT[1] + dz])
    angles = isoline_angles(points, CONTACT, EPS)
    assert angles["phi_iso_0.5_1.5eps_deg"] == pytest.approx(1.0, rel=1e-12)
    assert angles["phi_iso_1.5_3eps_deg"] == pytest.approx(1.0, rel=1e-12)
    assert 1.0 < angles["phi_iso_4_8eps_deg"] < angles["phi_iso_8_16eps_deg"] < 5.0
    assert math.isnan(angles["phi_iso_16_32eps_deg"])
