"""`sweep plan`: what every point of a sweep will cost before anything runs, and Slurm limits.

The model (docs/sweeps.md "Cost model", where its error on runs it did not see is tabled):

- dofs and memory: `soft_wetting.plan_cost.estimate` of the point's scene;
- steps to the end time: adaptive runs take ≈ `STEPS_PER_DT_MAX` · end/dt_max steps (steady
  motion in the translating frame runs at dt_max; the transient's smaller first steps add a few
  per cent), fixed steps end/dt;
- the regime it expects, and the steps it will take: with `stop_rule = "settled"` a run ends when
  its regime is settled, and the two regimes cost differently. Below the analytical onset (the
  speed of the maximum of −H′(0), as `sweep plot` draws it) times `SLIP_ONSET_OVER_ANALYTIC`
  (the measured onset lies later) and above `SLIP_RETURN` the point is expected steady: it
  settles after `STEADY_STEPS_FACTOR` of the end-time count. Between them it is expected to
  slip: every slip is resolved by the contact-line step rule in short steps, and
  it takes `SLIP_STEPS_FACTOR` of the count (both medians of measured points, docs/sweeps.md
  "Regime-aware steps", `benchmarks/plan_regime_factors.py`). Other stop rules run to the end;
- the most steps it may take, for the Slurm limit: a point at or above the onset may slip
  whatever the expected return (a row slipped at V̄ = 5), so it gets `SLIP_STEPS_FACTOR_MAX` of
  the count, the largest measured; a point below the onset the count itself;
- wall seconds per step: plan_cost's time per step, which has its own law for the translating
  frame (fitted on long translating runs); in the lab frame `STEP_TIME_FACTOR` · plan_cost's, as
  plan_cost's lab law comes from short runs at Δt = 0.005τ whose coupling needs more iterations
  per step than long runs at larger steps (the factor is the ratio measured on a long run,
  benchmarks/results/long_run.csv, and checked on the lab-frame validation runs);
- core-hours: wall time × ranks;
- ranks per point: 1 unless the point's memory exceeds what one core of a node may use
  (`MEMORY_HEADROOM` · node memory / cores per node); then the smallest power of two whose
  share per rank fits. A phase diagram is many independent points: with at best ideal scaling a
  wider point costs as many core-hours and finishes the sweep no earlier, so it is wider only
  when memory forces it.
- the sweep's wall time on N nodes of C cores: the points' times packed longest first onto the
  N·C/ranks slots (capped by `[slurm] max_concurrent`).
"""

from __future__ import annotations

import dataclasses
import heapq
import math
from dataclasses import dataclass

from soft_wetting import plan_cost
from soft_wetting.sweep.spec import Point, Sweep

# measured on benchmarks/results/long_run.csv, run translating_v1_T30: 618 steps over 30 τ at
# dt_max = 0.05 τ, 789.8 s on 2 ranks for plan_cost's 6.53 s per step at its 41783 fluid dofs
STEPS_PER_DT_MAX = 1.03
STEP_TIME_FACTOR = 0.196
# steps / the end-time count: medians over the settled points of the two reservoir phase
# diagrams (33 steady, 14 stick-slip; `benchmarks/plan_regime_factors.py`), and the largest one
STEADY_STEPS_FACTOR = 0.56
SLIP_STEPS_FACTOR = 1.32
SLIP_STEPS_FACTOR_MAX = 2.5
# the measured window: in every row of both diagrams the last steady speed below it was V̄ = 1,
# the first slipping one 1.5 or 2 (1.2 and 1.8 × the analytical onset), the last slipping one 3,
# and five of six rows were steady again at 5
SLIP_ONSET_OVER_ANALYTIC = 1.5
SLIP_RETURN = 4.0
# the Slurm limit of a task: the most it may take times this plus this, so a point whose seconds
# per step the model underestimates by up to a third still ends inside it
LIMIT_FACTOR = 1.5
LIMIT_MARGIN_S = 600.0
LIMIT_ROUND_S = 600.0  # limits rounded up to 10 minutes: few distinct sbatch calls


