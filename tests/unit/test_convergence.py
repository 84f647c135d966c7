"""Richardson extrapolation of a ladder (`soft_wetting.analysis.convergence`)."""

import math

import pytest

from soft_wetting.analysis.convergence import extrapolate


@pytest.mark.parametrize("p", [0.7, 1.0, 2.0, 3.5])
def test_an_exact_power_law_gives_its_order_and_limit_at_uneven_ratios(p):
    h = [0.1, 0.07, 0.05, 0.033]  # ratios 1.43, 1.4, 1.52: the order is solved, not ln r
    q = [2.0 + 3.0 * x**p for x in h]
    e = extrapolate(h, q)
    assert e.converging
    assert e.order == pytest.approx(p, rel=1e-7)
    assert e.limit == pytest.approx(2.0, abs=1e-9)
    assert e.finest == q[-1] and e.error_bar == pytest.approx(3.0 * 0.033**p, rel=1e-6)


def test_the_three_finest_levels_are_used_in_any_order_and_nan_levels_are_skipped():
    h = [0.035, 0.2, 0.07, 0.05, 0.025]
    q = [1.0 - 0.035**2, 7.0, 1.0 - 0.07**2, 1.0 - 0.05**2, math.nan]  # the 0.2 level is off
    e = extrapolate(h, q)
    assert e.order == pytest.approx(2.0, rel=1e-7) and e.limit == pytest.approx(1.0, abs=1e-12)


def test_the_paper_channel_ladder_of_docs_paper_md():
    """The V̄ = 0.1 tip rotations at 0.07/0.05/0.035ℓ (docs/paper.md). With the ratios as they
    are (1.4, 1.43) the order is 1.64 and the limit 4.474°; the constant-ratio shortcut
    p = ln(d₁₂/d₂₃)/ln 1.4 gives 1.51: at this precision the uneven ratio matters."""
    e = extrapolate([0.07, 0.05, 0.035], [4.058, 4.234, 4.340])
    assert e.order == pytest.approx(1.636, abs=1e-3) and e.limit == pytest.approx(4.474, abs=1e-3)


@pytest.mark.parametrize("q, words", [
    ([1.0, 1.2, 1.1], "change sign"),
    ([1.0, 1.1, 1.3], "no order"),              # the differences grow
    ([1.0, 1.1], "2 levels"),
])
def test_a_ladder_that_does_not_converge_gives_no_limit(q, words):
    e = extrapolate([0.1, 0.07, 0.05][:len(q)], q)
    assert not e.converging and words in e.reason
    assert math.isnan(e.limit) and math.isnan(e.error_bar)


def test_a_flat_ladder_is_converged_and_equal_controls_are_refused():
    e = extrapolate([0.1, 0.05, 0.025], [3.0, 3.0, 3.0])
    assert e.converging and e.limit == 3.0 and e.error_bar == 0.0
    assert "same control" in extrapolate([0.1, 0.05, 0.05], [1.0, 2.0, 3.0]).reason
