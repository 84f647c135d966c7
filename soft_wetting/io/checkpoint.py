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
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from soft_wetting.errors import SolverError


def _write_group(group: h5py.Group, state: dict[str, Any]) -> None:
    for key, value in state.items():
        if isinstance(value, dict):
            _write_group(group.create_group(key), value)
        elif value is None:
            group.attrs[key] = "__none__"
        elif isinstance(value, (int, float, str, bool, np.integer, np.floating)):
            group.attrs[key] = value
        else:
            group.create_dataset(key, data=np.asarray(value))


def _read_group(group: h5py.Group) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in group.attrs.items():
        if isinstance(value, str) and value == "__none__":
            out[key] = None
        elif isinstance(value, np.generic):
            out[key] = value.item()
        else:
            out[key] = value
    for key, item in group.items():
        out[key] = _read_group(item) if isinstance(item, h5py.Group) else item[()]
    return out


class Checkpointer:
    def __init__(self, directory: str | Path, comm, keep: int = 2):
        self.directory = Path(directory)
        self.comm = comm
        self.keep = max(1, keep)

    def save(self, step: int, time: float, state: dict[str, Any]) -> Path:
        """Write this rank's `state` for `step`; collective."""
        folder = self.directory / f"step_{step:08d}"
        if self.comm.rank == 0:
            folder.mkdir(parents=True, exist_ok=True)
        self.comm.barrier()
        path = folder / f"rank_{self.comm.rank}.h5"
        tmp = folder / f".rank_{self.comm.rank}.h5.tmp"
        with h5py.File(tmp, "w") as fh:
            fh.attrs["step"] = step
            fh.attrs["time"] = time
            fh.attrs["ranks"] = self.comm.size
            _write_group(fh, state)
        os.replace(tmp, path)
        self.comm.barrier()
        if self.comm.rank == 0:
            latest = {"step": step, "time": time, "ranks": self.comm.size, "folder": folder.name}
            tmp_json = self.directory / ".latest.json.tmp"
            tmp_json.write_text(json.dumps(latest))
            os.replace(tmp_json, self.directory / "latest.json")
            steps = sorted(p for p in self.directory.glob("step_*") if p.is_dir())
            for old in steps[: -self.keep]:
                shutil.rmtree(old, ignore_errors=True)
        self.comm.barrier()
        return folder

    def latest(self) -> dict | None:
        path = self.directory / "latest.json"
        if not path.exists():
            return None
        return json.loads(path.read_text())

    def load(self) -> tuple[int, float, dict[str, Any]]:
        """Read the newest complete checkpoint of this rank; collective."""
        info = self.latest()
        if info is None:
            raise SolverError(f"no checkpoint in {self.directory} to restart from")
        if info["ranks"] != self.comm.size:
            raise SolverError(f"checkpoint {self.directory / info['folder']} was written by "
                              f"{info['ranks']} ranks; restart with mpiexec -n {info['ranks']} "
                              f"(this run has {self.comm.size})")
        path = self.directory / info["folder"] / f"rank_{self.comm.rank}.h5"
        with h5py.File(path, "r") as fh:
            state = _read_group(fh)
        step = int(state.pop("step"))
        time = float(state.pop("time"))
        state.pop("ranks")
        return step, time, state
