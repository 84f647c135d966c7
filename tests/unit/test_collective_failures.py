"""No rank waits for a rank that failed: every rank-0 or per-rank piece of the io layer raises the
same project error on all ranks (run under `mpiexec -n 2` by `make test-mpi`; serially too).

Each test provokes one failure and asserts that every rank raises the same clean error; the
timeout turns a hang (one rank raising, the other waiting in a barrier) into a failure.
"""

import json
import math

import numpy as np
import pytest

from soft_wetting.config import load_scene
from soft_wetting.errors import SceneError, SolverError
from soft_wetting.io.checkpoint import Checkpointer
from soft_wetting.io.rundir import RunDirectory
from soft_wetting.io.timeloop import run_time_loop
from soft_wetting.parallel import collective, is_collective, on_root
from soft_wetting.testing.fakes import CreepStepper as Creep

pytestmark = pytest.mark.timeout(60)


def scene(*extra):
    return load_scene(overrides=["output.checkpoint_every=2", "time.end_time_over_tau=0.3",
                                 "time.dt_over_tau=0.05", "time.adaptive=false", *extra])


def same_on_all_ranks(comm, exc_info):
    """The error every rank raised: same class and message everywhere, marked collective."""
    exc = exc_info.value
    everyone = comm.allgather((type(exc).__name__, str(exc)))
    assert len(set(everyone)) == 1, everyone
    assert is_collective(exc)
    assert "\n" not in str(exc)  # one line
    return str(exc)


def interrupted_run(comm, root):
    """A run stopped by a STOP file after 4 steps: checkpoint at step 4, metrics rows 1..4."""
    sc = scene()
    rd = RunDirectory.create(sc, comm, root=root)

    class StopLater(Creep):
        calls = 0

        def try_step(self, t, dt):
            self.calls += 1
            if self.calls == 4 and comm.rank == 0:
                (rd.path / "STOP").write_text("")
            return super().try_step(t, dt)

    summary = run_time_loop(StopLater(), sc, rd, comm)
    rd.close()
    assert summary["status"] == "stop_file" and summary["steps"] == 4
    comm.barrier()
    if comm.rank == 0:
        (rd.path / "STOP").unlink()
    comm.barrier()
    return sc, rd.path


def restart(comm, sc, root):
    rd = RunDirectory.create(sc, comm, root=root, resume=True)
    try:
        return run_time_loop(Creep(), sc, rd, comm, restart=True)
    finally:
        rd.close()


def test_collective_turns_one_ranks_exception_into_the_same_error_everywhere(comm):
    with pytest.raises(SolverError) as info:
        with collective(comm, "the toy work"):
            if comm.rank == comm.size - 1:
                raise ValueError("bad\nthing")
    msg = same_on_all_ranks(comm, info)
    rank = f" on rank {comm.size - 1}" if comm.size > 1 else ""
    assert msg == f"the toy work failed{rank}: ValueError: bad thing"
    # a project error keeps its class and message; the lowest failing rank's wins
    with pytest.raises(SceneError, match="^rank 0 says$") as info:
        with collective(comm, "x"):
            raise SceneError(f"rank {comm.rank} says")
    same_on_all_ranks(comm, info)
    assert on_root(comm, lambda: comm.rank + 41, "x") == 41  # rank 0's value everywhere


def test_output_path_that_is_a_file(comm, mpi_tmp_path):
    blocker = mpi_tmp_path / "out"
    if comm.rank == 0:
        blocker.write_text("not a folder")
    comm.barrier()
    with pytest.raises(SceneError) as info:
        RunDirectory.create(scene(), comm, root=blocker)
    msg = same_on_all_ranks(comm, info)
    assert msg == (f"output.directory = '{blocker}': {blocker} is a file, not a folder; "
                   "choose another output.directory or remove the file")
    assert SceneError.exit_status == 2


def test_torn_last_row_of_metrics_is_dropped_on_restart(comm, mpi_tmp_path):
    """A row cut short by a kill (no line end) is after the checkpoint: dropped, run goes on."""
    sc, path = interrupted_run(comm, mpi_tmp_path)
    if comm.rank == 0:
        with open(path / "metrics.csv", "a") as fh:
            fh.write("5,0.25,0.0")  # the kill came in the middle of step 5's row
    comm.barrier()
    summary = restart(comm, sc, mpi_tmp_path)
    assert summary["status"] == "end_time" and summary["steps"] == 6
    lines = (path / "metrics.csv").read_text().splitlines()
    assert [ln.split(",")[0] for ln in lines] == ["step", "1", "2", "3", "4", "5", "6"]


def test_broken_row_of_metrics_is_a_collective_error_on_restart(comm, mpi_tmp_path):
    sc, path = interrupted_run(comm, mpi_tmp_path)
    if comm.rank == 0:
        lines = (path / "metrics.csv").read_text().splitlines()
        lines[2] = lines[2][:5]  # a complete line with too few fields
        (path / "metrics.csv").write_text("\n".join(lines) + "\n")
    comm.barrier()
    with pytest.raises(SolverError) as info:
        restart(comm, sc, mpi_tmp_path)
    msg = same_on_all_ranks(comm, info)
    assert msg.startswith(f"{path / 'metrics.csv'}, line 3: unreadable row (")
    assert msg.endswith("repair or delete line 3, then restart")


