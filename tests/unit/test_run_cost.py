"""`analysis.run_cost`: wall seconds and steps per simulated τ over windows of a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_wetting.analysis.run_cost import cost_per_tau, steps_per_tau


def test_a_run_that_slows_down_costs_more_per_tau_late():
    # 0.05τ steps of 1 s for 5τ, then 0.01τ steps of 1 s (the lab frame's smaller steps)
    t = np.concatenate([np.arange(0, 5.0001, 0.05), 5.0 + np.arange(1, 501) * 0.01])
    wall = np.arange(t.size, dtype=float)
    assert cost_per_tau(t, wall, 0.0, 5.0) == pytest.approx(20.0)
    assert cost_per_tau(t, wall, 5.0, 10.0) == pytest.approx(100.0)
    assert steps_per_tau(t, 0.0, 5.0) == pytest.approx(20.0)
    assert steps_per_tau(t, 5.0, 10.0) == pytest.approx(100.0)


def test_a_window_with_fewer_than_two_states_has_no_cost():
    t, wall = np.array([0.0, 1.0, 2.0]), np.array([0.0, 3.0, 6.0])
    assert math.isnan(cost_per_tau(t, wall, 1.2, 1.8))
    assert math.isnan(steps_per_tau(t, 2.5, 3.0))
    assert cost_per_tau(t, wall, 0.0, 2.0) == pytest.approx(3.0)
