"""The state of each sweep point, read from what its run left behind.

A point is `running` while its lock file is held (an flock, so a killed task releases it), `done`
once its run directory has a final summary.json, `stopped` when the summary says the run ended on
its wall-time limit or a STOP file (it continues from its checkpoint), `failed` when the last task
exited non-zero or vanished, and `pending` when nothing is there yet. The sweep's own records live
in <root>/tasks/<index>.json.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from soft_wetting.sweep.spec import Point, Sweep

STATES = ("pending", "running", "done", "stopped", "failed")
# summary.json "status" values of the shared time loop (io.timeloop: every driver): a final one
# means done, an unfinished one means the run ended early with a checkpoint (wall-time limit, STOP
# file, SIGTERM from Slurm or a user) and continues from it; any other value ("failed", or one this
# code does not know) counts as failed.
FINAL_STATUSES = ("end_time", "steady", "settled")
UNFINISHED_STATUSES = ("wall_time_limit", "stop_file", "terminated", "stopped")
TIME_KEYS = ("t_over_tau", "t_end_over_tau", "final_t_over_tau")
LOCK_WAIT_S = 2.0  # how long a starting task waits for a point's lock before calling it busy


class PointBusy(Exception):
    """Another task holds the point's lock."""


def record_path(sweep: Sweep, point: Point) -> Path:
    return sweep.tasks_dir / f"{point.index}.json"


def lock_path(sweep: Sweep, point: Point) -> Path:
    return sweep.tasks_dir / f"{point.index}.lock"


def log_path(sweep: Sweep, point: Point) -> Path:
    return sweep.logs_dir / f"point_{point.index}.log"


def read_json(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _locking_unsupported(exc: OSError) -> bool:
    return exc.errno in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS)


class PointLock:
    """An exclusive flock on tasks/<index>.lock, held while the point runs.

    The file descriptor is inherited by the point's process (`fd`), so the lock lasts as long as
    either the task or its run lives. Acquiring retries for `wait` seconds, so a `status` probe
    that holds the lock for an instant does not make a starting task give up.
    """

    def __init__(self, path: Path, wait: float | None = None):
        self.path = path
        self.wait = LOCK_WAIT_S if wait is None else wait
        self.fd: int | None = None

    def acquire(self) -> PointLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + self.wait
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    os.close(fd)
                    raise PointBusy(str(self.path)) from None
                time.sleep(0.05)
            except OSError as exc:
                if _locking_unsupported(exc):
                    break  # a file system without locks: run unguarded
                os.close(fd)
                raise
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def __enter__(self) -> PointLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def is_locked(path: Path) -> bool:
    """True if some process holds the point's lock (probes with a shared, non-blocking flock)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        os.close(fd)
    return False


@dataclass(frozen=True)
class PointState:
    """What `status` shows for one point; `restartable`: a checkpoint to continue from."""

    state: str
    detail: str
    restartable: bool
    summary: dict[str, Any] | None
    record: dict[str, Any] | None


def checkpoint_info(run_dir: Path) -> dict[str, Any] | None:
    """The run's latest complete checkpoint (checkpoint/latest.json), if any."""
    return read_json(run_dir / "checkpoint" / "latest.json")


def _summary_time(summary: dict[str, Any]) -> Any:
    return next((summary[k] for k in TIME_KEYS if k in summary), "?")


def point_state(sweep: Sweep, point: Point, probe_lock: bool = True) -> PointState:
    """Classify a point from its lock, task record, summary.json, checkpoint and log.

    `probe_lock=False` is for the task that holds the lock itself.
    """
    record = read_json(record_path(sweep, point))
    if record is not None and record.get("run_id") != point.run_id:
        record = None  # the record of another scene at this index (the sweep was edited)
    run_dir = sweep.run_dir(point)
    uses_run_dir = sweep.run.command == "run"
    summary = read_json(run_dir / "summary.json") if uses_run_dir else None
    checkpoint = checkpoint_info(run_dir) if uses_run_dir else None
    restartable = checkpoint is not None
    if probe_lock and is_locked(lock_path(sweep, point)):
        host = (record or {}).get("host", "?")
        return PointState("running", f"on {host}", restartable, summary, record)
    summary_mtime = _mtime(run_dir / "summary.json") if summary is not None else None
    if record and record.get("state") == "finished" and record.get("exit_code") != 0:
        newer_summary = summary_mtime is not None and summary_mtime > record.get("ended", 0.0)
        if not newer_summary:
            detail = f"exit {record.get('exit_code')}"
            if restartable:
                detail += f", checkpoint at step {checkpoint.get('step')}"
            return PointState("failed", detail, restartable, summary, record)
    if summary is not None:
        status = summary.get("status", "")
        if status in FINAL_STATUSES or status == "":
            return PointState("done", str(status), restartable, summary, record)
        if status in UNFINISHED_STATUSES:
            return PointState("stopped", f"{status} at t = {_summary_time(summary)} τ",
                              restartable, summary, record)
        message = str(summary.get("message", ""))[:120]
        return PointState("failed", f"summary status '{status}'" + (f": {message}" if message
                                                                    else ""),
                          restartable, summary, record)
    if record and record.get("state") == "running":
        detail = "interrupted (the task vanished without finishing: killed or out of time?)"
        if restartable:
            detail += f", checkpoint at step {checkpoint.get('step')}"
        return PointState("failed", detail, restartable, summary, record)
    if record and record.get("state") == "finished" and not uses_run_dir:
        return PointState("done", "validated", False, None, record)
    if restartable:
        return PointState("failed", f"interrupted, checkpoint at step {checkpoint.get('step')}",
                          True, None, record)
    if uses_run_dir and (run_dir / "log.txt").exists():
        return PointState("failed", "run directory without summary.json, not running under "
                          "this sweep", False, None, record)
    if record and record.get("state") == "finished":
        return PointState("failed", "exit 0 but no summary.json", False, None, record)
    return PointState("pending", "", False, None, record)


def _mtime(path: Path) -> float | None:
    try:
        return path.stat().st_mtime
    except OSError:
        return None
