"""The rigid-wall fluid driver: a short meniscus run writes metrics, summary, fields and figures;
1 and N ranks give the same numbers."""

import csv
import json
import math
import shutil
import tempfile
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
from mpi4py import MPI

from soft_wetting.config import load_scene
from soft_wetting.fluid import driver
from soft_wetting.fluid import observables as obs
from soft_wetting.fluid.forms import FluidCoefficients
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.io.rundir import RunDirectory
from soft_wetting.mesh.structured import band_grading, tube_rectangle
from soft_wetting.mesh.tags import FacetTag

SCENE = "demos/scenes/rigid_tube_meniscus.toml"
SMALL = ["geometry.radius=1.52e-4", "geometry.length=3.04e-4",
         "mesh.contact_line_size_over_ell=0.1", "mesh.interface_size_over_ell=0.1",
         "mesh.wall_size_over_ell=0.4",
         "mesh.bulk_size_over_ell=1.0", "mesh.refine_radius_over_ell=1.0",
         "time.end_time_over_tau=0.04", "output.fields_every=2"]


def test_meniscus_run_writes_everything(repo_root, mpi_tmp_path):
    """R = 4ℓ, L = 8ℓ, h = 0.1ℓ, V̄ = 1, four adaptive steps: completes, writes the run directory,
    keeps the mass balance to round-off and moves the contact line forward."""
    scene = load_scene(repo_root / "demos/scenes/rigid_tube_meniscus.toml",
                       overrides=SMALL + [f'output.directory="{mpi_tmp_path}"'])
    rundir = RunDirectory.create(scene, MPI.COMM_WORLD)
    summary = driver.run(scene, rundir, MPI.COMM_WORLD)
    rundir.close()
    assert summary["status"] == "end_time"
    assert math.isclose(summary["t_over_tau"], 0.04, rel_tol=1e-12)
    assert summary["mass_drift_max"] < 1e-10 * abs(summary["final"]["mass"])
    assert -1.02 < summary["c_min"] and summary["c_max"] < 1.02
    z0 = 0.4 * 8.0  # the scene's meniscus_position 0.4 of L = 8ℓ
    assert z0 < summary["final"]["z_cl"] < z0 + 0.04 * 1.0 + 0.1
    MPI.COMM_WORLD.barrier()
    path = rundir.path
    with open(path / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == summary["steps"] + 1  # the initial state is row 0
    assert [int(r["step"]) for r in rows] == list(range(summary["steps"] + 1))
    assert {"z_cl", "phi_iso_deg", "phi_force_deg", "apex", "mass_drift"} <= set(rows[0])
    assert json.loads((path / "summary.json").read_text())["status"] == "end_time"
    assert json.loads((path / "checkpoint" / "latest.json").read_text())["step"] == summary["steps"]
    assert (path / "fields" / "phase.bp").is_dir() and (path / "fields" / "velocity.bp").is_dir()
    assert (path / "figures" / "fluid_timeseries.png").is_file()


def _moving_meniscus(comm):
    msh, ft = tube_rectangle(comm, 2.0, 4.0, 6, 30, diagonal="right",
                             y_grading=band_grading(0.4, 0.2, 0.6))
    coeffs = FluidCoefficients(surface_tension=1.0, width=0.125, mobility=0.05,
                               viscosity_liquid=0.3, viscosity_ambient=0.3, axisymmetric=True)
    bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                     inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=2.0)
    solver = FluidSolver(msh, coeffs, bnd, dt=0.02, inflow_speed=1.0,
                         newton=NewtonSettings(mode="newton"))
    solver.set_initial(lambda x: np.tanh((1.6 - x[1]) / (math.sqrt(2.0) * 0.125)))
    for _ in range(5):
        solver.solve()
        solver.advance()
    cl = obs.contact_points(solver)[0]
    reaction = solver.wall_reaction()
    numbers = np.array([solver.mass(), cl[1], obs.axis_crossing(solver), obs.max_speed(solver),
                        comm.allreduce(float(reaction[0::2].sum()), op=MPI.SUM),
                        comm.allreduce(float(reaction[1::2].sum()), op=MPI.SUM),
                        obs.phase_pressure_jump(solver)])
    solver.destroy()
    return numbers


