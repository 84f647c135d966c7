"""The regime of a run from its metrics rows: steady, stick-slip (a limit cycle) or unsettled.

The rule, whose numbers `docs/regimes.md` argues (they are the fields of `Rule`):

1. Every signal is put on a uniform time grid (adaptive runs have uneven steps) and averaged
   over a trailing window of one cell-crossing period T_cell = h_cl/V̄. The contact line
   crossing cells makes a wiggle of that period; a running mean over one period removes it,
   while a stick-slip cycle, many times longer, passes almost unchanged.
2. Steady: from some time t_s on, every smoothed signal stays within ±`band` (relative) of its
   mean over the last `tail` of the record, for at least `steady_span` τ and 3 T_cell, and its
   least-squares slope over the last such span is at most `drift` (relative) per τ: a signal
   that still creeps towards its limit y∞ as e^(−t/T) has slope (y∞ − y)/T, so with relaxation
   times T of a few τ the remaining offset is a few `drift`. t_s ends the transient. And the
   contact line moves at the imposed V̄ within the band: a steady meniscus fed at V̄ keeps its
   volume, so any other mean speed is still filling a spring (a reservoir inlet relaxes over
   R_eff/(4 dv_cl/dφ), tens of τ at low speed, slowly enough to pass the drift test).
3. Stick-slip: the smoothed signal with the largest relative swing crosses its mean (with a
   hysteresis of `hysteresis`·band) once per cycle; the last `cycles` complete cycles agree with
   the last one within `repeat` in period and in the extrema of every signal, their swing
   exceeds the band and their period 2 T_cell. The first repeatable cycle ends the transient.
   A period-doubled cycle (two slips per period, a larger and a smaller one, as Fig. 4's
   channel shows at V̄ = 3) crosses twice per period: when crossing-to-crossing cycles do not
   repeat, every second crossing is tried (`crossings_per_period` = 2 then).
4. Anything else (still decaying, drifting, irregular, too short to tell) is unsettled.
5. A reservoir's stiff start (`forcing.reservoir_start_radius_over_ell`; rows with
   `reservoir_starting` = 1) is a transient by construction: the record is judged from the row
   where it ended, and a run still in it is unsettled. Without this a slow point fills to within
   the band's 5 % of V̄ under the stiff spring and stops there, 2.5 % short (V̄ = 0.1 on the
   paper channel, docs/paper.md).

Relative means against a scale: |mean|, at least V̄ for v_cl (its mean in any settled state) and
`angle_floor_deg` for angles (a rotation near zero would make any wiggle a large ratio).
Pure numpy: the time loop's `time.stop_rule = "settled"` uses it on the rows it has written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

SIGNALS = ("v_cl", "phi_iso_deg", "phi_force_deg", "phi_ridge_tip_deg")
MAX_GRID = 200_001


@dataclass(frozen=True)
class Rule:
    band: float = 0.05
    repeat: float = 0.05
    cycles: int = 3
    steady_span: float = 1.0
    drift: float = 0.01  # per τ: the steady span's fitted slope, relative, at most this
    tail: float = 0.25
    hysteresis: float = 0.5
    angle_floor_deg: float = 0.5
    slip_threshold: float | None = None  # v_cl above this (units of V̄) is slipping; None: mean


def cell_period(h_cl: float, v_bar: float) -> float:
    """T_cell = h_cl/V̄ in τ (0 when V̄ ≤ 0 or h_cl is unknown: no smoothing)."""
    ok = v_bar > 0 and math.isfinite(v_bar) and h_cl > 0 and math.isfinite(h_cl)
    return h_cl / v_bar if ok else 0.0


def _scale(key: str, mean: float, v_bar: float, rule: Rule) -> float:
    floor = 0.0
    if key == "v_cl" and v_bar > 0:
        floor = v_bar
    elif key.endswith("_deg"):
        floor = rule.angle_floor_deg
    return max(abs(mean), floor)


def _series(rows: list[dict[str, float]], key: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([r.get("t_over_tau", math.nan) for r in rows], dtype=float)
    x = np.array([r.get(key, math.nan) for r in rows], dtype=float)
    ok = np.isfinite(t) & np.isfinite(x)
    return t[ok], x[ok]


def _running_mean(y: np.ndarray, width: int) -> np.ndarray:
    """Trailing mean over `width` grid points (NaN before the first full window)."""
    if width <= 1:
        return y.copy()
    c = np.concatenate(([0.0], np.cumsum(y)))
    out = np.full_like(y, np.nan)
    out[width - 1:] = (c[width:] - c[:-width]) / width
    return out


def _up_crossings(g: np.ndarray, y: np.ndarray, level: float, delta: float) -> np.ndarray:
    """Times where y rises through `level`, counted only when it went from below level − delta
    to above level + delta (noise smaller than delta makes no crossing)."""
    state = np.where(y > level + delta, 1, np.where(y < level - delta, -1, 0))
    idx = np.flatnonzero(state)
    out = []
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        if state[a] == -1 and state[b] == 1:
            seg = y[a:b + 1]
            j = a + int(np.flatnonzero((seg[:-1] <= level) & (seg[1:] > level))[-1])
            out.append(g[j] + (level - y[j]) / (y[j + 1] - y[j]) * (g[j + 1] - g[j]))
    return np.array(out)


def classify(rows: list[dict[str, float]], h_cl: float, v_bar: float,
             keys: tuple[str, ...] | None = None, rule: Rule = Rule()) -> dict[str, Any]:
    """The regime of a record (metrics rows with t_over_tau) and its statistics, plain floats.

    `keys`: the signals judged (default: those of `SIGNALS` present). The statistics (min, mean,
    max of each signal, v_cl's extremes and slip fraction) are over the settled window: after the
    transient when steady, over the repeatable cycles in stick-slip, over the last half of the
    record when unsettled.
    """
    keys = SIGNALS if keys is None else keys
    starting = [r.get("reservoir_starting", 0.0) == 1.0 for r in rows]
    if any(starting):
        after = [r for r, s in zip(rows, starting, strict=True) if not s]
        if not after or starting[-1]:
            t = [r.get("t_over_tau", math.nan) for r in rows]
            return {"regime": "unsettled", "signals": "", "cell_period_over_tau":
                    cell_period(h_cl, v_bar), "t_end_over_tau": float(np.nanmax(t)),
                    "transient_end_over_tau": math.nan,
                    "reason": "the reservoir's stiff start has not ended (the inflow has not "
                              "reached 0.99 V̄, or the contact line 0.95 V̄, yet)"}
        rows = after
    raw = {k: _series(rows, k) for k in keys}
    raw = {k: s for k, s in raw.items() if s[0].size >= 2}
    period_cell = cell_period(h_cl, v_bar)
    out: dict[str, Any] = {"regime": "unsettled", "reason": "", "signals": ",".join(raw),
                           "cell_period_over_tau": period_cell}
    t_all = np.array([r.get("t_over_tau", math.nan) for r in rows], dtype=float)
    out["t_end_over_tau"] = float(np.nanmax(t_all)) if np.isfinite(t_all).any() else math.nan
    if not raw:
        out["reason"] = "no signal with two finite values"
        return out
    t0 = max(s[0][0] for s in raw.values())
    t1 = min(s[0][-1] for s in raw.values())
    steps = np.concatenate([np.diff(s[0]) for s in raw.values()])
    steps = steps[steps > 0]
    if t1 <= t0 or steps.size == 0:
        out["reason"] = "the record spans no time"
        return out
    dt = float(np.percentile(steps, 10))
    if period_cell > 0:
        dt = min(dt, period_cell / 10)
    n = int(min(MAX_GRID, math.ceil((t1 - t0) / dt) + 1))
    g = np.linspace(t0, t1, n)
    dt = g[1] - g[0]
    width = max(1, int(round(period_cell / dt)))
    grid = {k: np.interp(g, *s) for k, s in raw.items()}
    smooth = {k: _running_mean(y, width) for k, y in grid.items()}
    valid = slice(width - 1, None)
    g, smooth = g[valid], {k: y[valid] for k, y in smooth.items()}
    grid = {k: y[valid] for k, y in grid.items()}
    span_min = max(rule.steady_span, 3 * period_cell)
    if g.size < 2:
        out["reason"] = (f"record {t1 - t0:.3g} τ, shorter than the cell period "
                         f"{period_cell:.3g} τ")
        return out

    tail = g >= g[-1] - rule.tail * (g[-1] - g[0])
    scale = {k: _scale(k, float(np.mean(y[tail])), v_bar, rule) for k, y in smooth.items()}
    # 2. steady: the last exit from the band around the tail's mean ends the transient
    t_settle = g[0]
    for k, y in smooth.items():
        outside = np.flatnonzero(np.abs(y - np.mean(y[tail])) > rule.band * scale[k])
        if outside.size:
            t_settle = max(t_settle, g[min(outside[-1] + 1, g.size - 1)])
    span = g >= g[-1] - span_min  # the current creep: the slope over the last span
    creep = {k: abs(float(np.polyfit(g[span], y[span], 1)[0])) / scale[k]
             if span.sum() > 2 and scale[k] > 0 else 0.0 for k, y in smooth.items()}
    creeping = max(creep, key=creep.get) if creep else None
    if g[-1] - t_settle >= span_min and creeping is not None \
            and creep[creeping] > rule.drift:
        out["reason"] = (f"within ±{rule.band:g} of the mean for {g[-1] - t_settle:.3g} τ but "
                         f"{creeping} still drifts by {creep[creeping]:.2g} per τ "
                         f"(> {rule.drift:g})")
        _window_stats(out, raw, grid, g, g[0] + 0.5 * (g[-1] - g[0]), g[-1], v_bar, rule)
        out["transient_end_over_tau"] = math.nan
        return out
    mean_v = float(np.mean(smooth["v_cl"][g >= t_settle])) if "v_cl" in smooth else v_bar
    lagging = v_bar > 0 and abs(mean_v - v_bar) > rule.band * v_bar
    if g[-1] - t_settle >= span_min and lagging:
        out["reason"] = (f"within ±{rule.band:g} of the mean for {g[-1] - t_settle:.3g} τ but "
                         f"the contact line moves at {mean_v:.3g}, not the imposed V̄ = "
                         f"{v_bar:g} (±{rule.band:g})")
        _window_stats(out, raw, grid, g, g[0] + 0.5 * (g[-1] - g[0]), g[-1], v_bar, rule)
        out["transient_end_over_tau"] = math.nan
        return out
    if g[-1] - t_settle >= span_min:
        out.update(regime="steady", reason=f"within ±{rule.band:g} of the mean for "
                   f"{g[-1] - t_settle:.3g} τ (≥ {span_min:.3g} τ)")
        _window_stats(out, raw, grid, g, t_settle, g[-1], v_bar, rule)
        out.update(transient_end_over_tau=float(t_settle), cycles=0, period_over_tau=math.nan,
                   slip_fraction=math.nan,  # steady motion has no slip phase
                   period_travel_over_ell=math.nan, repeatability=math.nan)
        return out

    # 3. cycles of the signal that swings most, relative to its scale
    half = g >= g[0] + 0.5 * (g[-1] - g[0])
    swing = {k: (np.max(y[half]) - np.min(y[half])) / 2 / scale[k] if scale[k] > 0 else 0.0
             for k, y in smooth.items()}
    primary = max(swing, key=swing.get)
    y = smooth[primary]
    level = float(np.mean(y[half]))
    ups = _up_crossings(g, y, level, rule.hysteresis * rule.band * scale[primary])
    settled, repeatability = _repeatable(_cycles(g, smooth, ups), scale, rule)
    crossings = 1
    if settled < rule.cycles:
        # a period-doubled cycle: two slips per period that differ from each other, so no
        # crossing-to-crossing cycle repeats the one before, but every second one does
        doubled = ups[::-1][::2][::-1]
        settled2, repeatability2 = _repeatable(_cycles(g, smooth, doubled), scale, rule)
        if settled2 >= rule.cycles:
            ups, settled, repeatability, crossings = doubled, settled2, repeatability2, 2
    out.update(primary=primary, cycles=0, period_over_tau=math.nan,
               period_travel_over_ell=math.nan, repeatability=math.nan,
               crossings_per_period=crossings)
    if settled >= 1:
        start, end = ups[-settled - 1], ups[-1]
        inside = (g >= start) & (g <= end)
        rel = {k: (np.max(v[inside]) - np.min(v[inside])) / 2 / scale[k] if scale[k] > 0
               else 0.0 for k, v in smooth.items()}
        period = float((end - start) / settled)
        out.update(cycles=settled, period_over_tau=period,
                   period_travel_over_ell=_travel(rows, ups[-settled - 1:], period, v_bar),
                   repeatability=repeatability,
                   relative_amplitude=float(rel[primary]))
        if settled >= rule.cycles and rel[primary] > rule.band and period > 2 * period_cell:
            doubled_note = (f" (period doubled: {crossings} slips per cycle, which differ)"
                            if crossings > 1 else "")
            out.update(regime="stick_slip", reason=f"{settled} cycles repeat within "
                       f"±{rule.repeat:g}, swing ±{rel[primary]:.3g} of the mean"
                       + doubled_note)
            _window_stats(out, raw, grid, g, start, end, v_bar, rule)
            out["transient_end_over_tau"] = float(start)
            return out
    out["reason"] = (f"neither steady for {span_min:.3g} τ nor {rule.cycles} repeatable cycles "
                     f"(record {g[-1] - g[0]:.3g} τ, {max(settled, 0)} repeatable cycles)")
    _window_stats(out, raw, grid, g, g[0] + 0.5 * (g[-1] - g[0]), g[-1], v_bar, rule)
    out["transient_end_over_tau"] = math.nan
    return out


def _cycles(g, smooth, ups) -> list[tuple[float, dict[str, tuple[float, float]]]]:
    """Period and each smoothed signal's (max, min) of every complete cycle."""
    out = []
    for a, b in zip(ups[:-1], ups[1:], strict=True):
        inside = (g >= a) & (g <= b)
        out.append((float(b - a), {k: (float(np.max(y[inside])), float(np.min(y[inside])))
                                   for k, y in smooth.items()}))
    return out


def _mismatch(cycle, last, scale, rule: Rule) -> float:
    """The relative difference of a cycle from the last one: in period, and in each signal's
    max and min against the last cycle's swing (at least the band of its scale, so that a flat
    signal does not divide by zero)."""
    worst = abs(cycle[0] - last[0]) / last[0]
    for k, (hi, lo) in cycle[1].items():
        top, bottom = last[1][k]
        ref = max(top - bottom, rule.band * scale[k], 1e-300)
        worst = max(worst, abs(hi - top) / ref, abs(lo - bottom) / ref)
    return worst


def _repeatable(cycles, scale, rule: Rule) -> tuple[int, float]:
    """How many complete cycles, counted back from the last one (included), repeat it within
    `repeat`, and the largest mismatch among them (NaN for fewer than two)."""
    count, worst = 0, 0.0
    for cycle in reversed(cycles):
        m = _mismatch(cycle, cycles[-1], scale, rule)
        if m > rule.repeat:
            break
        count, worst = count + 1, max(worst, m)
    return count, (float(worst) if count >= 2 else math.nan)


def _travel(rows, ups, period: float, v_bar: float) -> float:
    """Contact-line travel per cycle (ℓ) from z_cl (lab frame) at the cycle bounds, else V̄·P."""
    t, z = _series(rows, "z_cl")
    if t.size < 2:
        return period * v_bar
    zs = np.interp(ups, t, z)
    return float((zs[-1] - zs[0]) / (len(ups) - 1))


def _window_stats(out, raw, grid, g, a: float, b: float, v_bar: float, rule: Rule) -> None:
    """Min, mean (time-weighted) and max of every raw signal over [a, b]; v_cl's slip
    fraction: the share of that time with v_cl above its mean (or rule.slip_threshold·V̄)."""
    inside = (g >= a - 1e-12) & (g <= b + 1e-12)
    out.update(window_start_over_tau=float(a), window_end_over_tau=float(b))
    for k, (t, x) in raw.items():
        sel = (t >= a - 1e-12) & (t <= b + 1e-12)
        vals = x[sel] if sel.any() else grid[k][inside]
        mean = float(np.mean(grid[k][inside]))
        out[f"{k}_min"], out[f"{k}_mean"], out[f"{k}_max"] = float(vals.min()), mean, \
            float(vals.max())
        s = _scale(k, mean, v_bar, rule)
        out[f"{k}_rel_amplitude"] = float((vals.max() - vals.min()) / 2 / s) if s > 0 else 0.0
    if "v_cl" in grid:
        v = grid["v_cl"][inside]
        threshold = out["v_cl_mean"] if rule.slip_threshold is None else \
            rule.slip_threshold * v_bar
        out["slip_fraction"] = float(np.mean(v > threshold))


def classify_for_scene(rows: list[dict[str, float]], scene,
                       keys: tuple[str, ...] | None = None) -> dict[str, Any]:
    """`classify` with the scene's h_cl (mesh.contact_line_size_over_ell), V̄ and
    time.settled_cycles: what the stop rule, the summary and `soft-wetting analyse` use."""
    from soft_wetting.config.scales import derived_groups

    return classify(rows, scene.mesh.contact_line_size_over_ell,
                    derived_groups(scene).speed_ratio, keys,
                    Rule(cycles=scene.time.settled_cycles))


def classifier(scene, keys: tuple[str, ...] | None = None):
    """The "settled" stop rule's classifier for `io.timeloop.run_time_loop`: rows → the result
    of `classify_for_scene` (the loop itself knows no physics)."""
    return lambda rows: classify_for_scene(rows, scene, keys)


def analyse_run(run: Path) -> dict[str, Any]:
    """`classify_for_scene` on a run directory's metrics.csv and scene.toml."""
    from soft_wetting.analysis.steady_window import read_metrics
    from soft_wetting.config import load_scene

    run = Path(run)
    return classify_for_scene(read_metrics(run / "metrics.csv"), load_scene(run / "scene.toml"))
