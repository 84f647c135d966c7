"""`soft-wetting study SCENE --vary mesh|dt|coupling|eps`: what each digit of accuracy costs.

A study runs a ladder of one scene, each level a normal run (`soft_wetting.run.run_scene`) in its
own directory ``<out>/<vary>_<k>``, level 0 the scene as given and each further level one step
finer in the varied control only. A level whose summary.json says it finished is not run again;
one that stopped with a checkpoint continues from it, so a study is restartable. Then it writes
``study.csv``: per level the setting, the dofs, steps and wall time, each rotation measure and the
ridge height over the last `window` τ, and each measure's error against the finest level and,
for a coupled run at a speed, against the plane-strain model (MODEL §5.4), and, where the three
finest levels converge, the Richardson limit with its observed order and each level's error
against it (`soft_wetting.analysis.convergence`); and ``study.png``, the error against the wall
time (log-log), the price of each digit. `ladder_table` makes the same table from any run
directories (a ladder run by hand or by a sweep, and other runs measured against its limit).

The ladders (factor per level):
- mesh: the contact-line, meniscus (and its far size) and wall cells × 1/√2;
- dt: the initial and largest step and the contact-line step factor × 1/2;
- coupling: the coupling's relative and absolute tolerances × 1/10;
- eps: ε × 1/2 with the fine cells (keeping the cells across ε) and an explicit mobility (keeping
  l_D = √(Mη) tied to ε) scaled alike.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from soft_wetting.analysis.convergence import extrapolate
from soft_wetting.config.loader import with_overrides
from soft_wetting.config.schema import Scene
from soft_wetting.errors import SceneError

VARY = ("mesh", "dt", "coupling", "eps")
MEASURES = ("phi_iso_deg", "phi_force_deg", "phi_ridge_tip_deg", "ridge_height_over_ell")
# summary.json statuses of the shared time loop (soft_wetting.io.timeloop)
FINISHED = ("end_time", "steady", "settled")
RESUMABLE = ("wall_time_limit", "stop_file", "stopped", "terminated")
MESH_FACTOR = 1.0 / math.sqrt(2.0)  # cells per level: half the area, about twice the dofs
DT_FACTOR = 0.5
TOLERANCE_FACTOR = 0.1
EPS_FACTOR = 0.5


@dataclass(frozen=True, slots=True)
class Level:
    """One rung: its index, the varied setting's value and the section overrides that make it."""

    index: int
    setting: str
    value: float
    overrides: dict = field(default_factory=dict)

    @property
    def run_id(self) -> str:
        return f"{self.setting}_{self.index}"


def check_request(vary: str, levels: int) -> None:
    """SceneError (exit status 2) naming the option, the value and what is allowed."""
    if vary not in VARY:
        raise SceneError(f"study --vary = {vary!r} is not allowed: choose one of "
                         f"{', '.join(VARY)}")
    if not isinstance(levels, int) or not 2 <= levels <= 8:
        raise SceneError(f"study --levels = {levels!r} is out of range: allowed [2, 8] (two "
                         "levels make the coarsest error; every level costs about twice the last)")


def _level_overrides(scene: Scene, vary: str, k: int) -> tuple[float, dict]:
    m, t, c, f = scene.mesh, scene.time, scene.coupling, scene.fluid
    if vary == "mesh":
        r = MESH_FACTOR**k
        mesh = {"contact_line_size_over_ell": m.contact_line_size_over_ell * r,
                "interface_size_over_ell": m.interface_size_over_ell * r,
                "wall_size_over_ell": m.wall_size_over_ell * r}
        if m.interface_far_size_over_ell is not None:
            mesh["interface_far_size_over_ell"] = m.interface_far_size_over_ell * r
        return mesh["contact_line_size_over_ell"], {"mesh": mesh}
    if vary == "dt":
        r = DT_FACTOR**k
        time = {"dt_over_tau": t.dt_over_tau * r, "dt_max_over_tau": t.dt_max_over_tau * r,
                "contact_line_step": t.contact_line_step * r,
                "dt_min_over_tau": min(t.dt_min_over_tau, t.dt_over_tau * r)}
        key = "dt_max_over_tau" if t.adaptive else "dt_over_tau"
        return time[key], {"time": time}
    if vary == "coupling":
        r = TOLERANCE_FACTOR**k
        return c.rel_tolerance * r, {"coupling": {"rel_tolerance": c.rel_tolerance * r,
                                                  "abs_tolerance": c.abs_tolerance * r}}
    r = EPS_FACTOR**k
    fluid = {"interface_width": f.interface_width * r}
    if f.mobility is not None:
        fluid["mobility"] = f.mobility * r * r
    mesh = {"contact_line_size_over_ell": m.contact_line_size_over_ell * r,
            "interface_size_over_ell": m.interface_size_over_ell * r}
    if m.interface_far_size_over_ell is not None:
        mesh["interface_far_size_over_ell"] = m.interface_far_size_over_ell * r
    from soft_wetting.config.scales import derived_groups

    return derived_groups(scene).eps_over_ell * r, {"fluid": fluid, "mesh": mesh}


