"""Checkpoints: every rank's state as nested dicts of numpy arrays, written atomically.

Layout: `checkpoint/step_<n>/rank_<r>.h5` (one HDF5 file per rank, written to a temporary name and
renamed) and `checkpoint/latest.json`, which rank 0 rewrites only after every rank has finished its
file, so a run killed mid-write restarts from the previous complete checkpoint. Older checkpoints
beyond `keep` are deleted. A restart needs the same number of ranks (the state is the ranks' own
dof arrays); a different count is refused with a clear message.
"""

from __future__ import annotations

import json
import os
import shutil
import time as _time
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from soft_wetting.errors import SolverError
from soft_wetting.parallel import collective, on_root


def write_state(group: h5py.Group, state: dict[str, Any]) -> None:
    """Write a nested dict of arrays and scalars into an HDF5 group (sub-dicts become groups)."""
    for key, value in state.items():
        if isinstance(value, dict):
            write_state(group.create_group(key), value)
        elif value is None:
            group.attrs[key] = "__none__"
        elif isinstance(value, (int, float, str, bool, np.integer, np.floating)):
            group.attrs[key] = value
        else:
            group.create_dataset(key, data=np.asarray(value))


def read_state(group: h5py.Group) -> dict[str, Any]:
    """The nested dict that `write_state` wrote."""
    out: dict[str, Any] = {}
    for key, value in group.attrs.items():
        if isinstance(value, str) and value == "__none__":
            out[key] = None
        elif isinstance(value, np.generic):
            out[key] = value.item()
        else:
            out[key] = value
    for key, item in group.items():
        out[key] = read_state(item) if isinstance(item, h5py.Group) else item[()]
    return out


SPACE_MARGIN_BYTES = 1 << 20  # HDF5's metadata and the run's other small files


def _state_bytes(state: dict[str, Any]) -> int:
    return sum(_state_bytes(v) if isinstance(v, dict) else np.asarray(v).nbytes
               for v in state.values() if v is not None)


def _check_space(folder: Path, state: dict[str, Any]) -> None:
    """Refuse a checkpoint that the file system cannot hold, before HDF5 writes it: HDF5 on a
    full disk may crash the process (a segfault) instead of raising, and the run's error report
    and the sweep's task record still need a little room."""
    stats = os.statvfs(folder)
    blocks = stats.f_bfree if os.geteuid() == 0 else stats.f_bavail  # root may use the reserve
    free, needed = blocks * stats.f_frsize, _state_bytes(state) + SPACE_MARGIN_BYTES
    if free < needed:
        raise SolverError(f"No space left on device for the checkpoint in {folder}: it needs "
                          f"about {needed} bytes, {free} are free there; free some space and "
                          "restart (an earlier checkpoint, if any, is intact)")


PAUSE_ENV = "SOFT_WETTING_TEST_CHECKPOINT_PAUSE"


def _test_pause(step: int) -> None:
    """A test hook: with SOFT_WETTING_TEST_CHECKPOINT_PAUSE="STEP:SECONDS", the write of step
    STEP sleeps SECONDS between its temporary file and the rename, so that a test can kill the
    run in the middle of a checkpoint (tests/regression/test_slurm.py). Unset: nothing."""
    value = os.environ.get(PAUSE_ENV)
    if not value:
        return
    try:
        at, seconds = (float(x) for x in value.split(":"))
    except ValueError:
        raise SolverError(f"{PAUSE_ENV} = {value!r}: allowed 'STEP:SECONDS' (a test hook)") \
            from None
    if step == at:
        _time.sleep(seconds)


