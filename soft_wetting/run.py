"""Run a scene: derive its physics plan, make the run directory, hand it to the plan's driver.

Drivers own the time loops and live beside their physics: `soft_wetting.solid.driver` (a solid
under a prescribed load), `soft_wetting.fluid.driver` (rigid walls), `soft_wetting.coupling.driver`
(the coupled soft-wetting run). Each is `run(scene, rundir, comm, restart=False) -> dict`.
"""

from __future__ import annotations

import importlib
from pathlib import Path

from soft_wetting.config.loader import scene_warnings
from soft_wetting.config.schema import Scene
from soft_wetting.errors import SceneError
from soft_wetting.plan import physics_plan
from soft_wetting.reporting import LOG

DRIVERS = {
    "solid_only": "soft_wetting.solid.driver",
    "fluid_only": "soft_wetting.fluid.driver",
    "coupled": "soft_wetting.coupling.driver",
}


def run_scene(scene: Scene, out: str | Path | None = None, restart: bool = False,
              comm=None, driver_options: dict | None = None) -> dict:
    """Run `scene`; return the summary (also written to summary.json).

    `driver_options` are handed to the plan's driver (e.g. the coupled driver's
    ``extra_observables``), so a study adds its measures without patching the package.

    Any exception in the driver leaves summary.json with status "failed", the cause (the
    exception's class and message) and the last checkpoint, then propagates.
    """
    plan = physics_plan(scene)
    if plan.kind == "nothing":
        raise SceneError("the scene simulates nothing: fluid.model = 'none' and no deformable "
                         "solid with a load")
    driver = importlib.import_module(DRIVERS[plan.kind])
    import soft_wetting._petsc  # noqa: F401

    from mpi4py import MPI

    from soft_wetting.io.rundir import RunDirectory

    comm = comm or MPI.COMM_WORLD
    rundir = RunDirectory.create(scene, comm, root=out, resume=restart)
    LOG.info("run directory %s (%d rank%s)", rundir.path, comm.size, "s" if comm.size > 1 else "")
    for line in plan.describe():
        LOG.info("plan: %s", line)
    for warning in scene_warnings(scene) if comm.rank == 0 else ():  # once, not once per rank
        LOG.warning("warning: %s", warning)
    try:
        summary = driver.run(scene, rundir, comm, restart=restart, **(driver_options or {}))
    except Exception as exc:
        # the one failure path of every driver: a sweep tells a failed point from a stopped one
        if not rundir.failure_written:
            rundir.write_failure(exc, {"driver": plan.kind, "ranks": comm.size})
        raise
    finally:
        rundir.close()
    summary = dict(summary or {})
    summary["run_directory"] = str(rundir.path)
    return summary

