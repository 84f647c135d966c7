"""The time loop every driver shares: adaptive steps, retries, checkpoints, clean stops.

A driver wraps its physics in a `Stepper` and calls `run_time_loop`. The loop owns what a long run
on a cluster needs and what no physics module should re-implement:

- `time.stop_rule = "settled"` ends the run once the regime classifier
  (`analysis.regime.classify`, pure numpy) finds steady motion or `time.settled_cycles`
  repeatable stick-slip cycles in the rows written so far, checked every `SETTLED_CHECK_EVERY` τ
  of simulated time (a classification reads the whole record: not every step);
- a step that fails (a `SolverError`, a coupling that diverges or stalls) is retried with half the
  step; below `time.dt_min_over_tau` the run stops with a checkpoint and a message naming the cause;
- with `time.adaptive`, easy steps (difficulty ≤ 0.5) let the step grow by 1.5×, hard ones
  (difficulty > 1) shrink it, up to `time.dt_max_over_tau` and up to the stepper's own bound
  `StepResult.dt_limit` (the contact-line rule, MODEL §13), to which the step drops at once;
- SIGTERM (Slurm's time limit, `scancel`) ends the run after the current step like a STOP file;
- `metrics.csv` gets one row per accepted step, flushed at once; a checkpoint every
  `output.checkpoint_every` steps, and at every clean stop (end time, steady state, wall-time limit,
  a STOP file in the run directory);
- a restart continues from the newest checkpoint and drops metrics rows written after it, so the
  restarted trajectory is the uninterrupted one;
- the loop books its own wall time by stage (`LOOP_STAGES`: the trial steps with their retries,
  accepting, observing, output), returned as ``loop_seconds``, so that a driver can say where a
  run's time went; across restarts the stages, ``loop_wall_time_s`` and the rows' `wall_time_s`
  continue from the checkpoint's, so they are the cost of the whole record (the steps after the
  last checkpoint of a killed segment are redone and counted once), and
  ``segment_wall_time_s`` is this process's alone.
Simulated times are in units of τ throughout.
"""

from __future__ import annotations

import math
import signal
import threading
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from soft_wetting.config.schema import Scene
from soft_wetting.errors import SceneError, SolverError
from soft_wetting.io.checkpoint import Checkpointer
from soft_wetting.io.rundir import RunDirectory, read_metrics
from soft_wetting.parallel import collective
from soft_wetting.reporting import LOG


@dataclass
class StepResult:
    """What a trial step reports: extra metrics, how hard it was (1 = at the limit), and the
    largest next step the stepper allows (inf: no bound of its own; only with `time.adaptive`)."""

    metrics: dict[str, float] = field(default_factory=dict)
    difficulty: float = 0.0
    dt_limit: float = math.inf


class Stepper(Protocol):
    def try_step(self, t: float, dt: float) -> StepResult:
        """Solve t → t + dt from the accepted state without committing; raise on failure."""

    def accept(self) -> None:
        """Commit the last successful trial step."""

    def observables(self) -> dict[str, float]:
        """Scalar observables of the accepted state (names carry their scale: phi_rad, …)."""

    def save_state(self) -> dict[str, Any]: ...

    def restore_state(self, state: dict[str, Any]) -> None: ...

    def write_fields(self, t: float) -> None:
        """Write VTX/XDMF fields of the accepted state at time t."""


SETTLED_CHECK_EVERY = 0.5  # τ of simulated time between two looks of the "settled" rule

# Failures worth a retry with a smaller step; coupling errors subclass SolverError.
RETRYABLE: tuple[type[BaseException], ...] = (SolverError,)


# what `loop_seconds` books: "steps" (trial steps, retries included), "accept", "observables",
# "output" (metrics rows, fields, checkpoints); the rest of the loop's wall time is the stop
# rules and the log
LOOP_STAGES = ("steps", "accept", "observables", "output")


