"""The rigid-wall fluid run: scene → problem (`fluid.scene`) → steps → metrics, fields, figures,
summary.

`soft-wetting run` calls :func:`run` when the physics plan says fluid only (``solid.model =
"rigid"``); the set-ups (meniscus, drop, bubble) are `fluid.scene.FluidCase`'s. Everything inside
is in scaled units (ℓ, τ, G0); the summary reports the scales so that SI values can be
recovered. The steps run on the shared time loop (`soft_wetting.io.timeloop`, through
`RigidWallFluid`), so checkpoints, restart, stops and summary statuses are those of the
solid-only and coupled runs.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict

import soft_wetting._petsc  # noqa: F401

from mpi4py import MPI

from soft_wetting.config.schema import Scene
from soft_wetting.errors import SolverError
from soft_wetting.fluid.observables import (
    BubbleRecord,
    Observer,
    contact_line_speed,
    is_hysing_case1,
    max_phase_change,
)
from soft_wetting.fluid.output import draw_figures, field_writers, gather_phase, write_fields
from soft_wetting.fluid.reservoir import Reservoir, reservoir_from_scene
from soft_wetting.fluid.scene import FluidCase, Problem, build_problem
from soft_wetting.fluid.timestep import (
    NEWTON_ITERATIONS_TARGET,
    PHASE_CHANGE,
    contact_line_step_limit,
)
from soft_wetting.io.summary import run_summary
from soft_wetting.io.timeloop import StepResult, run_time_loop
from soft_wetting.reporting import LOG

# what the "steady" stop rule watches per set-up (time.stop_rule = "steady")
STEADY_KEYS = {"meniscus": ("v_cl", "phi_iso_deg"), "drop": ("contact_x", "cap_angle_deg"),
               "bubble": ("rise_velocity", "circularity")}
LOG_KEYS = ("iterations", "rejected", "max_phase_change", "z_cl", "phi_iso_deg", "rise_velocity",
            "circularity", "cap_angle_deg", "mass_drift")
STEP_METRICS_BEFORE_ANY_STEP = {"rejected": 0, "max_phase_change": 0.0, "wall_time": 0.0}


# |c| − 1 beyond which a step is refused (adaptive or not): healthy steps overshoot by a few
# per cent at most (docs/reliability.md, C7, C8, F10); a c beyond ±1.5 is no phase field, and
# committing it only carries the wild state on (the flat meniscus at θ = 30° on a mesh that
# cannot resolve the cap)
C_WILD = 0.5


class RigidWallFluid:
    """The rigid-wall fluid as a `Stepper` of the shared time loop (`soft_wetting.io.timeloop`).

    The fluid's Δt rule (`PHASE_CHANGE`) in the loop's terms: with ``time.adaptive`` a solved
    step whose phase field changed by more than ``PHASE_CHANGE.reject`` anywhere raises a
    `SolverError`, which the loop retries at Δt/2; an accepted step's difficulty is
    |Δc|/``PHASE_CHANGE.target`` (or iterations/``NEWTON_ITERATIONS_TARGET`` when Newton needed
    more than that), so Δt grows while |Δc| ≤ target/2 and shrinks above the target. With
    `contact_line_step` = c1 > 0 the next step also obeys |v_cl| Δt ≤ c1·min(ε, `h_cl`)
    (`contact_line_step_limit`; the wall is at rest, so both speeds are v_cl).
    """

    def __init__(self, problem: Problem, adaptive: bool, writers=None,
                 contact_line_step: float = 0.0, h_cl: float = math.inf,
                 reservoir: Reservoir | None = None):
        self.problem = problem
        self.reservoir = reservoir  # the inlet's pressure source (forcing.inlet = "reservoir")
        self.contact_line_step, self.h_cl = contact_line_step, h_cl
        self.solver = problem.solver
        self.observer = Observer(problem)
        self.adaptive = adaptive
        self.writers = writers
        # over the whole run (checkpointed, so a restart reports the same numbers)
        self.totals = {"rejected_steps": 0, "mass_drift_max": 0.0, "c_min": math.inf,
                       "c_max": -math.inf}
        self._dt: float | None = None
        self._failed = 0  # failed trials of the step being tried
        self._step_started = 0.0
        self._observed: dict | None = None  # observables of the accepted state
        # a bubble's benchmark numbers (extremes over the run: summary["bubble"])
        self.bubble = BubbleRecord() if problem.case.setup == "bubble" else None

    def try_step(self, t: float, dt: float) -> StepResult:
        if self._failed == 0:
            self._step_started = time.perf_counter()
        if self.reservoir is not None:
            self.solver.set_inlet_pressure(self.reservoir.pressure)
        try:
            report = self.solver.solve(dt)
        except SolverError:
            self._failed += 1
            raise
        lo, hi = self.solver.c_bounds()
        if lo < -1.0 - C_WILD or hi > 1.0 + C_WILD:
            self._failed += 1
            raise SolverError(f"fluid: the phase field left [{-1.0 - C_WILD:g}, {1.0 + C_WILD:g}] "
                              f"(c in [{lo:.3g}, {hi:.3g}]): the step is far from a solution")
        dc = max_phase_change(self.solver)
        if self.adaptive and dc > PHASE_CHANGE.reject:
            self._failed += 1
            raise SolverError(f"fluid: the phase field changed by |Δc| = {dc:.3f} > "
                              f"{PHASE_CHANGE.reject} in one step")
        self._dt = dt
        difficulty = dc / PHASE_CHANGE.target
        if report.iterations > NEWTON_ITERATIONS_TARGET:
            difficulty = max(difficulty, report.iterations / NEWTON_ITERATIONS_TARGET)
        metrics = {"rejected": self._failed, "max_phase_change": dc,
                   "wall_time": time.perf_counter() - self._step_started}
        v_cl = contact_line_speed(self.observer.cl_history)
        dt_limit = contact_line_step_limit(v_cl, v_cl, self.problem.coeffs.width, self.h_cl,
                                           self.contact_line_step)
        if self.contact_line_step > 0.0:
            metrics["contact_line_dt_limit"] = dt_limit
        return StepResult(metrics, difficulty=difficulty, dt_limit=dt_limit)

    def accept(self) -> None:
        if self.reservoir is not None:
            self.reservoir.accepted(self._dt, self.solver.inlet_mean_speed(),
                                    contact_line_speed(self.observer.cl_history))
        self.observer.accepted()  # the boundary flux of the solved step
        self.solver.advance()
        self.totals["rejected_steps"] += self._failed
        self._failed = 0
        self._observed = None

    def observables(self) -> dict[str, float]:
        """`Observer.row` of the accepted state, computed once per state (v_cl needs that)."""
        if self._observed is None:
            row = self.observer.row()
            tot = self.totals
            tot["c_min"], tot["c_max"] = min(tot["c_min"], row["c_min"]), max(tot["c_max"],
                                                                            row["c_max"])
            tot["mass_drift_max"] = max(tot["mass_drift_max"], abs(row["mass_drift"]))
            if self.bubble is not None:
                self.bubble.add(row)
            if self.reservoir is not None:
                row.update(reservoir_lag_over_ell=self.reservoir.lag,
                           inlet_pressure=self.reservoir.pressure)
                if self.reservoir.has_stiff_start:
                    row["reservoir_starting"] = float(self.reservoir.starting)
            self._observed = row
        return dict(self._observed)

    def save_state(self) -> dict:
        ob = self.observer
        state = {"fluid": self.solver.save_state(),
                 "observer": ob.state(), "totals": dict(self.totals)}
        if self.reservoir is not None:
            state["reservoir"] = self.reservoir.state()
        if self.bubble is not None:
            state["bubble"] = self.bubble.state()
        return state

    def restore_state(self, state: dict) -> None:
        fluid = state["fluid"]
        if fluid["x_old"].shape != self.solver.x_old.x.array.shape:
            raise SolverError(f"fluid: the checkpoint belongs to another mesh "
                              f"({fluid['x_old'].size} local dofs, this run has "
                              f"{self.solver.x_old.x.array.size}): were mesh or geometry keys "
                              "changed?")
        self.solver.restore_state(fluid)
        self.observer.restore(state["observer"])
        self.totals = dict(state["totals"])
        self.totals["rejected_steps"] = int(self.totals["rejected_steps"])
        if self.reservoir is not None:
            self.reservoir.restore(state["reservoir"])
        if self.bubble is not None and "bubble" in state:
            self.bubble.restore(state["bubble"])
        self._failed = 0
        self._observed = None

    def write_fields(self, t: float) -> None:
        write_fields(self.writers, self.solver, t)

    def close(self) -> None:
        for w in self.writers or ():
            w.close()
        self.writers = None


def run(scene: Scene, rundir, comm: MPI.Comm = MPI.COMM_WORLD, restart: bool = False,
        case: FluidCase | None = None, mesh_and_tags=None) -> dict:
    """Run a rigid-wall fluid scene on the shared time loop; returns (and writes) the summary.

    Checkpoints, restart (`restart`: from ``checkpoint/latest.json``, same number of ranks, the
    metrics rows after it dropped), STOP file, SIGTERM, wall-time limit and the status names are
    the loop's. A step that cannot be saved by halving Δt ends the run with a summary of status
    "failed" (the message names the cause) and the loop's checkpoint, then raises `SolverError`.
    """
    started = time.perf_counter()
    if restart:
        _check_restartable(rundir, comm)
    problem = build_problem(scene, comm, case, mesh_and_tags)
    solver = problem.solver
    stepper = RigidWallFluid(problem, scene.time.adaptive,
                             field_writers(solver, rundir, scene.output.fields_every > 0),
                             scene.time.contact_line_step, scene.mesh.contact_line_size_over_ell,
                             reservoir_from_scene(scene))
    initial_metrics = dict(STEP_METRICS_BEFORE_ANY_STEP)
    if scene.time.contact_line_step > 0.0:  # the column the rule adds to every step's row
        initial_metrics["contact_line_dt_limit"] = math.inf
    loop, failure = None, None
    try:
        loop = run_time_loop(stepper, scene, rundir, comm, restart=restart,
                             steady_keys=STEADY_KEYS[problem.case.setup], log_keys=LOG_KEYS,
                             initial_metrics=initial_metrics)
    except SolverError as exc:
        failure = exc
        LOG.error("fluid run failed: %s", exc)
    finally:
        stepper.close()
    summary = {
        **run_summary(scene, "fluid_only", comm),
        "status": "failed" if loop is None else loop["status"],
        "message": "" if failure is None else str(failure), "setup": problem.case.setup,
        "steps": solver.step_count, "t_over_tau": solver.t, "t_end_over_tau": solver.t,
        "retries": None if loop is None else loop["retries"],
        "rejected_steps": stepper.totals["rejected_steps"],
        "mass_drift_max": stepper.totals["mass_drift_max"],
        "c_min": stepper.totals["c_min"], "c_max": stepper.totals["c_max"],
        "final": stepper.observables(), "case": asdict(problem.case),
        "coefficients": asdict(problem.coeffs),
        "dofs": solver.W.dofmap.index_map.size_global * solver.W.dofmap.index_map_bs,
        "wall_time_s": time.perf_counter() - started,
        "loop_wall_time_s": None if loop is None else loop["loop_wall_time_s"],
    }
    if stepper.bubble is not None:
        summary["bubble"] = _bubble_summary(stepper.bubble, problem)
    if scene.output.figures:
        figures = rundir.draw(draw_figures, rundir, *gather_phase(problem))
        if figures:
            summary["figures"] = figures
    if failure is not None:  # the summary of every failed run (status, cause, checkpoint)
        rundir.write_failure(failure, summary)
        raise failure
    rundir.write_summary(summary)
    return summary


def _bubble_summary(record: BubbleRecord, problem: Problem) -> dict:
    """The bubble's benchmark numbers; for Hysing's case 1 also the reference and the errors,
    which the log prints (a user of the shipped scene sees at once how far off the run is)."""
    if not is_hysing_case1(problem):
        return {"values": record.state()}
    out = record.against_hysing()
    names = {"max_rise_velocity": "v_max", "min_circularity": "circ_min",
             "centre_y_end": "y_c(3)"}
    LOG.info("Hysing case 1: " + ", ".join(
        f"{names[k]} {out['values'][k]:.4f} (ref. {out['reference'][k]:.4f}, {e:+.1%})"
        for k, e in out["error"].items()))
    return out


def _check_restartable(rundir, comm) -> None:
    """A restart needs a checkpoint: refuse it before anything is built (a run that was never
    checkpointed has not failed, so it gets no failed summary)."""
    problem = None
    if comm.rank == 0 and not (rundir.checkpoint_dir / "latest.json").is_file():
        problem = f"no checkpoint in {rundir.checkpoint_dir} to restart from"
    problem = comm.bcast(problem, root=0)
    if problem:
        raise SolverError(problem)


