"""`analysis.run_cost`: wall seconds and steps per simulated τ over windows of a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_wetting.analysis.run_cost import cost_per_tau, count_per_tau, cycle_costs, steps_per_tau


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


def test_whole_cycles_cost_the_same_where_fixed_windows_do_not():
    # a cycle of 2τ: a 1.5τ stick in 0.05τ steps, a 0.5τ slip in 0.005τ steps, 1 s per step
    stick, slip = np.arange(1, 31) * 0.05, 1.5 + np.arange(1, 101) * 0.005
    cycle = np.concatenate([stick, slip])
    t = np.concatenate([[0.0], *[2.0 * k + cycle for k in range(4)]])
    wall = np.arange(t.size, dtype=float)
    rows = cycle_costs(t, wall, 0.0, 2.0)
    assert [r["cycle"] for r in rows] == [0, 1, 2, 3]
    assert all(r["cost_per_tau_s"] == pytest.approx(65.0) for r in rows)  # 130 steps per 2τ
    assert all(r["steps_per_tau"] == pytest.approx(65.0) for r in rows)
    # a window of one stick and one of one slip differ 10×: phases, not costs
    assert cost_per_tau(t, wall, 0.0, 1.5) == pytest.approx(20.0)
    assert cost_per_tau(t, wall, 1.5, 2.0) == pytest.approx(200.0)
    # an unfinished cycle is left out; no period, no cycles
    assert len(cycle_costs(t, wall, 0.0, 2.0, end=7.9)) == 3
    assert cycle_costs(t, wall, 0.0, math.nan) == []


def test_a_count_per_tau_sums_the_steps_inside_the_window():
    t = np.arange(0.0, 4.0001, 0.5)  # 8 steps of 0.5τ, 2 iterations each, then 3 in the last 2τ
    its = np.array([0, 2, 2, 2, 2, 3, 3, 3, 3], dtype=float)
    assert count_per_tau(t, its, 0.0, 2.0) == pytest.approx(4.0)
    assert count_per_tau(t, its, 2.0, 4.0) == pytest.approx(6.0)
    rows = cycle_costs(t, np.arange(t.size, dtype=float), 0.0, 2.0, counts=its)
    assert [r["counts_per_tau"] for r in rows] == pytest.approx([4.0, 6.0])
    assert math.isnan(count_per_tau(t, its, 0.1, 0.4))
