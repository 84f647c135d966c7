"""The shared time loop on a toy creep law: retries, adaptivity, stops and exact restarts."""

import csv
import math

import pytest

from soft_wetting.config import load_scene
from soft_wetting.errors import SolverError
from soft_wetting.io.rundir import RunDirectory
from soft_wetting.io.timeloop import run_time_loop
from soft_wetting.testing.fakes import CreepStepper as Creep


def scene(*extra):
    return load_scene(overrides=["output.checkpoint_every=5", "output.fields_every=4",
                                 "time.end_time_over_tau=2", "time.dt_over_tau=0.05",
                                 "time.dt_max_over_tau=0.2", *extra])


def rows(rd):
    with open(rd.path / "metrics.csv") as fh:
        return list(csv.DictReader(fh))


def test_creep_relaxes_with_tau_and_steps_grow(mpi_tmp_path, comm):
    sc = scene("time.adaptive=false", "time.dt_over_tau=0.01")
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path)
    toy = Creep()
    summary = run_time_loop(toy, sc, rd, comm)
    # backward Euler, dt = 0.01: x(2) = 1 − (1 + dt)^(−200), against the exact 1 − e^(−2)
    assert toy.x == pytest.approx(1 - 1.01**-200, rel=1e-12)
    assert toy.x == pytest.approx(1 - math.exp(-2), rel=1e-2)
    assert summary["status"] == "end_time" and summary["steps"] == 200
    rd.close()
    sc2 = scene()
    rd2 = RunDirectory.create(sc2, comm, root=mpi_tmp_path / "adaptive")
    run_time_loop(Creep(), sc2, rd2, comm)
    dts = [float(r["dt_over_tau"]) for r in rows(rd2)]
    assert max(dts) == pytest.approx(0.2) and dts[0] == pytest.approx(0.05)
    rd2.close()


def test_failed_steps_are_retried_with_half_the_step(mpi_tmp_path, comm):
    sc = scene("time.dt_over_tau=0.16")
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path)
    summary = run_time_loop(Creep(fail_above=0.1), sc, rd, comm)
    assert summary["retries"] >= 1
    assert all(float(r["dt_over_tau"]) <= 0.1 for r in rows(rd))
    assert summary["t_over_tau"] == pytest.approx(2.0)
    rd.close()


def test_unrecoverable_failure_names_the_cause_and_checkpoints(mpi_tmp_path, comm):
    sc = scene("time.dt_min_over_tau=0.01")
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path)
    with pytest.raises(SolverError, match="too large for the toy") as info:
        run_time_loop(Creep(fail_above=0.001), sc, rd, comm)
    assert "checkpoint at step 0" in str(info.value)
    assert (rd.checkpoint_dir / "latest.json").exists()
    rd.close()


def test_restart_continues_the_same_trajectory(mpi_tmp_path, comm):
    full_scene = scene()
    rd = RunDirectory.create(full_scene, comm, root=mpi_tmp_path / "full")
    run_time_loop(Creep(), full_scene, rd, comm)
    full = rows(rd)
    rd.close()
    # the same run stopped by a STOP file after a few steps, then restarted
    part = RunDirectory.create(full_scene, comm, root=mpi_tmp_path / "part")
    if comm.rank == 0:
        (part.path / "STOP").write_text("")
    summary = run_time_loop(Creep(), full_scene, part, comm)
    assert summary["status"] == "stop_file" and summary["steps"] == 1
    part.close()
    comm.barrier()
    if comm.rank == 0:
        (part.path / "STOP").unlink()
    comm.barrier()
    part = RunDirectory.create(full_scene, comm, root=mpi_tmp_path / "part", resume=True)
    run_time_loop(Creep(), full_scene, part, comm, restart=True)
    again = rows(part)
    part.close()
    assert [r["step"] for r in again] == [r["step"] for r in full]
    assert [r["x"] for r in again] == [r["x"] for r in full]


def test_wall_time_limit_and_steady_rule(mpi_tmp_path, comm):
    sc = scene("time.wall_time_limit=1e-9")
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path / "wall")
    assert run_time_loop(Creep(), sc, rd, comm)["status"] == "wall_time_limit"
    rd.close()
    sc = scene("time.stop_rule=steady", "time.steady_tolerance=1e-3",
               "time.end_time_over_tau=100", "time.dt_max_over_tau=0.5")
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path / "steady")
    toy = Creep()
    summary = run_time_loop(toy, sc, rd, comm, steady_keys=("x",))
    assert summary["status"] == "steady" and summary["t_over_tau"] < 100
    assert 1 - toy.x < 1e-2
    rd.close()