class Checkpointer:
    """Collective checkpoints of every rank's state (see the module docstring for the layout).

    Every step that one rank does while the others wait (rank 0's folder and latest.json, each
    rank's file) is wrapped in `parallel.collective`: a failure on any rank raises the same
    error on all ranks, naming the file, what is wrong with it and what the user can do.
    """

    def __init__(self, directory: str | Path, comm, keep: int = 2):
        self.directory = Path(directory)
        self.comm = comm
        self.keep = max(1, keep)

    def save(self, step: int, time: float, state: dict[str, Any]) -> Path:
        """Write this rank's `state` for `step`; collective."""
        folder = self.directory / f"step_{step:08d}"
        with collective(self.comm, f"creating the checkpoint folder {folder}"):
            if self.comm.rank == 0:
                folder.mkdir(parents=True, exist_ok=True)
        path = folder / f"rank_{self.comm.rank}.h5"
        tmp = folder / f".rank_{self.comm.rank}.h5.tmp"
        with collective(self.comm, f"writing the checkpoint file {path}"):
            _check_space(folder, state)
            try:
                with h5py.File(tmp, "w") as fh:
                    fh.attrs["step"] = step
                    fh.attrs["time"] = time
                    fh.attrs["ranks"] = self.comm.size
                    write_state(fh, state)
                _test_pause(step)
                os.replace(tmp, path)
            except BaseException:
                tmp.unlink(missing_ok=True)  # on a full disk: the space back, for the error report
                raise
        with collective(self.comm, f"writing {self.directory / 'latest.json'}"):
            if self.comm.rank == 0:
                latest = {"step": step, "time": time, "ranks": self.comm.size,
                          "folder": folder.name}
                tmp_json = self.directory / ".latest.json.tmp"
                tmp_json.write_text(json.dumps(latest))
                os.replace(tmp_json, self.directory / "latest.json")
                steps = sorted(p for p in self.directory.glob("step_*") if p.is_dir())
                for old in steps[: -self.keep]:
                    shutil.rmtree(old, ignore_errors=True)
        return folder

    def latest(self) -> dict | None:
        """latest.json read on rank 0 and checked, the same dict on every rank (None if absent).

        Collective; a latest.json that is not the one `save` writes is an error naming it.
        """
        return on_root(self.comm, self._read_latest,
                       f"reading {self.directory / 'latest.json'}")

    def _read_latest(self) -> dict | None:
        path = self.directory / "latest.json"
        if not path.exists():
            return None
        try:
            info = json.loads(path.read_text())
            info = {"step": int(info["step"]), "time": float(info["time"]),
                    "ranks": int(info["ranks"]), "folder": str(info["folder"])}
        except (ValueError, KeyError, TypeError) as exc:
            raise SolverError(f"{path} is damaged ({type(exc).__name__}: {exc}); "
                              f"{self._advice()}") from None
        return info

    def _advice(self) -> str:
        """What a user can do about a damaged checkpoint: the complete ones left, or run afresh."""
        steps = sorted(p.name for p in self.directory.glob("step_*") if p.is_dir())
        older = (f"point latest.json at an older complete folder ({', '.join(steps)}) or "
                 if steps else "")
        return f"{older}run afresh without --restart"

    def load(self) -> tuple[int, float, dict[str, Any]]:
        """Read the newest complete checkpoint of this rank; collective."""
        info = self.latest()
        if info is None:
            raise SolverError(f"no checkpoint in {self.directory} to restart from")
        if info["ranks"] != self.comm.size:
            raise SolverError(f"checkpoint {self.directory / info['folder']} was written by "
                              f"{info['ranks']} ranks; restart with mpiexec -n {info['ranks']} "
                              f"(this run has {self.comm.size})")
        folder = self.directory / info["folder"]
        path = folder / f"rank_{self.comm.rank}.h5"
        with collective(self.comm, f"reading the checkpoint file {path}"):
            state = self._read_rank_file(folder, path, info)
        step = int(state.pop("step"))
        time = float(state.pop("time"))
        state.pop("ranks")
        return step, time, state

    def _read_rank_file(self, folder: Path, path: Path, info: dict) -> dict[str, Any]:
        if not folder.is_dir():
            raise SolverError(f"checkpoint folder {folder} named by latest.json is missing; "
                              f"{self._advice()}")
        if not path.is_file():
            raise SolverError(f"checkpoint file {path} of rank {self.comm.rank} is missing; "
                              f"{self._advice()}")
        try:
            with h5py.File(path, "r") as fh:
                state = read_state(fh)
            if int(state["step"]) != info["step"]:
                raise ValueError(f"it holds step {state['step']}, latest.json says "
                                 f"{info['step']}")
        except (OSError, ValueError, KeyError) as exc:
            text = " ".join(str(exc).split())
            raise SolverError(f"checkpoint file {path} of rank {self.comm.rank} is damaged "
                              f"({text}); {self._advice()}") from None
        return state