def ladder(scene: Scene, vary: str, levels: int) -> list[Level]:
    """The study's levels, coarsest (the scene as given) first."""
    check_request(vary, levels)
    out = []
    for k in range(levels):
        value, overrides = _level_overrides(scene, vary, k)
        out.append(Level(k, vary, value, overrides))
    return out


def level_scene(scene: Scene, level: Level, out: Path) -> Scene:
    """The level's scene: the base scene with the level's overrides, in its own run directory."""
    sections = {k: dict(v) for k, v in level.overrides.items()}
    sections.setdefault("output", {}).update(run_id=level.run_id, directory=str(out))
    try:
        return with_overrides(scene, **sections)
    except SceneError as exc:
        raise SceneError(f"study level {level.index} ({level.setting} = {level.value:g}): "
                         f"{exc}") from None


def read_summary(run: Path) -> dict:
    """A run directory's summary.json, or {} where it is missing or unreadable."""
    try:
        data = json.loads((run / "summary.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def run_study(scene: Scene, vary: str, levels: int, out: Path, comm=None) -> list[Level]:
    """Run every level not yet finished (a stopped one continues from its checkpoint)."""
    from soft_wetting.reporting import LOG
    from soft_wetting.run import run_scene

    out = Path(out)
    ladder_ = ladder(scene, vary, levels)
    scenes = [level_scene(scene, lv, out) for lv in ladder_]  # every level valid before any run
    for lv, sc in zip(ladder_, scenes, strict=True):
        status = read_summary(out / lv.run_id).get("status")
        if status in FINISHED:
            LOG.info("study: %s finished (%s), skipped", lv.run_id, status)
            continue
        restart = status in RESUMABLE and (out / lv.run_id / "checkpoint").is_dir()
        LOG.info("study: %s with %s = %g%s", lv.run_id, vary, lv.value,
                 " (continued)" if restart else "")
        run_scene(sc, out=out, restart=restart, comm=comm)
    return ladder_


def relative_error(value: float, ref: float) -> float:
    """(value − ref)/|ref|; NaN where either is not a number or the reference is 0."""
    if not (math.isfinite(value) and math.isfinite(ref)) or ref == 0.0:
        return math.nan
    return (value - ref) / abs(ref)


def model_values(run: Path, speed: float | None = None) -> dict[str, float]:
    """The plane-strain model's φ_w, tip rotation and ridge height for a coupled run at a speed,
    at the run's α_s and ε/ℓ; `speed` (V) replaces the scene's V̄ (e.g. the run's own v_cl)."""
    from soft_wetting.config import load_scene
    from soft_wetting.config.scales import derived_groups
    from soft_wetting.plan import physics_plan

    scene = load_scene(run / "scene.toml")
    g = derived_groups(scene)
    if physics_plan(scene).kind != "coupled" or not g.speed_ratio > 0.0:
        return {}
    import numpy as np

    from soft_wetting.analytic import ridge

    V, a, e = (g.speed_ratio if speed is None else speed), g.alpha_s, g.eps_over_ell
    phi_w = math.degrees(float(ridge.interface_rotation(V, a, e)))
    xi = np.linspace(-1.0, 1.0, 2001)
    return {"phi_iso_deg": phi_w, "phi_force_deg": phi_w,
            "phi_ridge_tip_deg": math.degrees(float(ridge.rotation(V, a, e))),
            "ridge_height_over_ell": float(np.max(ridge.profile(xi, V, a, e, 1.0)))}


def level_row(run: Path, window: float, with_model: bool = True) -> dict:
    """One level's row: its size and cost, and each measure's mean over the last `window` τ
    (rows from the first phase-field overshoot on are dropped: the meniscus left its band)."""
    from soft_wetting.analysis.steady_window import finite_stats, first_overshoot, late_window
    from soft_wetting.io.rundir import read_metrics

    summary = read_summary(run)
    row: dict = {"run": run.name, "status": summary.get("status", "not run")}
    fluid, solid = summary.get("fluid_dofs"), summary.get("solid_dofs")
    row["fluid_dofs"] = fluid if fluid is not None else math.nan
    row["solid_dofs"] = solid if solid is not None else math.nan
    row["dofs"] = sum(x for x in (fluid, solid) if x is not None) if summary else math.nan
    rows = read_metrics(run / "metrics.csv") if (run / "metrics.csv").is_file() else []
    rows = [r for r in rows if r.get("step", 1.0) > 0]
    if rows and {"c_min", "c_max", "max_phase_change"} <= set(rows[0]):
        bad = first_overshoot(rows)
        rows = rows if bad is None else rows[:bad]
    row["steps"] = summary.get("steps", len(rows))
    wall = summary.get("loop_wall_time_s")
    row["wall_time_s"] = wall if wall is not None else (rows[-1].get("wall_time_s", math.nan)
                                                        if rows else math.nan)
    row["t_end_over_tau"] = rows[-1]["t_over_tau"] if rows else math.nan
    late = late_window(rows, window) if rows else []
    for key in MEASURES:
        row[key] = finite_stats([r.get(key, math.nan) for r in late])[0]
    row["v_cl"] = finite_stats([r.get("v_cl", math.nan) for r in late])[0]
    model = model_values(run) if with_model and (run / "scene.toml").is_file() else {}
    for key in MEASURES:
        row[f"{key}_model"] = model.get(key, math.nan)
    return row


def study_table(out: Path, levels: list[Level], window: float,
                with_model: bool = True) -> list[dict]:
    """The rows of study.csv: each level's row with its errors against the finest level (the
    last that has a value of the measure), the ladder's Richardson limit and the model."""
    runs = [(lv.setting, lv.value, Path(out) / lv.run_id) for lv in levels]
    return ladder_table(runs, window, with_model)


def ladder_table(ladder_runs: list[tuple[str, float, Path]], window: float,
                 with_model: bool = True, others: list[tuple[str, Path]] = ()) -> list[dict]:
    """The study table of run directories: `ladder_runs` (setting, value, run), coarse to fine,
    are the ladder (the finest is the reference, the three finest give the limit); `others`
    (label, run) are runs with other settings (a preset, a variant), measured against the same
    finest level and limit without entering them. Rows: the ladder's, then the others' (level
    −1, value NaN)."""
    rows = []
    for index, (setting, value, run) in enumerate(ladder_runs):
        row = {"setting": setting, "value": float(value), "level": index}
        row.update(level_row(Path(run), window, with_model))
        rows.append(row)
    ladder_rows = list(rows)
    for label, run in others:
        row = {"setting": label, "value": math.nan, "level": -1}
        row.update(level_row(Path(run), window, with_model))
        rows.append(row)
    extrapolations = ladder_limits(ladder_rows)
    for key in MEASURES:
        finite = [r[key] for r in ladder_rows if math.isfinite(r[key])]
        ref = finite[-1] if finite else math.nan
        limit = extrapolations[key]
        for r in rows:
            r[f"err_{key}_vs_finest"] = relative_error(r[key], ref)
            r[f"err_{key}_vs_model"] = relative_error(r[key], r[f"{key}_model"])
            r[f"{key}_limit"] = limit.limit
            r[f"{key}_order"] = limit.order
            r[f"err_{key}_vs_limit"] = relative_error(r[key], limit.limit)
    return rows


def ladder_limits(rows: list[dict]) -> dict:
    """Per measure, the Richardson extrapolation of the ladder's rows (level ≥ 0)."""
    ladder_rows = [r for r in rows if r["level"] >= 0]
    return {key: extrapolate([r["value"] for r in ladder_rows], [r[key] for r in ladder_rows])
            for key in MEASURES}


def limits(rows: list[dict]) -> list[str]:
    """One line per measure: the ladder's Richardson limit and order, or that it has none."""
    lines = []
    for key, e in ladder_limits(rows).items():
        lines.append(f"{LABELS[key]}: limit {e.limit:.4g} ± {e.error_bar:.2g} (order {e.order:.2f})"
                     if e.converging else f"{LABELS[key]}: no limit ({e.reason})")
    return lines


def write_csv(rows: list[dict], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path


LABELS = {"phi_iso_deg": "φ_iso", "phi_force_deg": "φ_F", "phi_ridge_tip_deg": "tip",
          "ridge_height_over_ell": "ridge height"}


def draw(rows: list[dict], path: Path, title: str) -> Path | None:
    """|error| against the wall time, log-log: against the finest level (solid), the ladder's
    Richardson limit (dotted), the model (dashed). None when there is nothing to draw."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    drawn = False
    for i, key in enumerate(MEASURES):
        colour = f"C{i}"
        for ref, style in (("finest", "o-"), ("limit", "^:"), ("model", "s--")):
            pts = [(r["wall_time_s"], abs(r[f"err_{key}_vs_{ref}"])) for r in rows]
            pts = sorted((t, e) for t, e in pts if math.isfinite(t) and t > 0
                         and math.isfinite(e) and e > 0)  # by cost: a ladder and its presets
            if pts:
                ax.loglog(*zip(*pts, strict=True), style, color=colour, ms=4,
                          label=f"{LABELS[key]} vs {ref}")
                drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlabel("wall time of the run [s]")
    ax.set_ylabel("|relative error|")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def default_out(scene: Scene, vary: str) -> Path:
    return Path(scene.output.directory) / f"study_{scene.name}_{vary}"


def describe(rows: list[dict]) -> list[str]:
    """The table as text lines (what the CLI prints)."""
    head = ["level", "value", "dofs", "steps", "wall_time_s", *MEASURES,
            *(f"err_{k}_vs_finest" for k in MEASURES)]
    lines = [" | ".join(head)]
    for r in rows:
        lines.append(" | ".join(f"{r[c]:.4g}" if isinstance(r[c], float) else str(r[c])
                                for c in head))
    return lines

