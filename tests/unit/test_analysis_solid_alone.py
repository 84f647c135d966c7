"""soft_wetting.analysis.solid_alone: the reported comparison (the solve itself is dolfinx's)."""

from __future__ import annotations

import math

import pytest

from soft_wetting.analysis.solid_alone import SolidAlone


def test_relative_error_against_the_model_and_none_at_rest():
    moving = SolidAlone(speed_ratio=0.3, t=6.0, tip_deg=9.5, model_deg=10.0, ridge_height=0.1,
                        ridge_lag=-0.01)
    assert moving.relative_error == pytest.approx(-0.05, rel=1e-12)
    resting = SolidAlone(speed_ratio=0.0, t=6.0, tip_deg=1e-9, model_deg=0.0, ridge_height=0.1,
                         ridge_lag=0.0)
    assert math.isnan(resting.relative_error)
