"""Test habits for serial and `mpiexec -n 2` runs (after dolfinx's own conftest).

- `mpi_tmp_path`: one temporary folder shared by all ranks (rank 0 makes it, broadcasts the path).
- After each test: garbage collection (PETSc objects are freed collectively) and a barrier, so
  one rank cannot run ahead into the next test while another still holds MPI resources.
- Tests marked `serial` are skipped when more than one rank runs.
"""

from __future__ import annotations

import gc
import os
import shutil
import tempfile
import time
from pathlib import Path

import pytest


def _world():
    try:
        import soft_wetting._petsc  # noqa: F401  (the wheel must load MPI first)
    except ImportError:
        pass
    from mpi4py import MPI

    return MPI.COMM_WORLD


RANK_BASETEMP: dict = {}  # config -> the per-rank temporary root made under MPI
STALE_JIT_SOURCE_S = 600  # a compile in progress is seconds old; one this old was killed


def _remove_stale_jit_sources() -> None:
    """A process killed while FFCx compiled a form leaves `<module>.c` without `<module>.c.cached`;
    every later run then waits for it and fails with "JIT compilation timed out". Remove such
    sources (older than any compile in progress) from dolfinx's cache before the tests start."""
    cache = Path(os.getenv("XDG_CACHE_HOME", Path.home() / ".cache")) / "fenics"
    now = time.time()
    for source in cache.glob("*.c"):
        try:
            if (not source.with_suffix(".c.cached").exists()
                    and now - source.stat().st_mtime > STALE_JIT_SOURCE_S):
                source.unlink()
        except OSError:
            pass


def pytest_configure(config):
    """Under MPI each rank gets its own pytest temporary root (they would race cleaning one)."""
    world = _world()
    if world.rank == 0:
        _remove_stale_jit_sources()
    if world.size > 1 and not config.option.basetemp:
        config.option.basetemp = tempfile.mkdtemp(prefix=f"pytest-rank{world.rank}-")
        RANK_BASETEMP[config] = config.option.basetemp


def pytest_unconfigure(config):
    path = RANK_BASETEMP.pop(config, None)
    if path:
        shutil.rmtree(path, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    if _world().size > 1:
        skip = pytest.mark.skip(reason="serial test: runs without mpiexec")
        for item in items:
            if "serial" in item.keywords:
                item.add_marker(skip)


@pytest.fixture(autouse=True)
def _collective_teardown():
    yield
    gc.collect()
    _world().barrier()


@pytest.fixture
def comm():
    return _world()


@pytest.fixture
def mpi_tmp_path(request):
    """A temporary directory visible to (and the same on) every rank; removed afterwards."""
    world = _world()
    path = None
    if world.rank == 0:
        base = os.environ.get("SW_TEST_TMP")
        path = tempfile.mkdtemp(prefix=f"sw-{request.node.name[:40]}-", dir=base)
    path = world.bcast(path, root=0)
    yield Path(path)
    world.barrier()
    if world.rank == 0:
        shutil.rmtree(path, ignore_errors=True)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return Path(__file__).resolve().parent.parent
