"""The run directory: OUT/<run_id>/{scene.toml, versions.json, log.txt, metrics.csv, summary.json,
fields/, checkpoint/, figures/, timings.json}.

Rank 0 writes the text files; every file that a crash could leave half-written is written to a
temporary name and renamed (atomic on POSIX), and metrics rows are flushed as they come, so a
killed run keeps everything up to its last step.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import platform
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

from soft_wetting.config.loader import scene_to_dict, scene_to_toml
from soft_wetting.config.schema import Scene
from soft_wetting.errors import SceneError, SoftWettingError, SolverError
from soft_wetting.parallel import collective, describe, is_collective, on_root
from soft_wetting.reporting import LOG


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write `text` to `path` via a temporary file and a rename: never a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # on a full disk: no orphan holding blocks
        raise


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if hasattr(obj, "item"):
        return obj.item()
    return str(obj)


def _finite(obj: Any) -> Any:
    """JSON has no inf/nan: write them as strings rather than produce invalid JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def atomic_write_json(path: str | Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(_finite(data), indent=2, default=_json_default) + "\n")


def read_metrics(path: Path) -> list[dict[str, float]]:
    """The rows of a metrics CSV as floats (NaN where a cell is empty or not a number)."""
    with open(path) as fh:
        out = []
        for r in csv.DictReader(fh):
            row = {}
            for k, v in r.items():
                try:
                    row[k] = float(v)
                except (TypeError, ValueError):
                    row[k] = math.nan
            out.append(row)
        return out


def run_id_for(scene: Scene) -> str:
    """A short hash of the resolved scene (without the output section): same physics, same id.

    Only the entries that differ from the schema's defaults enter it, so that a key added to the
    schema at its default value (a new option, off by default) leaves every earlier run id, and
    with it every finished sweep point, as it was; changing a default changes them, as it should.
    """
    return f"{scene.name}-{physics_digest(scene_to_dict(scene), scene_to_dict(Scene()))}"


def physics_digest(resolved: dict, defaults: dict) -> str:
    """8 hex digits of the entries of `resolved` (a `scene_to_dict`) not equal to `defaults`'."""
    physics: dict[str, Any] = {}
    for key, value in resolved.items():
        if key == "output":
            continue
        base = defaults.get(key)
        if isinstance(value, dict) and isinstance(base, dict):
            changed = {k: v for k, v in value.items() if k not in base or base[k] != v}
            if changed:
                physics[key] = changed
        elif value != base:
            physics[key] = value
    body = json.dumps(physics, sort_keys=True, default=str)
    return hashlib.sha1(body.encode()).hexdigest()[:8]


