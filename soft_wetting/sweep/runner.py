"""Run sweep points: one point as a subprocess (what a Slurm array task does), or many in a pool.

A point runs as `python -m soft_wetting run SCENE --set ... --out <root>/runs` (under `mpiexec -n
ranks` or `srun -n ranks` when ranks > 1). A done point is skipped unless forced; a point whose
run directory holds a checkpoint but no final summary continues with `--restart`. Each attempt
appends its output to <root>/logs/point_<i>.log and writes <root>/tasks/<i>.json.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from soft_wetting.errors import SceneError
from soft_wetting.io.launch import mpiexec
from soft_wetting.io.rundir import atomic_write_json
from soft_wetting.reporting import LOG
from soft_wetting.sweep.spec import Point, Sweep
from soft_wetting.sweep.state import (
    PointBusy,
    PointLock,
    checkpoint_info,
    lock_path,
    log_path,
    point_state,
    read_json,
    record_path,
)


@dataclass(frozen=True)
class Outcome:
    """What happened to one point: done, stopped (early, on purpose), interrupted (by a signal),
    skipped, busy, cancelled (not started because the sweep was stopped) or failed."""

    index: int
    run_id: str
    result: str
    exit_code: int
    seconds: float
    restarted: bool = False
    message: str = ""


def point_command(sweep: Sweep, point: Point, restart: bool,
                  python: str | None = None) -> list[str]:
    """The command line that runs (or validates) one point."""
    python = python or sys.executable
    if sweep.run.command == "validate":  # a check of the scene: serial, no run directory
        return [python, "-m", "soft_wetting", "validate", str(sweep.scene_path),
                *sweep.set_arguments(point)]
    cmd = [python, "-m", "soft_wetting", "run", str(sweep.scene_path),
           *sweep.set_arguments(point), "--out", str(sweep.runs_dir)]
    if restart:
        cmd.append("--restart")
    if sweep.run.ranks > 1:
        launcher = ([mpiexec(), "-n"] if sweep.run.launcher == "mpiexec" else ["srun", "-n"])
        cmd = [*launcher, str(sweep.run.ranks), *cmd]
    return cmd


def check_manifest(sweep: Sweep) -> None:
    """Refuse to run if sweep.json (written at expand/submit) lists other points than the file.

    A queued Slurm array addresses points by index: an edited sweep file would silently shift
    them. Re-run `sweep expand` (or `submit`) after editing.
    """
    manifest = read_json(sweep.manifest_path)
    if manifest is None:
        return
    recorded = [p.get("run_id") for p in manifest.get("points", [])]
    current = [p.run_id for p in sweep.points]
    if recorded != current:
        changed = [i for i in range(max(len(recorded), len(current)))
                   if i >= len(recorded) or i >= len(current) or recorded[i] != current[i]]
        raise SceneError(f"sweep '{sweep.name}': {sweep.manifest_path} lists other points than "
                         f"the sweep file now gives (points {changed[:10]} differ): the sweep "
                         "file or the scene changed since it was expanded; run 'sweep expand' "
                         "(or submit again) to accept the new points")


def write_manifest(sweep: Sweep) -> Path:
    atomic_write_json(sweep.manifest_path, sweep.manifest())
    return sweep.manifest_path


def _record(sweep: Sweep, point: Point, **data) -> None:
    """Write tasks/<i>.json atomically; on a full disk (no room for the temporary copy), over
    the old record in place, which reuses its own blocks, so the outcome is not lost."""
    path = record_path(sweep, point)
    data = {"index": point.index, "run_id": point.run_id, **data}
    try:
        atomic_write_json(path, data)
    except OSError as exc:
        if exc.errno != errno.ENOSPC or not path.exists():
            raise
        with open(path, "r+") as fh:
            fh.write(json.dumps(data, default=str))
            fh.truncate()


class Children:
    """The running points' processes, so that a signal to the sweep can stop them.

    After `terminate()` no new point starts (`stopping`), and one that starts at that moment is
    stopped as soon as it is added.
    """

    def __init__(self):
        # re-entrant: the signal handler runs in the main thread, which may hold it (sweep task)
        self._lock = threading.RLock()
        self._procs: set[subprocess.Popen] = set()
        self.stopping = False

    def add(self, proc: subprocess.Popen) -> None:
        with self._lock:
            self._procs.add(proc)
            if self.stopping:
                proc.terminate()

    def discard(self, proc: subprocess.Popen) -> None:
        with self._lock:
            self._procs.discard(proc)

    def terminate(self) -> None:
        with self._lock:
            self.stopping = True
            for proc in list(self._procs):
                proc.terminate()


@contextmanager
def stop_children_on_signals(children: Children):
    """SIGINT/SIGTERM to the sweep (Ctrl-C, scancel, Slurm's time limit) stop its points.

    The points get SIGTERM and the sweep waits for them, so every task record is completed and
    each run keeps its last checkpoint. Only the main thread can install handlers; elsewhere
    this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        LOG.warning("signal %d: stopping the running points (their checkpoints stay)", signum)
        children.terminate()

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


@dataclass(frozen=True)
class Decision:
    """What a task will do with a point: run it (maybe with --restart), skip it, or refuse."""

    action: str  # run | skip | refuse
    restart: bool = False
    message: str = ""


def decide(sweep: Sweep, point: Point, force: bool = False) -> Decision:
    """Skip a done point (unless `force`); continue one with a checkpoint; else run it afresh.

    Refused: a STOP file in the run directory (the user asked the run to stop), or a checkpoint
    written by another number of ranks (a restart needs the same count). `force` starts over.
    """
    if force:
        return Decision("run")
    state = point_state(sweep, point, probe_lock=False)
    if state.state == "done":
        return Decision("skip", message="already done; --force runs it again")
    if sweep.run.command != "run":
        return Decision("run")
    run_dir = sweep.run_dir(point)
    if (run_dir / "STOP").exists():
        return Decision("refuse", message=f"a STOP file is in {run_dir}: remove it to continue")
    checkpoint = checkpoint_info(run_dir)
    if checkpoint is None:
        return Decision("run")
    ranks = checkpoint.get("ranks", sweep.run.ranks)
    if ranks != sweep.run.ranks:
        return Decision("refuse", message=(
            f"its checkpoint was written by {ranks} ranks but run.ranks = {sweep.run.ranks}: a "
            "restart needs the same count (or --force to start over)"))
    return Decision("run", restart=True,
                    message=f"continues from the checkpoint at step {checkpoint.get('step')}")


def execute_point(sweep: Sweep, point: Point, force: bool = False,
                  children: Children | None = None, python: str | None = None) -> Outcome:
    """Run one point unless it is done (or running elsewhere); never raises for a failed run."""
    started = time.time()
    try:
        lock = PointLock(lock_path(sweep, point)).acquire()
    except PointBusy:
        return Outcome(point.index, point.run_id, "busy", 0, 0.0,
                       message="running elsewhere (its lock is held)")
    try:
        decision = decide(sweep, point, force)
        if decision.action == "skip":
            return Outcome(point.index, point.run_id, "skipped", 0, 0.0,
                           message=decision.message)
        if decision.action == "refuse":
            return Outcome(point.index, point.run_id, "failed", 1, 0.0, message=decision.message)
        if children is not None and children.stopping:
            return Outcome(point.index, point.run_id, "cancelled", 0, 0.0,
                           message="not started: the sweep was stopped")
        restart = decision.restart
        cmd = point_command(sweep, point, restart, python)
        log = log_path(sweep, point)
        log.parent.mkdir(parents=True, exist_ok=True)
        previous = read_json(record_path(sweep, point)) or {}
        info = {"host": socket.gethostname(), "pid": os.getpid(), "command": cmd,
                "restart": restart, "attempt": int(previous.get("attempt", 0)) + 1,
                "slurm_job": _slurm_job(), "log": str(log), "started": started}
        _record(sweep, point, state="running", **info)
        LOG.info("point %d (%s) %s: %s", point.index, point.label(),
                 "restarts from its checkpoint" if restart else "starts", point.run_id)
        with open(log, "a") as fh:
            fh.write(f"=== {time.strftime('%Y-%m-%d %H:%M:%S')} attempt {info['attempt']} on "
                     f"{info['host']}: {' '.join(cmd)}\n")
            fh.flush()
            proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, pass_fds=_fds(lock))
            if children is not None:
                children.add(proc)
            try:
                exit_code = proc.wait()
            finally:
                if children is not None:
                    children.discard(proc)
        ended = time.time()
        _record(sweep, point, state="finished", exit_code=exit_code, ended=ended,
                wall_time_s=ended - started, **info)
        result, message = "done", ""
        if exit_code < 0:  # a signal ended the run (the task's own SIGTERM handler, or a kill)
            result, message = "interrupted", f"killed by signal {-exit_code}, see {log}"
        elif exit_code != 0:
            result, message = "failed", f"exit {exit_code}, see {log}"
        else:  # exit 0: the run may still have stopped early, or not written its summary
            after = point_state(sweep, point, probe_lock=False)
            if after.state in ("stopped", "interrupted", "failed"):
                result, message = after.state, after.detail
        return Outcome(point.index, point.run_id, result, exit_code, ended - started, restart,
                       message)
    finally:
        lock.release()