def test_metrics_header_that_does_not_match_is_a_collective_error(comm, mpi_tmp_path):
    sc, path = interrupted_run(comm, mpi_tmp_path)
    if comm.rank == 0:
        text = (path / "metrics.csv").read_text().replace("iterations", "iters", 1)
        (path / "metrics.csv").write_text(text)
    comm.barrier()
    with pytest.raises(SolverError, match="header does not match this run's metrics") as info:
        restart(comm, sc, mpi_tmp_path)
    msg = same_on_all_ranks(comm, info)
    assert "missing ['iters'], unknown ['iterations']" in msg


@pytest.mark.parametrize("damage", ["missing", "corrupt"])
def test_missing_or_corrupt_checkpoint_file_of_one_rank(comm, mpi_tmp_path, damage):
    ck = Checkpointer(mpi_tmp_path / "checkpoint", comm)
    ck.save(3, 0.3, {"x": np.arange(3.0) + comm.rank})
    folder = mpi_tmp_path / "checkpoint" / "step_00000003"
    victim = folder / f"rank_{comm.size - 1}.h5"  # the last rank's file only
    if comm.rank == comm.size - 1:
        if damage == "missing":
            victim.unlink()
        else:
            victim.write_bytes(b"\x89HDF\r\n garbage")
    comm.barrier()
    with pytest.raises(SolverError) as info:
        ck.load()
    msg = same_on_all_ranks(comm, info)
    what = "is missing" if damage == "missing" else "is damaged ("
    assert msg.startswith(f"checkpoint file {victim} of rank {comm.size - 1} {what}")
    assert msg.endswith("point latest.json at an older complete folder (step_00000003) or run "
                        "afresh without --restart")


def test_missing_checkpoint_folder(comm, mpi_tmp_path):
    ck = Checkpointer(mpi_tmp_path / "checkpoint", comm)
    ck.save(1, 0.1, {"x": np.zeros(2)})
    comm.barrier()
    if comm.rank == 0:
        import shutil

        shutil.rmtree(mpi_tmp_path / "checkpoint" / "step_00000001")
    comm.barrier()
    with pytest.raises(SolverError, match="step_00000001 named by latest.json is missing; run "
                       "afresh without --restart") as info:
        ck.load()
    same_on_all_ranks(comm, info)


@pytest.mark.parametrize("text", ["{\"step\": 3, \"ti", "{\"step\": 3}", "[]"])
def test_corrupt_latest_json(comm, mpi_tmp_path, text):
    ck = Checkpointer(mpi_tmp_path / "checkpoint", comm)
    ck.save(3, 0.3, {"x": np.zeros(2)})
    comm.barrier()
    if comm.rank == 0:
        (mpi_tmp_path / "checkpoint" / "latest.json").write_text(text)
    comm.barrier()
    with pytest.raises(SolverError) as info:
        ck.load()
    msg = same_on_all_ranks(comm, info)
    assert msg.startswith(f"{mpi_tmp_path / 'checkpoint' / 'latest.json'} is damaged (")


def test_exception_on_one_rank_inside_summary_writing(comm, mpi_tmp_path, monkeypatch):
    import soft_wetting.io.rundir as rundir_module

    rd = RunDirectory.create(scene(), comm, root=mpi_tmp_path)

    def full_disk(path, data):
        raise OSError(28, "No space left on device")

    if comm.rank == 0:  # only rank 0 writes; it fails, the others must not wait for it
        monkeypatch.setattr(rundir_module, "atomic_write_json", full_disk)
    with pytest.raises(SolverError) as info:
        rd.write_summary({"status": "end_time"})
    msg = same_on_all_ranks(comm, info)
    rank = " on rank 0" if comm.size > 1 else ""
    assert msg == (f"writing {rd.path / 'summary.json'} failed{rank}: OSError: [Errno 28] No "
                   "space left on device")
    rd.close()


def test_stop_file_check_that_fails_on_rank_0(comm, mpi_tmp_path, monkeypatch):
    from pathlib import Path

    rd = RunDirectory.create(scene(), comm, root=mpi_tmp_path)
    if comm.rank == 0:
        def denied(self):
            raise PermissionError(13, "Permission denied")

        monkeypatch.setattr(Path, "exists", denied)
    with pytest.raises(SolverError, match="looking for .*STOP failed") as info:
        rd.stop_requested()
    monkeypatch.undo()
    same_on_all_ranks(comm, info)
    rd.close()


def test_figures_that_fail_are_reported_not_fatal(comm, mpi_tmp_path):
    rd = RunDirectory.create(scene(), comm, root=mpi_tmp_path)

    def broken_figure():
        raise RuntimeError("no display")

    note = rd.draw(broken_figure)
    assert comm.allgather(note) == [note] * comm.size
    rank = " on rank 0" if comm.size > 1 else ""
    assert note == f"not drawn: drawing broken_figure failed{rank}: RuntimeError: no display"
    rd.close()


def test_failed_summary_names_cause_and_checkpoint(comm, mpi_tmp_path):
    """`write_failure` (the one failure path of run_scene): status, cause, last checkpoint."""
    sc, path = interrupted_run(comm, mpi_tmp_path)
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path, resume=True)
    try:
        with collective(comm, "x"):
            raise SolverError("fluid: KSP diverged (injected)")
    except SolverError as exc:
        rd.write_failure(exc, {"driver": "toy"})
    rd.close()
    comm.barrier()
    summary = json.loads((path / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["driver"] == "toy"
    assert summary["cause"] == "SolverError: fluid: KSP diverged (injected)"
    assert summary["checkpoint"] == {"step": 4, "t_over_tau": pytest.approx(0.2),
                                     "folder": str(path / "checkpoint" / "step_00000004")}
    assert "failed_rank" not in summary and math.isfinite(summary["wall_time_s"])