@dataclass(frozen=True)
class PointPlan:
    index: int
    ranks: int
    fluid_dofs: float
    solid_dofs: float
    memory_bytes: float
    steps: float
    seconds_per_step: float
    regime: str = "steady"
    steps_max: float = 0.0

    @property
    def wall_s(self) -> float:
        return self.steps * self.seconds_per_step

    @property
    def wall_max_s(self) -> float:
        """The most it may take (`steps_max`), what the Slurm limit is set from."""
        return max(self.steps_max, self.steps) * self.seconds_per_step

    @property
    def core_hours(self) -> float:
        return self.wall_s * self.ranks / 3600.0


_ESTIMATES: dict[str, plan_cost.CostEstimate | None] = {}


def estimate(scene, ranks: int) -> plan_cost.CostEstimate | None:
    """plan_cost.estimate, once per distinct mesh (rows of a phase diagram share one; an
    estimate takes about a second)."""
    key = repr((ranks, scene.fluid.model, scene.solid.model, dataclasses.asdict(scene.mesh),
                dataclasses.asdict(scene.geometry), scene.fluid.surface_tension,
                scene.solid.surface_tension, scene.solid.shear_modulus))
    if key not in _ESTIMATES:
        _ESTIMATES[key] = plan_cost.estimate(scene, ranks)
    return _ESTIMATES[key]


def expected_steps(scene) -> float:
    """Steps to `time.end_time_over_tau` under the scene's step rule (module docstring)."""
    tc = scene.time
    if tc.adaptive:
        return STEPS_PER_DT_MAX * tc.end_time_over_tau / tc.dt_max_over_tau
    return math.ceil(tc.end_time_over_tau / tc.dt_over_tau * (1 - 1e-12))


_ONSETS: dict[tuple[float, float, float], float | None] = {}


def onset_speed(scene) -> float | None:
    """V̄ of the maximum of −H′(0) at the scene's α_s, ε/ℓ and γ/γ_s (None: no solid, or no
    maximum in the model's range); once per distinct triple, as rows share it."""
    from soft_wetting.analytic import ridge
    from soft_wetting.config.scales import derived_groups

    g = derived_groups(scene)
    key = (g.alpha_s, g.eps_over_ell, g.gamma_ratio)
    if key not in _ONSETS:
        try:
            params = ridge.RidgeParameters(alpha_s=g.alpha_s, eps_over_ell=g.eps_over_ell,
                                           gamma_ratio=g.gamma_ratio)
            _ONSETS[key] = ridge.maximum_rotation(params, "tip")[0]
        except (ValueError, ZeroDivisionError):
            _ONSETS[key] = None
    return _ONSETS[key]


def expected_regime(scene) -> tuple[str, float, float]:
    """(regime, steps, most steps) of a point before it runs (module docstring)."""
    count = expected_steps(scene)
    if scene.time.stop_rule != "settled":
        return "to end_time", count, count
    from soft_wetting.config.scales import derived_groups

    onset = onset_speed(scene)
    speed = derived_groups(scene).speed_ratio
    if onset is None or not speed >= onset:
        return "steady", STEADY_STEPS_FACTOR * count, count
    if speed < SLIP_ONSET_OVER_ANALYTIC * onset:
        return "steady", STEADY_STEPS_FACTOR * count, SLIP_STEPS_FACTOR_MAX * count
    if speed <= SLIP_RETURN:
        return "stick_slip", SLIP_STEPS_FACTOR * count, SLIP_STEPS_FACTOR_MAX * count
    return "fast_steady", STEADY_STEPS_FACTOR * count, SLIP_STEPS_FACTOR_MAX * count


def recommended_ranks(scene, memory_per_node: float, cores_per_node: int) -> int:
    """1, or the smallest power of two whose memory share per rank fits one core's share."""
    per_core = plan_cost.MEMORY_HEADROOM * memory_per_node / max(cores_per_node, 1)
    ranks = 1
    while ranks < cores_per_node:
        est = estimate(scene, ranks)
        if est is None or est.memory_bytes / ranks <= per_core:
            break
        ranks *= 2
    return min(ranks, max(cores_per_node, 1))


def plan_point(point: Point, ranks: int) -> PointPlan | None:
    """The cost of one point on `ranks` ranks (None when plan_cost cannot estimate the scene)."""
    est = estimate(point.scene, ranks)
    if est is None:
        return None
    regime, steps, steps_max = expected_regime(point.scene)
    return PointPlan(index=point.index, ranks=ranks, fluid_dofs=est.fluid_dofs,
                     solid_dofs=est.solid_dofs, memory_bytes=est.memory_bytes,
                     steps=steps, regime=regime, steps_max=steps_max,
                     seconds_per_step=est.seconds_per_step * (
                         1.0 if point.scene.frame.kind == "translating" else STEP_TIME_FACTOR))


