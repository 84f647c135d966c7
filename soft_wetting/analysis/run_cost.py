"""What a run's simulated time cost: wall seconds per τ over windows of its metrics.

The question of issue 13 is whether the cost of a simulated τ depends on the distance travelled
(the lab frame's refined path and its small steps) or not (the translating frame). The answer is
read from `metrics.csv` alone: its `wall_time_s` column is the loop's wall clock after each step.
"""

from __future__ import annotations

import math

import numpy as np


def cost_per_tau(t: np.ndarray, wall: np.ndarray, start: float, end: float) -> float:
    """Wall seconds per simulated τ between the accepted states nearest to `start` and `end`
    (NaN when the window holds fewer than two states). ``t`` increasing, ``wall`` its clock."""
    t, wall = np.asarray(t, dtype=float), np.asarray(wall, dtype=float)
    inside = np.flatnonzero((t >= start - 1e-12) & (t <= end + 1e-12))
    if inside.size < 2:
        return math.nan
    i, j = inside[0], inside[-1]
    return float((wall[j] - wall[i]) / (t[j] - t[i]))


def steps_per_tau(t: np.ndarray, start: float, end: float) -> float:
    """Accepted steps per τ in the window (NaN when it holds fewer than two states)."""
    t = np.asarray(t, dtype=float)
    inside = np.flatnonzero((t >= start - 1e-12) & (t <= end + 1e-12))
    if inside.size < 2:
        return math.nan
    return float((inside.size - 1) / (t[inside[-1]] - t[inside[0]]))


def count_per_tau(t: np.ndarray, counts: np.ndarray, start: float, end: float) -> float:
    """A per-step count (coupling iterations, say) summed over the steps that end inside the
    window after its first state, per τ: the work of a window, which the machine's load does
    not change (NaN when the window holds fewer than two states)."""
    t, counts = np.asarray(t, dtype=float), np.asarray(counts, dtype=float)
    inside = np.flatnonzero((t >= start - 1e-12) & (t <= end + 1e-12))
    if inside.size < 2:
        return math.nan
    i, j = inside[0], inside[-1]
    return float(np.nansum(counts[i + 1:j + 1]) / (t[j] - t[i]))


def cycle_costs(t: np.ndarray, wall: np.ndarray, start: float, period: float,
                end: float | None = None,
                counts: np.ndarray | None = None) -> list[dict[str, float]]:
    """Cost and steps per τ over each whole cycle [start + kP, start + (k+1)P] up to `end`
    (default: the last state).

    A stick-slip run's cost per τ swings within a cycle (short steps in the slips, long ones in
    the sticks), so windows of a fixed length compare phases, not costs; whole cycles compare
    like with like. A cycle that the run did not complete is left out. `counts` (per step, e.g.
    coupling iterations) adds their sum per τ of each cycle, a cost the machine's load does not
    change.
    """
    t = np.asarray(t, dtype=float)
    end = float(t[-1]) if end is None else end
    if not (period > 0.0 and math.isfinite(period)):
        return []
    out, k = [], 0
    while start + (k + 1) * period <= end + 1e-9:
        a, b = start + k * period, start + (k + 1) * period
        out.append({"cycle": k, "start_over_tau": a, "end_over_tau": b,
                    "cost_per_tau_s": cost_per_tau(t, wall, a, b),
                    "steps_per_tau": steps_per_tau(t, a, b)})
        if counts is not None:
            out[-1]["counts_per_tau"] = count_per_tau(t, counts, a, b)
        k += 1
    return out