def test_same_numbers_on_one_and_all_ranks():
    """Each rank also solves the whole problem alone (COMM_SELF); the distributed run must give
    the same mass, contact line, apex, max speed, wall force and pressure jump. Only the
    summation order differs, so 1e-9 relative is round-off with margin."""
    world = MPI.COMM_WORLD
    distributed = _moving_meniscus(world)
    alone = _moving_meniscus(MPI.COMM_SELF)
    scale = np.maximum(np.abs(alone), 1e-12)
    assert np.all(np.abs(distributed - alone) / scale < 1e-9), (distributed, alone)


# restart cases: Δt starts at 0.002τ and grows 1.5× per step while |Δc| < 0.05 (adaptive), so
# a restart must also carry the loop's Δt; checkpoints every 2 steps
RESTART = SMALL[:-2] + ["output.fields_every=0", "output.figures=false",
                        "output.checkpoint_every=2", "time.dt_over_tau=0.002",
                        "time.end_time_over_tau=0.03"]
TIMING = ("wall_time", "wall_time_s")  # the only columns allowed to differ between runs


def _read_rows(path) -> list[dict]:
    MPI.COMM_WORLD.barrier()  # rank 0 wrote them
    with open(path / "metrics.csv") as fh:
        return list(csv.DictReader(fh))


def _assert_same_rows(rows, reference):
    """Every metrics column but wall times equal to round-off, NaN = NaN: 1e-12 of max(1, |x|)
    serially, 5e-11 on several ranks.

    Absolute below 1: the mass drift (~1e-13) is itself round-off of ∫c ≈ 11. MUMPS in parallel
    is not bitwise repeatable: two identical 2-rank runs differ by 3.6e-15 in ∫c, and by 4.2e-12
    in max_speed_minus_poiseuille (0.73) at step 1, before any restart (a fresh-clone CI run);
    the demo scene's rotations differ by 3.5e-11 between two 2-rank runs of one commit.
    """
    tol = 1e-12 if MPI.COMM_WORLD.size == 1 else 5e-11
    assert len(rows) == len(reference)
    for row, ref in zip(rows, reference, strict=True):
        assert row.keys() == ref.keys()
        for key in ref.keys() - set(TIMING):
            a, b = float(row[key]), float(ref[key])
            assert (math.isnan(a) and math.isnan(b)) or abs(a - b) <= tol * max(1.0, abs(b)), (
                row["step"], key, a, b)


@pytest.fixture(scope="module")
def uninterrupted(repo_root):
    """The reference: the restart scene run in one go (metrics rows and summary)."""
    world = MPI.COMM_WORLD
    folder = Path(world.bcast(tempfile.mkdtemp(prefix="sw-fluid-ref-") if world.rank == 0
                              else None, root=0))
    scene = load_scene(repo_root / SCENE, overrides=RESTART + [f'output.directory="{folder}"'])
    rundir = RunDirectory.create(scene, world)
    summary = driver.run(scene, rundir, world)
    rundir.close()
    rows = _read_rows(rundir.path)
    yield rows, summary
    world.barrier()
    if world.rank == 0:
        shutil.rmtree(folder, ignore_errors=True)


def test_stop_file_then_restart_equals_the_uninterrupted_run(repo_root, mpi_tmp_path,
                                                             uninterrupted):
    """A STOP file ends the run after its first step with status "stop_file" and a checkpoint of
    that step (the loop's HDF5 per rank + latest.json); removing it and restarting continues with
    the checkpointed Δt and observer state, so every metrics row and the run's totals equal the
    uninterrupted run's to round-off (wall times aside)."""
    world = MPI.COMM_WORLD
    reference, ref_summary = uninterrupted
    assert ref_summary["status"] == "end_time" and ref_summary["steps"] >= 4
    dts = [float(r["dt_over_tau"]) for r in reference[1:]]
    assert dts[1] > dts[0]  # Δt adapts, so the restart has a Δt to restore
    scene = load_scene(repo_root / SCENE,
                       overrides=RESTART + [f'output.directory="{mpi_tmp_path}"'])
    rundir = RunDirectory.create(scene, world)
    if world.rank == 0:
        (rundir.path / "STOP").write_text("")
    world.barrier()
    stopped = driver.run(scene, rundir, world)
    rundir.close()
    assert (stopped["status"], stopped["steps"]) == ("stop_file", 1)
    latest = json.loads((rundir.path / "checkpoint" / "latest.json").read_text())
    assert (latest["step"], latest["ranks"]) == (1, world.size)
    assert (rundir.path / "checkpoint" / latest["folder"] / f"rank_{world.rank}.h5").is_file()
    _assert_same_rows(_read_rows(rundir.path), reference[:2])
    if world.rank == 0:
        (rundir.path / "STOP").unlink()
    world.barrier()
    rundir = RunDirectory.create(scene, world, resume=True)
    summary = driver.run(scene, rundir, world, restart=True)
    rundir.close()
    assert summary["status"] == "end_time" and summary["steps"] == ref_summary["steps"]
    _assert_same_rows(_read_rows(rundir.path), reference)
    for key in ("t_over_tau", "mass_drift_max", "c_min", "c_max", "rejected_steps"):
        assert abs(summary[key] - ref_summary[key]) <= 1e-12 * max(1.0, abs(ref_summary[key])), key


