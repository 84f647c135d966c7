"""The rigid-wall fluid driver: a short meniscus run writes metrics, summary, fields and figures;
1 and N ranks give the same numbers."""

import csv
import json
import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.config import load_scene
from soft_wetting.fluid import driver
from soft_wetting.fluid import observables as obs
from soft_wetting.fluid.forms import FluidCoefficients
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.fluid.structured import band_grading, tube_rectangle
from soft_wetting.io.rundir import RunDirectory
from soft_wetting.mesh.tags import FacetTag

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
    assert summary["status"] == "completed"
    assert math.isclose(summary["t_end_over_tau"], 0.04, rel_tol=1e-12)
    assert summary["mass_drift_max"] < 1e-10 * abs(summary["final"]["mass"])
    assert -1.02 < summary["c_min"] and summary["c_max"] < 1.02
    z0 = 0.4 * 8.0  # the scene's meniscus_position 0.4 of L = 8ℓ
    assert z0 < summary["final"]["z_cl"] < z0 + 0.04 * 1.0 + 0.1
    MPI.COMM_WORLD.barrier()
    path = rundir.path
    with open(path / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == summary["steps"] + 1
    assert {"z_cl", "phi_iso_deg", "phi_force_deg", "apex", "mass_drift"} <= set(rows[0])
    assert json.loads((path / "summary.json").read_text())["status"] == "completed"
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


def test_restart_continues_the_run(repo_root, mpi_tmp_path):
    """A run stopped at t = 0.02 (checkpoint every step) and restarted to t = 0.04 ends in the same
    state as an uninterrupted run with the same fixed steps (Δt = 0.01τ): the checkpoint holds the
    accepted state and the mass balance (same numbers to 1e-12, i.e. round-off)."""
    common = SMALL[:-2] + [f'output.directory="{mpi_tmp_path}"', "output.fields_every=0",
                           "output.figures=false", "output.checkpoint_every=1",
                           "time.adaptive=false", "time.dt_over_tau=0.01"]
    path = repo_root / "demos/scenes/rigid_tube_meniscus.toml"
    results = {}
    for label, pieces in (("whole", [0.04]), ("split", [0.02, 0.04])):
        for k, t_end in enumerate(pieces):
            scene = load_scene(path, overrides=common + [f"time.end_time_over_tau={t_end}",
                                                         f'output.run_id="{label}"'])
            rundir = RunDirectory.create(scene, MPI.COMM_WORLD, resume=k > 0)
            results[label] = driver.run(scene, rundir, MPI.COMM_WORLD, restart=k > 0)
            rundir.close()
    whole, split = results["whole"]["final"], results["split"]["final"]
    for key in ("t", "z_cl", "apex", "mass", "mass_drift", "max_speed"):
        assert abs(whole[key] - split[key]) <= 1e-12 * max(1.0, abs(whole[key])), key


def test_failure_names_the_cause_and_leaves_a_checkpoint(repo_root, mpi_tmp_path, monkeypatch):
    """A step that keeps failing is retried at halved Δt down to dt_min; then the run ends with a
    SolverError naming the cause, a summary with status 'failed' and a checkpoint on every rank."""
    import pytest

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
    assert (rundir.path / "checkpoint" / f"fluid_rank{MPI.COMM_WORLD.rank}.npz").is_file()