def plan_sweep(sweep: Sweep, ranks: int | None = None) -> list[PointPlan | None]:
    """Every point's plan on `ranks` ranks (default: the sweep's `[run] ranks`)."""
    return [plan_point(p, ranks or sweep.run.ranks) for p in sweep.points]


def makespan(seconds: list[float], slots: int) -> float:
    """The wall time of independent jobs packed longest first onto `slots` parallel slots."""
    if not seconds:
        return 0.0
    heap = [0.0] * max(1, min(slots, len(seconds)))
    for s in sorted(seconds, reverse=True):
        heapq.heappush(heap, heapq.heappop(heap) + s)
    return max(heap)


def sweep_wall_s(plans: list[PointPlan], nodes: int, cores_per_node: int,
                 max_concurrent: int | None = None) -> float:
    """The sweep's wall time on `nodes` nodes (points never span nodes)."""
    ranks = max((p.ranks for p in plans), default=1)
    slots = nodes * max(cores_per_node // ranks, 1)
    if max_concurrent is not None:
        slots = min(slots, max_concurrent)
    return makespan([p.wall_s for p in plans], max(slots, 1))


def slurm_seconds(text: str) -> float:
    """Slurm's time syntax (minutes, MM:SS, HH:MM:SS, D-HH[:MM[:SS]]) → seconds."""
    days, _, rest = text.rpartition("-")
    parts = [int(x) for x in rest.split(":")]
    if days:
        h, m, s = (parts + [0, 0])[:3]
    elif len(parts) == 1:
        h, m, s = 0, parts[0], 0
    elif len(parts) == 2:
        h, (m, s) = 0, parts
    else:
        h, m, s = parts
    return ((int(days or 0) * 24 + h) * 60 + m) * 60 + s


def slurm_time(seconds: float) -> str:
    """Seconds → Slurm's HH:MM:SS (whole minutes)."""
    minutes = math.ceil(seconds / 60.0 - 1e-9)
    return f"{minutes // 60:02d}:{minutes % 60:02d}:00"


def task_limit_s(plan: PointPlan, scene, site_max_s: float | None) -> float:
    """A task's Slurm limit: LIMIT_FACTOR × the most it may take + LIMIT_MARGIN_S, rounded up.

    Never more than the scene's `time.wall_time_limit` plus the margin (the run ends itself there,
    with a checkpoint, and the next submission continues it) nor than the site's `[slurm] time`.
    """
    limit = LIMIT_FACTOR * plan.wall_max_s + LIMIT_MARGIN_S
    wall_limit = scene.time.wall_time_limit
    if wall_limit is not None and math.isfinite(wall_limit) and wall_limit > 0:
        limit = min(limit, wall_limit + LIMIT_MARGIN_S)
    limit = math.ceil(limit / LIMIT_ROUND_S) * LIMIT_ROUND_S
    if site_max_s is not None:
        limit = min(limit, site_max_s)
    return limit


def task_limits(sweep: Sweep, indices: list[int]) -> dict[str, list[int]] | None:
    """Slurm time (HH:MM:SS) → the points with that limit; None when the plan does not apply
    (`command = "validate"`, or a point plan_cost cannot estimate): use `[slurm] time`."""
    if sweep.run.command != "run":
        return None
    site = slurm_seconds(sweep.slurm.time) if sweep.slurm.time else None
    groups: dict[str, list[int]] = {}
    for i in indices:
        point = sweep.points[i]
        plan = plan_point(point, sweep.run.ranks)
        if plan is None:
            return None
        groups.setdefault(slurm_time(task_limit_s(plan, point.scene, site)), []).append(i)
    return groups


def slurm_megabytes(mem: str) -> float:
    """`[slurm] mem` ('8G', '4000M', '4000') → megabytes."""
    scale = {"K": 1 / 1024, "M": 1.0, "G": 1024.0, "T": 1024.0**2}
    unit = mem[-1] if mem[-1] in scale else "M"
    return float(mem.rstrip("KMGT")) * scale[unit]