def test_sweep_point_resumes_until_done(repo_root, mpi_tmp_path, uninterrupted):
    """A fluid sweep point under a wall-time limit shorter than a step: each attempt does one
    step and ends "wall_time_limit" (state "stopped"); the sweep's decision continues it with
    --restart from checkpoint/latest.json, also after a kill that left a metrics row past the
    checkpoint (no summary: "interrupted", restartable; the restart drops the row), until the point
    is done and skipped. The pieced-together metrics equal the uninterrupted run's."""
    from soft_wetting.run import run_scene
    from soft_wetting.sweep.runner import decide
    from soft_wetting.sweep.spec import load_sweep
    from soft_wetting.sweep.state import point_state

    world = MPI.COMM_WORLD
    reference, ref_summary = uninterrupted
    base = "\n".join(item.replace("=", " = ", 1)
                     for item in RESTART + ["time.wall_time_limit=1e-9"])
    sweep_file = mpi_tmp_path / "fluid_sweep.toml"
    if world.rank == 0:
        sweep_file.write_text(f'scene = "{repo_root / SCENE}"\nname = "fluid"\n[base]\n{base}\n'
                              '[parameters]\n"forcing.speed_ratio" = [1.0]\n'
                              f"[run]\nranks = {world.size}\n")  # a restart needs as many
    world.barrier()
    sweep = load_sweep(sweep_file, out=mpi_tmp_path / "out")
    point = sweep.points[0]

    def state_and_decision():
        world.barrier()
        out = (point_state(sweep, point).state, decide(sweep, point)) if world.rank == 0 else None
        return world.bcast(out, root=0)

    state, decision = state_and_decision()
    assert (state, decision.action, decision.restart) == ("pending", "run", False)
    attempts = 0
    while decision.action == "run":
        summary = run_scene(point.scene, out=sweep.runs_dir, restart=decision.restart)
        attempts += 1
        state, decision = state_and_decision()
        if attempts == 1:
            assert (summary["status"], summary["steps"], state) == ("wall_time_limit", 1, "stopped")
            assert decision.restart
            if world.rank == 0:  # killed after writing step 2's row, before its summary
                (sweep.run_dir(point) / "summary.json").unlink()
                with open(sweep.run_dir(point) / "metrics.csv", "a") as fh:
                    fh.write(",".join(["2"] + ["9.0"] * (len(reference[0]) - 1)) + "\n")
            state, decision = state_and_decision()
            assert (state, decision.action, decision.restart) == ("interrupted", "run", True)
        assert attempts <= ref_summary["steps"] + 1
    assert (state, decision.action) == ("done", "skip")
    assert summary["status"] == "end_time" and attempts == ref_summary["steps"]
    _assert_same_rows(_read_rows(sweep.run_dir(point)), reference)


def test_failure_names_the_cause_and_leaves_a_checkpoint(repo_root, mpi_tmp_path, monkeypatch):
    """A step that keeps failing is retried at halved Δt down to dt_min; then the run ends with a
    SolverError naming the cause, a summary with status 'failed' and the loop's checkpoint of the
    last accepted step on every rank."""
    from soft_wetting.errors import SolverError
    from soft_wetting.fluid.solver import FluidSolver

    original = FluidSolver.solve
    calls = {"n": 0}

    def flaky(self, dt=None):
        calls["n"] += 1
        if calls["n"] > 1:  # the first step succeeds, every later attempt fails
            raise SolverError("fluid: KSP diverged, reason -11 (injected)")
        return original(self, dt)

    monkeypatch.setattr(FluidSolver, "solve", flaky)
    scene = load_scene(repo_root / "demos/scenes/rigid_tube_meniscus.toml",
                       overrides=SMALL[:-2] + [f'output.directory="{mpi_tmp_path}"',
                                               "output.fields_every=0", "output.figures=false",
                                               "time.dt_min_over_tau=0.002"])
    rundir = RunDirectory.create(scene, MPI.COMM_WORLD)
    with pytest.raises(SolverError, match="injected"):
        driver.run(scene, rundir, MPI.COMM_WORLD)
    rundir.close()
    MPI.COMM_WORLD.barrier()
    summary = json.loads((rundir.path / "summary.json").read_text())
    assert summary["status"] == "failed" and "dt_min" in summary["message"]
    assert summary["steps"] == 1
    latest = json.loads((rundir.path / "checkpoint" / "latest.json").read_text())
    assert latest["step"] == 1
    assert (rundir.path / "checkpoint" / latest["folder"]
            / f"rank_{MPI.COMM_WORLD.rank}.h5").is_file()