def library_versions() -> dict[str, str]:
    """Versions of the stack, for reproducibility; dolfinx/PETSc only if importable."""
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for dist in ("soft_wetting", "dolfinx-solver-real", "fenics-dolfinx", "fenics-basix",
                 "fenics-ffcx", "fenics-ufl", "petsc4py", "mpi4py", "gmsh", "numpy", "scipy",
                 "h5py", "meshio", "matplotlib"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    try:
        import soft_wetting._petsc  # noqa: F401

        import dolfinx
        from petsc4py import PETSc

        out["dolfinx"] = dolfinx.__version__
        out["petsc"] = ".".join(map(str, PETSc.Sys.getVersion()))
    except ImportError:
        pass
    try:
        from mpi4py import MPI

        out["mpi"] = MPI.Get_library_version().splitlines()[0].strip()
    except ImportError:
        pass
    return out


class MetricsWriter:
    """Append one CSV row per step; the header is fixed by the first row; flushed every row.

    With `comm`, every append is collective (one small allreduce per step): a row that rank 0
    cannot write (a resumed header that does not match, a full disk) stops every rank alike.
    """

    def __init__(self, path: Path, active: bool, resume: bool = False, comm=None):
        self.path = path
        self.active = active
        self.comm = comm
        self._fh = None
        self._writer: csv.DictWriter | None = None
        self._columns: list[str] | None = None
        self._resumed = False
        with collective(comm, f"reading the header of {path}"):
            if active and resume and path.exists():
                with open(path) as fh:
                    header = fh.readline().strip()
                if header:
                    self._columns = header.split(",")
                    self._resumed = True
                    self._fh = open(path, "a", newline="")
                    self._writer = csv.DictWriter(self._fh, self._columns, extrasaction="raise")

    def append(self, row: dict[str, Any]) -> None:
        with collective(self.comm, f"appending a row to {self.path}"):
            if self.active:
                self._append(row)

    def _append(self, row: dict[str, Any]) -> None:
        if self._writer is None:
            self._columns = list(row)
            self._fh = open(self.path, "w", newline="")
            self._writer = csv.DictWriter(self._fh, self._columns, extrasaction="raise")
            self._writer.writeheader()
        missing = [c for c in self._columns if c not in row]
        extra = [c for c in row if c not in self._columns]
        if (missing or extra) and not self._resumed:
            raise SolverError(f"{self.path}: a metrics row lacks columns {missing} or has "
                              f"unknown ones {extra} (the first row fixed the header)")
        if missing or extra:
            raise SolverError(
                f"{self.path}: its header does not match this run's metrics (missing "
                f"{missing or 'none'}, unknown {extra or 'none'}): was the scene or the code "
                "changed before the restart? Move metrics.csv aside to restart, or run afresh")
        self._writer.writerow({k: _fmt(v) for k, v in row.items()})
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return repr(v)
    return v


class _RankFilter(logging.Filter):
    def __init__(self, rank: int):
        super().__init__()
        self.rank = rank

    def filter(self, record: logging.LogRecord) -> bool:
        return self.rank == 0


class RunDirectory:
    """Owns the folder of one run. Create it with `RunDirectory.create(scene, comm)`.

    Every method that rank 0 alone does work in is collective (`soft_wetting.parallel`): call it
    on every rank, and a failure on any rank raises the same error on all of them.
    """

    def __init__(self, path: Path, scene: Scene, rank: int, comm=None):
        self.path = path
        self.scene = scene
        self.rank = rank
        self.comm = comm
        self.is_root = rank == 0
        self.fields_dir = path / "fields"
        self.checkpoint_dir = path / "checkpoint"
        self.figures_dir = path / "figures"
        self.started = time.perf_counter()
        self._writers: list[MetricsWriter] = []
        self._log_handler: logging.Handler | None = None
        self.failure_written = False

    @classmethod
    def create(cls, scene: Scene, comm=None, root: str | Path | None = None,
               resume: bool = False) -> RunDirectory:
        rank = comm.rank if comm is not None else 0
        parent = Path(root) if root is not None else Path(scene.output.directory)
        run_id = scene.output.run_id or run_id_for(scene)
        rd = cls(parent / run_id, scene, rank, comm)
        with collective(comm, f"creating the run directory {rd.path}", SceneError):
            if rd.is_root:
                rd._make_folders(parent)
                atomic_write_text(rd.path / "scene.toml", scene_to_toml(scene))
                atomic_write_json(rd.path / "versions.json", library_versions())
        with collective(comm, f"opening {rd.path / 'log.txt'}", SceneError):
            rd._attach_log(resume)
        return rd

    def _make_folders(self, parent: Path) -> None:
        """mkdir the run's folders; a path in the way is named, with the key that chose it."""
        key = ("output.directory" if not self.scene.output.run_id
               else "output.directory / output.run_id")
        for d in (self.path, self.fields_dir, self.checkpoint_dir, self.figures_dir):
            blocker = next((p for p in (d, *d.parents) if p.exists() and not p.is_dir()), None)
            if blocker is not None:
                raise SceneError(f"{key} = '{parent}': {blocker} is a file, not a folder; "
                                 "choose another output.directory or remove the file")
            try:
                d.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise SceneError(f"{key} = '{parent}': cannot create {d}: "
                                 f"{exc.strerror or exc}") from exc

    def _attach_log(self, resume: bool) -> None:
        if not self.is_root:
            return
        handler = logging.FileHandler(self.path / "log.txt", mode="a" if resume else "w")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        handler.addFilter(_RankFilter(self.rank))
        LOG.addHandler(handler)
        if LOG.level == logging.NOTSET or LOG.level > logging.INFO:
            LOG.setLevel(logging.INFO)
        self._log_handler = handler

    def metrics(self, name: str = "metrics.csv", resume: bool = False) -> MetricsWriter:
        writer = MetricsWriter(self.path / name, self.is_root, resume, self.comm)
        self._writers.append(writer)
        return writer

    def write_summary(self, summary: dict[str, Any], name: str = "summary.json") -> None:
        """Rank 0 writes `name`; collective."""
        with collective(self.comm, f"writing {self.path / name}"):
            if self.is_root:
                data = dict(summary)
                data.setdefault("wall_time_s", time.perf_counter() - self.started)
                atomic_write_json(self.path / name, data)

    def write_json(self, name: str, data: Any) -> None:
        """Rank 0 writes `name`; collective."""
        with collective(self.comm, f"writing {self.path / name}"):
            if self.is_root:
                atomic_write_json(self.path / name, data)

    def draw(self, draw: Any, *args: Any) -> str | None:
        """`draw(*args)` on rank 0; collective. Figures are a by-product of a finished run, so
        a failure is logged and returned as "not drawn: <cause>" (for the summary), not raised.
        """
        try:
            with collective(self.comm, f"drawing {getattr(draw, '__name__', 'figures')}"):
                if self.is_root:
                    draw(*args)
        except SoftWettingError as exc:
            LOG.warning("figures not drawn: %s", exc)
            return f"not drawn: {exc}"
        return None

    def write_failure(self, exc: BaseException, summary: dict[str, Any] | None = None) -> None:
        """summary.json of a failed run: status "failed", the cause and the last checkpoint.

        Not collective, so that it also works when only this rank failed and the others are
        stuck: an error every rank raised alike (`parallel.collective`) is written by rank 0,
        any other by each rank that has it (the same file, each write atomic).
        """
        self.failure_written = True
        if is_collective(exc) and not self.is_root:
            return
        name, message = describe(exc, "the run")
        cause = f"{name or type(exc).__name__}: {message}"
        data = {**(summary or {}), "status": "failed", "cause": cause, "message": message,
                "checkpoint": last_checkpoint(self.checkpoint_dir)}
        if not is_collective(exc) and self.comm is not None and self.comm.size > 1:
            data["failed_rank"] = self.rank
        data.setdefault("wall_time_s", time.perf_counter() - self.started)
        try:
            atomic_write_json(self.path / "summary.json", data)
        except OSError as write_error:
            LOG.error("could not write the failed run's summary.json: %s", write_error)

    def stop_requested(self) -> bool:
        """A file named STOP in the run directory asks the run to end cleanly; collective."""
        return bool(on_root(self.comm, (self.path / "STOP").exists,
                            f"looking for {self.path / 'STOP'}"))

    def close(self) -> None:
        for w in self._writers:
            w.close()
        if self._log_handler is not None:
            LOG.removeHandler(self._log_handler)
            self._log_handler.close()
            self._log_handler = None


def last_checkpoint(directory: Path) -> dict[str, Any] | None:
    """{step, t_over_tau, folder} of checkpoint/latest.json, or None (missing or unreadable)."""
    try:
        info = json.loads((Path(directory) / "latest.json").read_text())
        return {"step": int(info["step"]), "t_over_tau": float(info["time"]),
                "folder": str(Path(directory) / info["folder"])}
    except (OSError, ValueError, KeyError, TypeError):
        return None