@dataclass
class LoopState:
    step: int = 0
    t: float = 0.0
    dt: float = 0.0
    retries: int = 0
    seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(LOOP_STAGES, 0.0))

    def booked(self, stage: str, since: float) -> float:
        """Add the wall time from ``since`` to ``stage``; return now (the next stage's start)."""
        now = wallclock.perf_counter()
        self.seconds[stage] += now - since
        return now


def _truncate_metrics(rundir: RunDirectory, step: int, comm=None) -> None:
    """Drop rows of steps after `step` (written after the checkpoint a restart resumes from).

    Collective. A last line without its line end is a row torn by a kill while it was being
    written; rows are written before their step's checkpoint, so it is always one after the
    checkpoint and is dropped like the others. Any other unreadable row is an error that names
    the file and the line.
    """
    path = rundir.path / "metrics.csv"
    with collective(comm, f"reading {path} for the restart"):
        if rundir.is_root and path.exists():
            _truncate_rows(path, step)


def _truncate_rows(path, step: int) -> None:
    text = path.read_text()
    lines = text.splitlines()
    if not lines:
        return
    if not text.endswith(("\n", "\r")) and len(lines) > 1:
        LOG.warning("%s: dropping its last row, torn by the end of the previous run: %r",
                    path, lines[-1][:60])
        lines = lines[:-1]
    header = lines[0].split(",")
    if "step" not in header:
        raise SolverError(f"{path}: its header {lines[0][:80]!r} has no 'step' column, so the "
                          "rows after the checkpoint cannot be found: move it aside to restart "
                          "without the earlier rows, or run afresh")
    col = header.index("step")
    keep = [lines[0]]
    for number, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        try:
            if len(fields) != len(header):
                raise ValueError(f"{len(fields)} fields, the header has {len(header)}")
            row_step = int(fields[col])
        except ValueError as exc:
            raise SolverError(f"{path}, line {number}: unreadable row ({exc}): repair or "
                              f"delete line {number}, then restart") from None
        if row_step <= step:
            keep.append(line)
    path.write_text("\n".join(keep) + "\n")