def test_restart_without_a_loop_checkpoint_is_refused(repo_root, mpi_tmp_path):
    """--restart needs checkpoint/latest.json: refused before anything is built, no summary."""
    from soft_wetting.errors import SolverError

    scene = load_scene(repo_root / SCENE, overrides=[f'output.directory="{mpi_tmp_path}"'])
    rundir = RunDirectory.create(scene, MPI.COMM_WORLD)
    with pytest.raises(SolverError, match="no checkpoint in .* to restart from$"):
        driver.run(scene, rundir, MPI.COMM_WORLD, restart=True)
    rundir.close()
    assert not (rundir.path / "summary.json").exists()


def test_a_step_that_moves_the_interface_too_far_is_retried_at_half(repo_root, mpi_tmp_path):
    """A first step of Δt = 0.1τ changes c by more than 0.5 on this mesh: the loop retries at
    0.05τ (measured |Δc| = 0.31), books the rejection in the row and the summary, and then
    shrinks Δt (difficulty |Δc|/0.1 > 1). No accepted step changes c by more than 0.5."""
    scene = load_scene(repo_root / SCENE, overrides=SMALL[:-2] + [
        f'output.directory="{mpi_tmp_path}"', "output.fields_every=0", "output.figures=false",
        "time.dt_over_tau=0.1", "time.dt_max_over_tau=0.1", "time.end_time_over_tau=0.1"])
    rundir = RunDirectory.create(scene, MPI.COMM_WORLD)
    summary = driver.run(scene, rundir, MPI.COMM_WORLD)
    rundir.close()
    rows = _read_rows(rundir.path)[1:]
    assert summary["status"] == "end_time" and summary["rejected_steps"] >= 1
    assert int(rows[0]["rejected"]) >= 1 and float(rows[0]["dt_over_tau"]) <= 0.05
    assert sum(int(r["rejected"]) for r in rows) == summary["rejected_steps"]
    assert all(float(r["max_phase_change"]) <= 0.5 for r in rows)
    assert float(rows[1]["dt_over_tau"]) < float(rows[0]["dt_over_tau"])


def test_the_contact_line_rule_caps_the_rigid_wall_step(repo_root, mpi_tmp_path):
    """time.contact_line_step = 0.05 at V̄ = 1, h = 0.1ℓ: the next step is at most
    0.05·0.1/|v_cl| ≈ 0.005τ, below where the |Δc| rule holds it, so the bound binds."""
    scene = load_scene(repo_root / SCENE, overrides=SMALL[:-2] + [
        f'output.directory="{mpi_tmp_path}"', "output.fields_every=0", "output.figures=false",
        "time.contact_line_step=0.05", "time.end_time_over_tau=0.04"])
    rundir = RunDirectory.create(scene, MPI.COMM_WORLD)
    summary = driver.run(scene, rundir, MPI.COMM_WORLD)
    rundir.close()
    rows = _read_rows(rundir.path)[1:]
    assert summary["status"] == "end_time"
    dt = [float(r["dt_over_tau"]) for r in rows]
    limit = [float(r["contact_line_dt_limit"]) for r in rows]
    for k in range(1, len(rows)):  # the bound from the v_cl of the states before step k
        assert limit[k] == pytest.approx(0.05 * 0.1 / abs(float(rows[k - 1]["v_cl"])), rel=1e-9)
    assert all(dt[k + 1] <= limit[k] * (1 + 1e-12) for k in range(len(rows) - 1))
    assert any(dt[k + 1] == pytest.approx(limit[k], rel=1e-12) for k in range(len(rows) - 2))
