"""v_cl in metrics.csv: the slope of z_cl(t) fitted over the last few states (MODEL §8)."""

import math

import pytest

from soft_wetting.fluid.observables import CL_SPEED_STATES, contact_line_speed


def test_uniform_motion_is_exact_on_uneven_steps():
    history = [(t, 2.0 + 0.3 * t) for t in (0.0, 0.05, 0.2, 0.21, 0.4)]
    assert contact_line_speed(history) == pytest.approx(0.3, rel=1e-12)


def test_a_hop_on_a_short_step_is_not_a_spike():
    """The demo's last step: Δt = 0.0067τ after 0.045τ steps, while z_cl hopped by ~0.004ℓ
    (a fraction of a wall cell). A one-step difference reports 0.3 + 0.004/0.0067 ≈ 0.9; the
    fit over the last five states spreads the hop over their 0.19τ: below 0.3 + 0.004/0.1."""
    times = [0.0, 0.045, 0.09, 0.135, 0.18, 0.1867]
    history = [(t, 0.3 * t) for t in times]
    history[-1] = (history[-1][0], history[-1][1] + 0.004)
    one_step = (history[-1][1] - history[-2][1]) / (history[-1][0] - history[-2][0])
    assert one_step > 0.85
    smoothed = contact_line_speed(history[-CL_SPEED_STATES:])
    assert 0.3 < smoothed < 0.3 + 0.004 / 0.1


def test_undefined_without_two_distinct_times():
    assert math.isnan(contact_line_speed([]))
    assert math.isnan(contact_line_speed([(1.0, 2.0)]))
    assert math.isnan(contact_line_speed([(1.0, 2.0), (1.0, 2.1)]))
    assert math.isnan(contact_line_speed([(0.0, math.nan), (1.0, 2.0)]))  # no contact point
