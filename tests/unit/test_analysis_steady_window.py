"""soft_wetting.analysis.steady_window on synthetic metrics rows of known means and speeds."""

from __future__ import annotations

import math

import pytest

from soft_wetting.analysis.steady_window import (
    drift,
    finite_stats,
    first_overshoot,
    late_window,
    mean_speed,
    read_metrics,
    relative,
)


def rows(n: int = 41, dt: float = 0.05) -> list[dict[str, float]]:
    """A contact line moving at 0.25 from z = 6, φ_iso rising linearly, c within bounds."""
    return [{"t_over_tau": k * dt, "z_cl": 6.0 + 0.25 * k * dt, "phi_iso_deg": 1.0 + 0.5 * k * dt,
             "c_min": -1.0, "c_max": 1.0, "max_phase_change": 0.1} for k in range(n)]


def test_late_window_mean_speed_and_drift_of_linear_signals():
    late = late_window(rows(), 1.0)  # t ∈ [1, 2]: 21 rows
    assert [r["t_over_tau"] for r in late] == pytest.approx([1.0 + 0.05 * k for k in range(21)])
    assert mean_speed(late) == pytest.approx(0.25, rel=1e-12)
    # thirds of 7 rows each: mean over t ∈ [1.7, 2.0] minus mean over [1.0, 1.3] = 0.5 · 0.7
    assert drift([r["phi_iso_deg"] for r in late]) == pytest.approx(0.35, rel=1e-12)


def test_first_overshoot_finds_the_first_bad_row():
    data = rows()
    assert first_overshoot(data) is None
    data[30]["c_min"] = -1.3
    data[35]["max_phase_change"] = 2.5
    assert first_overshoot(data) == 30
    data[12]["c_max"] = 1.25
    assert first_overshoot(data) == 12


def test_finite_stats_skip_nan_and_relative_needs_a_positive_reference():
    assert finite_stats([1.0, math.nan, 3.0, 2.0]) == (2.0, 1.0, 3.0)
    assert all(math.isnan(x) for x in finite_stats([math.nan]))
    assert relative(1.1, 1.0) == pytest.approx(0.1)
    assert math.isnan(relative(0.2, 0.0))


def test_read_metrics_turns_empty_cells_into_nan(tmp_path):
    path = tmp_path / "metrics.csv"
    path.write_text("t_over_tau,z_cl,status\n0.0,6.0,\n0.05,6.01,ok\n")
    data = read_metrics(path)
    assert data[1] == {"t_over_tau": 0.05, "z_cl": 6.01, "status": math.nan}
    assert math.isnan(data[0]["status"])
