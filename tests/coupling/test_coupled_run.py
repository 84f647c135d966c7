"""The coupled soft-wetting run on a tiny tube: what is built, restarts, ranks, resting meniscus."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from soft_wetting.config import load_scene
from soft_wetting.coupling.report import TIME_PARTS
from soft_wetting.run import run_scene
from soft_wetting.testing.cases import TINY
from soft_wetting.testing.cases import tiny_scene as tiny


def rows(path):
    with open(path / "metrics.csv") as fh:
        return list(csv.DictReader(fh))


def numeric(r, skip=("wall_time_s",)):
    return {k: float(v) for k, v in r.items() if k not in skip}


@pytest.mark.serial
def test_the_plan_decides_what_is_built(tmp_path):
    """A rigid-wall scene imports no solid, coupler or mesh motion; the soft one imports all."""
    code = """
import sys
from soft_wetting.config import load_scene
from soft_wetting.run import run_scene
overrides = {overrides!r}
run_scene(load_scene(overrides=overrides), out={out!r})
mods = [m for m in ("soft_wetting.solid.kelvin_voigt", "soft_wetting.coupling.dirichlet_neumann",
                    "soft_wetting.coupling.mesh_motion") if m in sys.modules]
print("BUILT", ",".join(mods))
"""
    built = {}
    for name, solid in (("rigid", "rigid"), ("soft", "kelvin_voigt")):
        ov = [*TINY, f"solid.model={solid}", "forcing.speed_ratio=0.3",
              "time.end_time_over_tau=0.05", f"name={name!r}".replace("'", '"')]
        done = subprocess.run([sys.executable, "-c", code.format(overrides=ov,
                                                                  out=str(tmp_path))],
                              capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        line = [ln for ln in done.stdout.splitlines() if ln.startswith("BUILT")][0]
        built[name] = set(filter(None, line.split(" ", 1)[1].split(",")))
    assert built["rigid"] == set()
    assert built["soft"] == {"soft_wetting.solid.kelvin_voigt",
                             "soft_wetting.coupling.dirichlet_neumann",
                             "soft_wetting.coupling.mesh_motion"}


# the lab frame, and a translating frame that follows the contact line fed by a reservoir inlet
# (the smoothed speed, the frame's position, the reservoir's lag and its stiff start are part of
# the checkpoint),
# its solid reusing older factors (a restart starts from fresh ones: the linear tolerance apart),
# and that frame with the finite-strain wall (its Newton's start state is in the checkpoint);
# and the lab frame with BDF2 (Δt_prev, the second levels and the predicted geometry's history)
FOLLOWING = ["frame.kind=translating", "frame.velocity=contact_line", "forcing.inlet=reservoir",
             "forcing.reservoir_radius_over_ell=40", "forcing.reservoir_start_radius_over_ell=20"]
FRAMES = {"lab": [], "following": [*FOLLOWING, "solver.solid_factorisation=reuse"],
          "following_finite": [*FOLLOWING, "solid.kinematics=finite"],
          "lab_bdf2": ["time.scheme=bdf2"]}


@pytest.mark.parametrize("frame", sorted(FRAMES))
def test_restart_continues_the_same_trajectory(mpi_tmp_path, comm, frame):
    scene = tiny("forcing.speed_ratio=0.3", "time.end_time_over_tau=0.2", *FRAMES[frame])
    full = run_scene(scene, out=mpi_tmp_path / "full", comm=comm)
    # the same run, stopped by a STOP file after its first step, then restarted
    part_dir = mpi_tmp_path / "part" / full["run_directory"].split("/")[-1]
    if comm.rank == 0:
        part_dir.mkdir(parents=True)
        (part_dir / "STOP").write_text("")
    comm.barrier()
    first = run_scene(scene, out=mpi_tmp_path / "part", comm=comm)
    assert first["status"] == "stop_file" and first["steps"] == 1
    comm.barrier()
    if comm.rank == 0:
        (part_dir / "STOP").unlink()
    comm.barrier()
    second = run_scene(scene, out=mpi_tmp_path / "part", restart=True, comm=comm)
    assert second["steps"] == full["steps"] == 4
    if comm.rank == 0:  # a 0.2τ record is too short to tell (docs/regimes.md), and the
        # reservoir is still in its stiff start: its first step pushes the column out faster
        # than V̄ (the lag goes negative), which must not end a start that has not filled
        assert full["regime"]["regime"] == "unsettled"
        expected = "stiff start" if frame.startswith("following") else "record"
        assert expected in full["regime"]["reason"]
    # where the time went: every part booked once (none negative, which a part counted twice
    # in the modules' nested timers would make), the parts adding up to the loop's wall time
    parts = full["time_breakdown_s"]
    assert list(parts) == list(TIME_PARTS)
    assert min(parts.values()) >= 0.0, parts
    assert parts["fluid solve"] > 0 and parts["solid solve"] > 0 and parts["output"] > 0
    assert sum(parts.values()) == pytest.approx(full["loop_wall_time_s"], rel=1e-9)
    # the restarted run's cost is the whole record's: its first segment's and its own
    assert second["loop_wall_time_s"] > second["segment_wall_time_s"] > 0.0
    assert full["loop_wall_time_s"] == full["segment_wall_time_s"]
    walls = [float(r["wall_time_s"]) for r in rows(part_dir)]
    assert walls == sorted(walls), "the rows' wall time restarts at 0 after the restart"
    assert sum(second["time_breakdown_s"].values()) == pytest.approx(second["loop_wall_time_s"],
                                                                      rel=0.05)
    # ... and its modules' seconds too: the coupler's rest (the update, the norms) stays a few %
    # of the solves (measured ≤ 0.03); a restart that forgot the first segment's module timers
    # would book that segment's solves as the coupler's
    again = second["time_breakdown_s"]
    assert again["coupler"] <= 0.1 * (again["fluid solve"] + again["solid solve"]), again
    a = [numeric(r) for r in rows(mpi_tmp_path / "full" / part_dir.name)]
    b = [numeric(r) for r in rows(part_dir)]
    assert [r["step"] for r in a] == [r["step"] for r in b]
    # same arrays restored: equal far below the coupling tolerance 1e-6 (the following frame's
    # solid factors differ after the restart, which moves the answer by its FGMRES tolerance)
    for ra, rb in zip(a, b, strict=True):
        keys = ("z_cl", "v_cl", "phi_iso_deg", "ridge_height_over_ell", "phi_ridge_tip_deg",
                *(("frame_velocity", "frame_position", "reservoir_lag_over_ell")
                  if frame.startswith("following") else ()))
        for key in keys:
            # v_cl: fitted over the last few states, which the checkpoint carries
            assert rb[key] == pytest.approx(ra[key], rel=1e-6, abs=1e-9, nan_ok=True), key


@pytest.mark.serial
@pytest.mark.parametrize("frame", sorted(FRAMES))
def test_one_and_two_ranks_give_the_same_trajectory(tmp_path, frame):
    scene_args = [*TINY, "forcing.speed_ratio=0.3", "time.end_time_over_tau=0.15",
                  'name="ranks"', *FRAMES[frame]]
    serial = run_scene(load_scene(overrides=scene_args), out=tmp_path / "one")
    mpiexec = str(Path(sys.executable).with_name("mpiexec"))
    cmd = [mpiexec, "-n", "2", sys.executable, "-m", "soft_wetting", "run", "--out",
           str(tmp_path / "two")]
    for a in scene_args:
        cmd += ["--set", a]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    name = serial["run_directory"].split("/")[-1]
    one, two = rows(tmp_path / "one" / name), rows(tmp_path / "two" / name)
    assert len(one) == len(two) == 3
    for ra, rb in zip(one, two, strict=True):
        ra, rb = numeric(ra), numeric(rb)
        assert rb["coupling_iterations"] == ra["coupling_iterations"]
        # a different partition changes only round-off and the coupling residual (rel 1e-6)
        for key in ("z_cl", "phi_iso_deg", "ridge_height_over_ell",
                    *(("reservoir_lag_over_ell",) if frame.startswith("following") else ())):
            assert rb[key] == pytest.approx(ra[key], rel=1e-5, abs=1e-8), key
    summary = json.loads((tmp_path / "two" / name / "summary.json").read_text())
    assert summary["ranks"] == 2


@pytest.mark.serial
def test_dirichlet_neumann_contracts_and_aitken_helps(tmp_path):
    """Plain DN (ω = 1) converges without relaxation, and Aitken does not need more iterations.

    MODEL §12 predicted a contraction ≈ η/η_s ≈ 3e-4 per iteration from the viscous coupling
    alone. With the capillary wall term the contact line is advected by the wall velocity inside
    the fluid step, which feeds back into the wall force: measured here 1e-2 (first step) to
    8e-2 per iteration at Δt = 0.05 τ, V̄ = 1 (benchmarks/coupling.py). From a first residual of
    O(1) that is ≤ log(1e-6)/log(0.1) = 6 iterations to the relative tolerance 1e-6, +1 to see it.
    """
    its = {}
    for scheme in ("constant", "aitken"):
        out = run_scene(tiny("forcing.speed_ratio=1.0", "time.end_time_over_tau=0.15",
                             f"coupling.scheme={scheme}", f'name="{scheme}"'), out=tmp_path)
        metrics = rows(tmp_path / out["run_directory"].split("/")[-1])
        its[scheme] = [int(r["coupling_iterations"]) for r in metrics]
        assert np.all(np.isfinite([float(r["coupling_residual"]) for r in metrics]))
    assert max(its["constant"]) <= 7, its
    assert sum(its["aitken"]) <= sum(its["constant"]), its


def test_nonmatching_walls_conserve_force_and_agree_with_conforming(comm):
    """Fluid and solid meshed separately with different wall resolutions (solid 0.25ℓ at the
    contact line, fluid 0.125ℓ): the force handed over keeps its total to round-off (transpose of
    the P2 interpolation), and the ridge after 4 steps agrees with the conforming run's: measured
    −3.0e-4 in the ridge height and −3.6e-5ℓ in z_cl (1 and 2 ranks alike); asserted at 1e-3
    and 1e-4ℓ, about 3× those."""
    import dataclasses

    from soft_wetting.coupling.scene import build_parts
    from soft_wetting.coupling.system import CoupledSoftWetting
    from soft_wetting.mesh import tube
    from soft_wetting.mesh.scene import scaled_geometry, sizes_from_scene

    def run(system):
        t = 0.0
        for _ in range(4):
            system.try_step(t, 0.05)
            system.accept()
            t += 0.05
        return system.observables()

    conforming = tiny("forcing.speed_ratio=0.3")
    separate = tiny("forcing.speed_ratio=0.3", "mesh.conforming=false")
    geo, sizes = scaled_geometry(separate), sizes_from_scene(separate)
    fluid = tube(geo.radius, geo.wall_thickness, geo.length, geo.meniscus_z, sizes,
                 parts=("fluid",), conforming=False, comm=comm).parts["fluid"]
    coarse = dataclasses.replace(sizes, contact_line=0.25, wall=1.0)
    solid = tube(geo.radius, geo.wall_thickness, geo.length, geo.meniscus_z, coarse,
                 parts=("solid",), conforming=False, comm=comm).parts["solid"]
    parts = build_parts(separate, comm, meshes=(fluid, solid))
    transfer = parts.force_transfer
    assert not transfer.is_permutation
    system = CoupledSoftWetting(separate, comm, parts)
    obs = run(system)
    forces = system.fluid.write().reshape(-1, 2)
    handed = transfer.forces_to_solid(forces)
    assert np.allclose(comm.allreduce(forces.sum(axis=0)), comm.allreduce(handed.sum(axis=0)),
                       rtol=1e-12, atol=1e-12)
    reference = run(CoupledSoftWetting(conforming, comm))
    assert obs["ridge_height_over_ell"] == pytest.approx(reference["ridge_height_over_ell"],
                                                         rel=1e-3)
    assert obs["z_cl"] == pytest.approx(reference["z_cl"], abs=1e-4)