def run_time_loop(stepper: Stepper, scene: Scene, rundir: RunDirectory, comm,
                  restart: bool = False, steady_keys: tuple[str, ...] = (),
                  growth: float = 1.5, log_keys: tuple[str, ...] | None = None,
                  initial_metrics: dict[str, float] | None = None,
                  classify: Callable[[list[dict]], dict] | None = None) -> dict[str, Any]:
    """Advance `stepper` to the end time (or steady state); return the run's summary.

    `steady_keys` are the observables the "steady" stop rule watches; `log_keys` those shown in
    the one-line progress log of each step (None: all; metrics.csv always has all). With
    `initial_metrics` (the step metrics' values before any step) a fresh run also writes a
    step-0 row of the initial state, so time series start at t = 0. `classify` is the regime
    classifier of the "settled" rule (rows so far → a dict with "regime" and "reason"; the
    driver passes `analysis.regime.classifier(scene, keys)`, so that this loop knows no physics).
    """
    tc, oc = scene.time, scene.output
    checkpointer = Checkpointer(rundir.checkpoint_dir, comm)
    loop = LoopState(dt=tc.dt_over_tau)
    before = 0.0  # the loop's wall time in the segments before this restart (the record's cost)
    if restart:
        loop.step, loop.t, state = checkpointer.load()
        loop.dt = float(state["loop"]["dt"])
        before = float(state["loop"].get("wall_time_s", 0.0))  # older checkpoints: unknown, 0
        for stage, seconds in state["loop"].get("seconds", {}).items():
            if stage in loop.seconds:
                loop.seconds[stage] = float(seconds)
        stepper.restore_state(state["system"])
        _truncate_metrics(rundir, loop.step, comm)
        LOG.info("restart from step %d, t = %.6g τ", loop.step, loop.t)
    metrics = rundir.metrics(resume=restart)
    settled = tc.stop_rule == "settled"
    if settled and classify is None:
        raise SceneError("time.stop_rule = 'settled' needs a regime classifier, which this "
                         "driver does not have: use 'steady' or 'end_time' (allowed here)")
    history = _earlier_rows(rundir, comm) if settled and restart else []
    next_check = loop.t + SETTLED_CHECK_EVERY
    started = wallclock.perf_counter()
    previous = stepper.observables()
    status = "end_time"

    def checkpoint() -> None:
        t0 = wallclock.perf_counter()
        loop_state = {"dt": loop.dt, "wall_time_s": before + t0 - started,
                      "seconds": dict(loop.seconds)}
        checkpointer.save(loop.step, loop.t, {"loop": loop_state, "system": stepper.save_state()})
        loop.booked("output", t0)

    if not restart:
        stepper.write_fields(loop.t)
        if initial_metrics is not None:
            first = {"step": 0, "t_over_tau": loop.t, "dt_over_tau": 0.0, **initial_metrics,
                     **previous, "wall_time_s": 0.0}
            metrics.append(first)
            history.append(first)
    terminated = TerminationFlag()  # SIGTERM (Slurm's time limit, scancel) ends like STOP
    try:
        while loop.t < tc.end_time_over_tau * (1 - 1e-12):
            dt = min(loop.dt, tc.end_time_over_tau - loop.t)
            t0 = wallclock.perf_counter()
            result, dt = _try_with_retries(stepper, loop, dt, tc, checkpoint, rundir)
            t0 = loop.booked("steps", t0)
            stepper.accept()
            t0 = loop.booked("accept", t0)
            loop.step += 1
            loop.t += dt
            obs = stepper.observables()
            t0 = loop.booked("observables", t0)
            row = {"step": loop.step, "t_over_tau": loop.t, "dt_over_tau": dt, **result.metrics,
                   **obs, "wall_time_s": before + t0 - started}
            metrics.append(row)
            loop.booked("output", t0)
            if settled:
                history.append(row)
            shown = {k: v for k, v in {**result.metrics, **obs}.items()
                     if isinstance(v, (int, float)) and (log_keys is None or k in log_keys)}
            LOG.info("step %5d  t = %.5g τ  dt = %.3g τ  %s", loop.step, loop.t, dt,
                     "  ".join(f"{k} = {v:.4g}" for k, v in shown.items()))
            if tc.adaptive:
                if result.difficulty <= 0.5:
                    loop.dt = min(tc.dt_max_over_tau, max(dt, loop.dt) * growth)
                elif result.difficulty > 1.0:
                    loop.dt = max(tc.dt_min_over_tau, dt / growth)
                else:
                    loop.dt = max(dt, min(loop.dt, tc.dt_max_over_tau))
                if loop.dt > result.dt_limit:  # a bound, not a difficulty: no gradual approach
                    loop.dt = max(tc.dt_min_over_tau, result.dt_limit)
            if oc.fields_every and loop.step % oc.fields_every == 0:
                t0 = wallclock.perf_counter()
                stepper.write_fields(loop.t)
                loop.booked("output", t0)
            if oc.checkpoint_every and loop.step % oc.checkpoint_every == 0:
                checkpoint()
            if tc.stop_rule == "steady" and steady_keys and _is_steady(previous, obs, steady_keys,
                                                                     dt, tc.steady_tolerance):
                status = "steady"
                break
            previous = obs
            if settled and loop.t >= next_check:
                next_check = loop.t + SETTLED_CHECK_EVERY
                if _is_settled(history, classify, comm):
                    status = "settled"
                    break
            if loop.t >= tc.end_time_over_tau * (1 - 1e-12):
                break  # done: a stop request now would only cost a restart
            elapsed = wallclock.perf_counter() - started
            if rundir.stop_requested():
                status = "stop_file"
                break
            if comm.allreduce(terminated.is_set(), op=_lor()):
                status = "terminated"
                break
            if comm.bcast(elapsed > tc.wall_time_limit, root=0):
                status = "wall_time_limit"
                break
    finally:
        terminated.restore()
    checkpoint()
    if oc.fields_every and loop.step % oc.fields_every:
        stepper.write_fields(loop.t)
    LOG.info("finished (%s) after %d steps, t = %.6g τ, %d retries", status, loop.step, loop.t,
             loop.retries)
    segment = wallclock.perf_counter() - started
    return {"status": status, "steps": loop.step, "t_over_tau": loop.t, "retries": loop.retries,
            "loop_wall_time_s": before + segment, "segment_wall_time_s": segment,
            "loop_seconds": dict(loop.seconds), "final": stepper.observables(),
            "ranks": comm.size}


