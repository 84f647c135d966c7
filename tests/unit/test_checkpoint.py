"""Checkpoints round-trip nested state, keep only the newest, and refuse a wrong rank count."""

import numpy as np
import pytest

from soft_wetting.errors import SolverError
from soft_wetting.io.checkpoint import Checkpointer


def test_roundtrip_keep_and_latest(mpi_tmp_path, comm):
    ck = Checkpointer(mpi_tmp_path / "checkpoint", comm, keep=2)
    rng = np.random.default_rng(comm.rank)
    states = []
    for step in (10, 20, 30):
        state = {"solid": {"d": rng.normal(size=7 + comm.rank), "dt": 0.01 * step},
                 "coupler": {"V": rng.normal(size=(5, 3)), "omega": None}, "label": "ok"}
        ck.save(step, 0.1 * step, state)
        states.append(state)
    step, time, got = ck.load()
    assert (step, time) == (30, pytest.approx(3.0))
    assert np.array_equal(got["solid"]["d"], states[-1]["solid"]["d"])
    assert got["solid"]["dt"] == pytest.approx(0.3)
    assert np.array_equal(got["coupler"]["V"], states[-1]["coupler"]["V"])
    assert got["coupler"]["omega"] is None and got["label"] == "ok"
    kept = sorted(p.name for p in (mpi_tmp_path / "checkpoint").glob("step_*"))
    assert kept == ["step_00000020", "step_00000030"]


def test_wrong_rank_count_and_missing_checkpoint(mpi_tmp_path, comm):
    ck = Checkpointer(mpi_tmp_path / "ck", comm)
    with pytest.raises(SolverError, match="no checkpoint"):
        ck.load()
    ck.save(1, 0.0, {"x": np.zeros(2)})
    comm.barrier()
    if comm.rank == 0:  # pretend another rank count wrote it
        import json

        p = mpi_tmp_path / "ck" / "latest.json"
        info = json.loads(p.read_text())
        info["ranks"] = comm.size + 1
        p.write_text(json.dumps(info))
    comm.barrier()
    with pytest.raises(SolverError, match=f"mpiexec -n {comm.size + 1}"):
        ck.load()


def test_a_checkpoint_the_disk_cannot_hold_is_refused_and_the_previous_one_stays(
        mpi_tmp_path, comm, monkeypatch):
    """HDF5 may crash on a full disk instead of raising: the space is checked first."""
    import os
    from types import SimpleNamespace

    from soft_wetting.io import checkpoint

    ck = Checkpointer(mpi_tmp_path / "ck", comm)
    ck.save(1, 0.1, {"x": np.zeros(10)})
    full = SimpleNamespace(f_bfree=10, f_bavail=10, f_frsize=4096)  # 40 kB: less than the margin
    monkeypatch.setattr(checkpoint.os, "statvfs", lambda path: full)
    with pytest.raises(SolverError, match="No space left on device for the checkpoint"):
        ck.save(2, 0.2, {"x": np.zeros(10)})
    monkeypatch.setattr(checkpoint.os, "statvfs", os.statvfs)
    assert ck.load()[0] == 1
    assert not list((mpi_tmp_path / "ck").glob("step_00000002/.rank_*"))  # no partial file