def _fds(lock: PointLock) -> tuple[int, ...]:
    return (lock.fd,) if lock.fd is not None else ()


def _slurm_job() -> str | None:
    job, task = os.environ.get("SLURM_ARRAY_JOB_ID"), os.environ.get("SLURM_ARRAY_TASK_ID")
    if job and task:
        return f"{job}_{task}"
    return os.environ.get("SLURM_JOB_ID")


def run_points(sweep: Sweep, indices: list[int], jobs: int = 1, force: bool = False,
               python: str | None = None) -> list[Outcome]:
    """Run the points `indices` with up to `jobs` at a time; one failure does not stop others.

    SIGINT/SIGTERM stop the running points and start no more (see `stop_children_on_signals`).
    """
    children = Children()
    outcomes: list[Outcome] = []
    points = [sweep.points[i] for i in indices]
    with stop_children_on_signals(children), \
            ThreadPoolExecutor(max_workers=max(1, jobs), thread_name_prefix="sweep") as pool:
        futures = {pool.submit(execute_point, sweep, p, force, children, python): p
                   for p in points}
        for future in as_completed(futures):
            point = futures[future]
            try:
                outcome = future.result()
            except Exception as exc:  # a bug or an OS error in one point must not hide the rest
                outcome = Outcome(point.index, point.run_id, "failed", 1, 0.0,
                                  message=f"{type(exc).__name__}: {exc}")
            LOG.info("point %d %s%s", outcome.index, outcome.result,
                     f" ({outcome.message})" if outcome.message else
                     f" in {outcome.seconds:.1f} s")
            outcomes.append(outcome)
    return sorted(outcomes, key=lambda o: o.index)