def test_sigterm_ends_the_run_cleanly_with_a_checkpoint(mpi_tmp_path, comm):
    import os
    import signal

    class Terminating(Creep):
        def accept(self):
            super().accept()
            if comm.rank == 0 and self.x > 0.1:
                os.kill(os.getpid(), signal.SIGTERM)  # as Slurm does at its time limit

    sc = scene()
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path)
    before = signal.getsignal(signal.SIGTERM)
    summary = run_time_loop(Terminating(), sc, rd, comm)
    assert summary["status"] == "terminated" and summary["t_over_tau"] < 2
    assert (rd.checkpoint_dir / "latest.json").exists() or comm.rank != 0
    # where the SIGTERM came (rank 0), a later one (Slurm's, or the sweep task's forwarded
    # one) no longer kills the process; elsewhere the handler is restored
    handler = signal.getsignal(signal.SIGTERM)
    if comm.rank == 0:
        assert handler not in (before, signal.SIG_DFL)
    else:
        assert handler == before
    signal.signal(signal.SIGTERM, before)
    rd.close()


SECOND_SIGTERM = """
import os, signal
from soft_wetting.io.timeloop import TerminationFlag
quiet = TerminationFlag()
quiet.restore()
assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # no SIGTERM: the handler is restored
flag = TerminationFlag()
os.kill(os.getpid(), signal.SIGTERM)  # Slurm's
assert flag.is_set()
flag.restore()
os.kill(os.getpid(), signal.SIGTERM)  # the sweep task's, after the loop has ended
print("survived")
"""


@pytest.mark.serial
def test_a_second_sigterm_after_the_loop_does_not_kill_the_finishing_run():
    """A cancelled Slurm task's run gets SIGTERM from Slurm and from its sweep task; before
    the fix the second one, arriving after the loop, killed it (exit -15) before its
    summary.json, and the sweep called the point "killed by signal 15"."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", SECOND_SIGTERM], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0 and "survived" in done.stdout, done.stderr


def test_settled_rule_stops_a_stick_slip_toy_after_its_cycles(mpi_tmp_path, comm):
    """v_cl switches 0.01 → 2 at t = 0.5, 1.5, 2.5, …: the third complete cycle ends at 3.5τ,
    and the rule looks every 0.5τ, so the run ends at 3.5τ or 4τ, long before 20τ."""
    from soft_wetting.analysis.regime import classifier, classify
    from soft_wetting.analysis.steady_window import read_metrics
    from soft_wetting.testing.fakes import StickSlipStepper

    sc = scene("time.stop_rule=settled", "time.end_time_over_tau=20", "time.adaptive=false",
               "time.dt_over_tau=0.01")
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path)
    summary = run_time_loop(StickSlipStepper(c1=0.0), sc, rd, comm,
                            classify=classifier(sc, ("v_cl",)))
    rd.close()
    assert summary["status"] == "settled"
    assert 3.5 <= summary["t_over_tau"] <= 4.0 + 1e-9
    out = classify(read_metrics(rd.path / "metrics.csv"), 0.0, 0.0, ("v_cl",))
    assert out["regime"] == "stick_slip" and out["cycles"] == 3
    assert out["period_over_tau"] == pytest.approx(1.0, rel=0.02)


def test_settled_rule_stops_a_creeping_toy_once_steady(mpi_tmp_path, comm):
    """x = 1 − e^(−t) stays within ±5 % of its late mean from t ≈ 2.3τ, but it creeps at
    e^(−t) per τ: the slope over the last 1τ falls below the rule's 1 %/τ at t ≈ 5.1τ; the rule
    looks every 0.5τ from the first step on (measured: it stops at 6.0τ)."""
    from soft_wetting.analysis.regime import classifier

    sc = scene("time.stop_rule=settled", "time.end_time_over_tau=20")
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path)
    toy = Creep()
    summary = run_time_loop(toy, sc, rd, comm, classify=classifier(sc, ("x",)))
    rd.close()
    assert summary["status"] == "settled"
    assert 5.0 <= summary["t_over_tau"] <= 6.6
    assert 1 - toy.x < 0.01
    # the coupled driver always hands the classifier over: without the rule the run goes on
    sc = scene("time.stop_rule=end_time", "time.end_time_over_tau=6")
    rd = RunDirectory.create(sc, comm, root=mpi_tmp_path / "end_time")
    summary = run_time_loop(Creep(), sc, rd, comm, classify=classifier(sc, ("x",)))
    rd.close()
    assert summary["status"] == "end_time" and summary["t_over_tau"] == pytest.approx(6.0)