def _try_with_retries(stepper: Stepper, loop: LoopState, dt: float, tc, checkpoint,
                      rundir: RunDirectory) -> tuple[StepResult, float]:
    """One trial step, halving Δt after each retryable failure; returns the result and its Δt."""
    while True:
        try:
            return stepper.try_step(loop.t, dt), dt
        except RETRYABLE as exc:
            loop.retries += 1
            if dt / 2 < tc.dt_min_over_tau or not tc.adaptive:
                checkpoint()
                raise SolverError(
                    f"step {loop.step + 1} at t = {loop.t:.6g} τ failed with dt = {dt:.3g} τ "
                    f"and cannot be retried (dt_min_over_tau = {tc.dt_min_over_tau:g}, "
                    f"adaptive = {tc.adaptive}): {exc}; checkpoint at step {loop.step} in "
                    f"{rundir.checkpoint_dir}") from exc
            LOG.warning("step %d failed with dt = %.3g τ (%s); retrying with dt = %.3g τ",
                        loop.step + 1, dt, exc, dt / 2)
            dt /= 2


class TerminationFlag:
    """Set by SIGTERM while a run is in its loop; the previous handler is restored after,
    unless a SIGTERM came.

    Under Slurm a cancelled run gets SIGTERM twice: from Slurm, and forwarded by the sweep task
    that started it (`sweep.runner.stop_children_on_signals`), in either order and up to the
    parent's own delay apart. Once the run is stopping, a later SIGTERM must not kill it in its
    last checkpoint or before its summary.json: `restore` then leaves a handler that only logs.
    """

    def __init__(self):
        self._set = False
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._handle)

    def _handle(self, signum, frame) -> None:
        self._set = True
        LOG.warning("SIGTERM received: stopping after this step with a checkpoint")

    @staticmethod
    def _finishing(signum, frame) -> None:
        LOG.warning("SIGTERM again: the run is already finishing with its checkpoint")

    def is_set(self) -> bool:
        return self._set

    def restore(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._finishing if self._set else self._previous)
            self._previous = None


def _lor():
    from mpi4py import MPI

    return MPI.LOR


def _earlier_rows(rundir: RunDirectory, comm) -> list[dict[str, float]]:
    """The metrics rows a restart keeps (rank 0 only: the others never classify)."""
    path = rundir.path / "metrics.csv"
    with collective(comm, f"reading {path} for the settled rule"):
        return read_metrics(path) if comm.rank == 0 and path.exists() else []


def _is_settled(rows: list[dict], classify: Callable[[list[dict]], dict], comm) -> bool:
    """The regime classifier on rank 0's rows (docs/regimes.md), the verdict on every rank."""
    verdict = None
    with collective(comm, "classifying the regime for time.stop_rule = 'settled'"):
        if comm.rank == 0:
            out = classify(rows)
            verdict = out["regime"] != "unsettled"
            if verdict:
                LOG.info("settled: %s (%s)", out["regime"], out["reason"])
    return bool(comm.bcast(verdict, root=0))


def _is_steady(prev: dict, now: dict, keys: tuple[str, ...], dt: float, tol: float) -> bool:
    """Relative change per τ of every observable in `keys` below `tol`."""
    for key in keys:
        a, b = prev.get(key), now.get(key)
        if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
            return False
        scale = max(abs(a), abs(b), 1e-12)
        if abs(b - a) / scale / dt > tol:
            return False
    return True
