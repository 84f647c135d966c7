"""The state of each sweep point, read from what its run left behind.

A point is `running` while its lock file is held (an flock, so a killed task releases it), `done`
once its run directory has a final summary.json, `stopped` when the summary says the run ended on
purpose early (its wall-time limit or a STOP file), `interrupted` when something outside the run
ended it (SIGTERM from `scancel` or Slurm's time limit, a kill, a lost node: the task vanished)
— both continue from the checkpoint — `failed` when the run itself failed (a non-zero exit, with
the cause: the last error line of its log), and `pending` when it never started. The sweep's own
records live in <root>/tasks/<index>.json.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from soft_wetting.sweep.spec import Point, Sweep

STATES = ("pending", "running", "done", "stopped", "interrupted", "failed")
# summary.json "status" values of the shared time loop (io.timeloop: every driver): a final one
# means done, an unfinished one means the run ended early with a checkpoint (wall-time limit, STOP
# file, SIGTERM from Slurm or a user) and continues from it; any other value ("failed", or one this
# code does not know) counts as failed.
FINAL_STATUSES = ("end_time", "steady", "settled")
UNFINISHED_STATUSES = ("wall_time_limit", "stop_file", "stopped")
INTERRUPTED_STATUSES = ("terminated",)  # SIGTERM: scancel, Slurm's time limit, a node going down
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
    at_step = f", checkpoint at step {checkpoint.get('step')}" if restartable else ""

    def state(name: str, detail: str) -> PointState:
        return PointState(name, detail, restartable, summary, record)

    if probe_lock and is_locked(lock_path(sweep, point)):
        return state("running", f"on {(record or {}).get('host', '?')}")
    summary_mtime = _mtime(run_dir / "summary.json") if summary is not None else None
    if record and record.get("state") == "finished" and record.get("exit_code") != 0:
        newer_summary = summary_mtime is not None and summary_mtime > record.get("ended", 0.0)
        if not newer_summary:
            code = record.get("exit_code")
            if isinstance(code, int) and code < 0:  # the run's process died of a signal
                return state("interrupted", f"killed by signal {-code}{at_step}")
            cause = last_error(log_path(sweep, point))
            return state("failed", f"exit {code}" + (f": {cause}" if cause else "") + at_step)
    if summary is not None:
        status = summary.get("status", "")
        if status in FINAL_STATUSES or status == "":
            return state("done", str(status))
        if status in INTERRUPTED_STATUSES:
            return state("interrupted", f"{status} at t = {_summary_time(summary)} τ{at_step}")
        if status in UNFINISHED_STATUSES:
            return state("stopped", f"{status} at t = {_summary_time(summary)} τ")
        message = str(summary.get("message", ""))[:120]
        return state("failed", f"summary status '{status}'" + (f": {message}" if message else ""))
    if record and record.get("state") == "running":
        return state("interrupted", "the task vanished without finishing (killed, node lost or "
                     f"out of time){at_step}")
    if record and record.get("state") == "finished" and not uses_run_dir:
        return state("done", "validated")
    if restartable:
        return state("interrupted", f"no summary.json{at_step}")
    if uses_run_dir and (run_dir / "log.txt").exists():
        return state("failed", "run directory without summary.json, not running under this "
                     "sweep")
    if record and record.get("state") == "finished":
        return state("failed", "exit 0 but no summary.json")
    return state("pending", "never started")


# the CLI's one-line errors ("error: ...", "scene error: ...", "[rank 1] unexpected error: ..."),
# the last line of a Python traceback ("OSError: ...") and the C library's message for a full disk
ERROR_LINE = re.compile(r"^(\[rank \d+\] )?(\w+ )?error: |^\w*(Error|Exception): |No space left")


def last_error(log: Path, tail_bytes: int = 20000) -> str:
    """The last line of a point's log that reports an error (the CLI prints each error as one
    line); if longer than 300 characters, the 300 from "No space left" on, or else its last 300
    (the cause ends it); "" if there is none or the log is unreadable."""
    try:
        with open(log, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - tail_bytes))
            lines = fh.read().decode(errors="replace").splitlines()
    except OSError:
        return ""
    for line in reversed(lines):
        if ERROR_LINE.search(line):
            line = line.strip()
            if len(line) <= 300:
                return line
            at = line.find("No space left")
            return "…" + (line[at:at + 300] if at >= 0 else line[-300:])
    return ""


def _mtime(path: Path) -> float | None:
    try:
        return path.stat().st_mtime
    except OSError:
        return None
