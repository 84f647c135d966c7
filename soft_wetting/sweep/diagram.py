"""`sweep plot`: a phase diagram of the regimes of a sweep, drawn as the paper's Fig. 5.

Horizontal axis V̄ (`forcing.speed_ratio`), vertical axis the sweep's other parameter (the first
key of a linked group: γ for fluid.surface_tension = solid.surface_tension). Blue: steady; red:
stick-slip; yellow: fast steady, i.e. steady at a V̄ above a stick-slip point of the same row (the
return to continuous motion above the window). Points that did not settle, failed or have not
run are drawn as such (open or crossed black markers), never in a regime's colour. The line is
the analytical onset: the speed of the maximum of the ridge-tip rotation −H′(0) of each row's
α_s, ε/ℓ and γ/γ_s (`analytic.ridge.maximum_rotation`; ≈ 0.86 for the paper's values).
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

from soft_wetting.sweep.spec import Sweep, linked_keys

SPEED_KEY = "forcing.speed_ratio"
# label → (face colour, edge colour, marker, legend text)
STYLE = {
    "steady": ("tab:blue", "tab:blue", "o", "steady"),
    "stick_slip": ("tab:red", "tab:red", "o", "stick-slip"),
    "fast_steady": ("gold", "gold", "o", "fast steady"),
    "unsettled": ("none", "black", "o", "unsettled"),
    "failed": ("black", "black", "x", "failed"),
    "not_done": ("none", "grey", "s", "not done"),
}


def vertical_key(sweep: Sweep, key: str | None = None) -> str:
    """The swept key other than the speed: `key` if given (a swept key, or a number of the scene
    that the sweep keeps fixed: a one-row sweep drawn as the row it extends), else the first of
    the one group that does not hold the speed, or, in a sweep that is one zip table holding the
    speed (the reservoir diagrams, whose tube lengths follow both axes), that table's first key
    other than the speed."""
    groups = [linked_keys(k) for k in sweep.parameters]
    if SPEED_KEY not in [k for group in groups for k in group]:
        raise ValueError(f"sweep '{sweep.name}' does not sweep {SPEED_KEY}")
    if key is not None:
        allowed = [k for group in groups for k in group if k != SPEED_KEY]
        if key not in allowed and (not sweep.points
                                   or _scene_value(sweep.points[0].scene, key) is None):
            raise ValueError(f"--vertical {key}: neither a swept key of sweep '{sweep.name}' "
                             f"(allowed: {', '.join(allowed)}) nor a number of its scene")
        return key
    keys = [group[0] for group in groups if SPEED_KEY not in group]
    if not keys and len(groups) == 1:
        keys = [k for k in groups[0] if k != SPEED_KEY][:1]
    if len(keys) != 1:
        raise ValueError(f"sweep '{sweep.name}': a phase diagram needs one swept key besides "
                         f"{SPEED_KEY}, got {keys} (name one with --vertical)")
    return keys[0]


def _scene_value(scene: Any, key: str) -> float | None:
    """The number a dotted scene key holds (`solid.viscosity`), None when it names none."""
    value = scene
    for part in key.split("."):
        value = getattr(value, part, None)
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) \
        else None


def _value(point: Any, key: str) -> float:
    """A point's value of `key`: its parameter, or its scene's when the sweep keeps it fixed."""
    if key in point.parameters:
        return _number(point.parameters[key])
    value = _scene_value(point.scene, key)
    return math.nan if value is None else value


def _number(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def classify_points(rows: list[dict[str, Any]], y_key: str,
                    x_key: str = SPEED_KEY) -> list[str]:
    """The label of every collected row (keys of `STYLE`).

    A done run is labelled by its regime; a steady one is fast steady when its row (same vertical
    value) has a stick-slip point at a lower speed. Not done: failed, or not_done (pending,
    interrupted, running, stopped). A done run without a regime (e.g. unclassified) is unsettled.
    """
    stick = {}
    for r in rows:
        if r.get("state") == "done" and r.get("regime") == "stick_slip":
            y = _number(r.get(y_key))
            stick[y] = min(stick.get(y, math.inf), _number(r.get(x_key)))
    labels = []
    for r in rows:
        state, regime = r.get("state"), r.get("regime")
        if state == "failed":
            labels.append("failed")
        elif state != "done":
            labels.append("not_done")
        elif regime == "stick_slip":
            labels.append("stick_slip")
        elif regime == "steady":
            fast = _number(r.get(x_key)) > stick.get(_number(r.get(y_key)), math.inf)
            labels.append("fast_steady" if fast else "steady")
        else:
            labels.append("unsettled")
    return labels


def onset_speeds(sweep: Sweep, y_key: str) -> dict[float, float]:
    """Each row's analytical onset V̄: the maximum of −H′(0) at its α_s, ε/ℓ, γ/γ_s
    (`plan.onset_speed`, which the plan's expected regime uses too; a row without one has no
    line)."""
    from soft_wetting.sweep.plan import onset_speed

    out: dict[float, float] = {}
    for point in sweep.points:
        y = _value(point, y_key)
        if y in out:
            continue
        speed = onset_speed(point.scene)
        if speed is not None:
            out[y] = speed
    return out


def draw(rows: list[dict[str, Any]], y_key: str, out: str | Path,
         onset: dict[float, float] | None = None, title: str = "") -> Path:
    """The diagram of collected rows to `out`; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    labels = classify_points(rows, y_key)
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    for label, (face, edge, marker, text) in STYLE.items():
        pts = [(_number(r.get(SPEED_KEY)), _number(r.get(y_key)))
               for r, lab in zip(rows, labels, strict=True) if lab == label]
        if not pts:
            continue
        xs, ys = zip(*pts, strict=True)
        kw = {"c": face} if marker == "x" else {"facecolors": face, "edgecolors": edge}
        ax.scatter(xs, ys, s=70, marker=marker, label=text, zorder=3, **kw)
    if len(onset or {}) == 1:  # one row: a line through it (a polyline of one point is none)
        ax.axvline(next(iter(onset.values())), color="k", ls="--", lw=1.2,
                   label="onset (max of −H′(0))")
    elif onset:
        ys = sorted(onset)
        ax.plot([onset[y] for y in ys], ys, "k--", lw=1.2, label="onset (max of −H′(0))")
    ax.set_xscale("log")
    ax.set_yscale("log")
    # the swept values themselves as ticks, in plain numbers: the default log labels of a
    # decade or less overlap (3×10⁻¹4×10⁻¹…)
    for axis, key in ((ax.xaxis, SPEED_KEY), (ax.yaxis, y_key)):
        values = sorted({v for v in (_number(r.get(key)) for r in rows)
                         if math.isfinite(v) and v > 0})
        if values:
            axis.set_ticks(values, labels=[f"{v:g}" for v in values])
            axis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("V̄ = v̄ / v_ℓ")
    ax.set_ylabel(y_key)
    if title:
        ax.set_title(textwrap.fill(title, 64), fontsize=9)  # a sweep's description can be long
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return out


def plot_sweep(sweep: Sweep, rows: list[dict[str, Any]], out: str | Path,
               vertical: str | None = None) -> Path:
    """`sweep plot`: the collected rows of `sweep` with the analytical onset line; `vertical`
    names the vertical axis's key (`vertical_key`)."""
    y_key = vertical_key(sweep, vertical)
    points = {p.index: p for p in sweep.points}
    rows = [r if y_key in r or _number(r.get("index")) not in points
            else {**r, y_key: _value(points[int(_number(r["index"]))], y_key)} for r in rows]
    return draw(rows, y_key, out, onset_speeds(sweep, y_key), sweep.description or sweep.name)
