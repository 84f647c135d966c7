"""Every driver fails the same way, through `run_scene`, on a tiny solid-only scene (seconds):
a solver failure leaves summary.json with status "failed", the cause and the last checkpoint;
a wall without surface tension (α_s = 0) finishes and reports the analytic reference as not
applicable instead of crashing after the time loop."""

import json
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import pytest

from soft_wetting.config import load_scene
from soft_wetting.errors import SolverError
from soft_wetting.run import run_scene
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer

pytestmark = pytest.mark.timeout(120)

SCENE = Path(__file__).resolve().parents[2] / "demos" / "scenes" / "solid_moving_traction.toml"
TINY = ("mesh.contact_line_size_over_ell=0.2", "mesh.bulk_size_over_ell=8.0",
        "time.dt_over_tau=0.25", "time.end_time_over_tau=1.0", "forcing.speed_ratio=2.0",
        "output.fields_every=0", "output.figures=false")


def test_solver_failure_writes_a_failed_summary_with_cause_and_checkpoint(
        comm, mpi_tmp_path, monkeypatch):
    original = KelvinVoigtLayer.solve
    calls = {"n": 0}

    def flaky(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 1:  # the first lab-frame step succeeds, the second fails for good
            raise SolverError("solid: KSP diverged, reason -3 (injected)")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(KelvinVoigtLayer, "solve", flaky)
    scene = load_scene(SCENE, overrides=(*TINY, "time.adaptive=false"))
    with pytest.raises(SolverError, match="injected"):
        run_scene(scene, out=mpi_tmp_path, comm=comm)
    comm.barrier()
    (run_dir,) = [p for p in mpi_tmp_path.iterdir() if p.is_dir()]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["driver"] == "solid_only"
    assert summary["cause"].startswith("SolverError: step 2 at t = 0.25 τ failed")
    assert summary["cause"].endswith("(injected); checkpoint at step 1 in "
                                     f"{run_dir / 'checkpoint'}")
    assert summary["checkpoint"] == {"step": 1, "t_over_tau": pytest.approx(0.25),
                                     "folder": str(run_dir / "checkpoint" / "step_00000001")}
    assert (run_dir / "checkpoint" / "step_00000001" / f"rank_{comm.rank}.h5").is_file()


def test_solid_without_surface_tension_finishes(comm, mpi_tmp_path):
    scene = load_scene(SCENE, overrides=(*TINY, "solid.surface_tension=0",
                                         "output.figures=true"))
    summary = run_scene(scene, out=mpi_tmp_path, comm=comm)
    assert summary["status"] == "end_time" and summary["steps"] == 4
    assert summary["alpha_s"] == 0.0
    assert summary["analytic_reference"] == ("not applicable: α_s = 0 "
                                             "(solid.surface_tension = 0)")
    assert "analytic_phi_rad" not in summary and "figures" not in summary  # figures drawn
    path = Path(summary["run_directory"])
    if comm.rank == 0:
        assert json.loads((path / "summary.json").read_text())["status"] == "end_time"
        assert (path / "figures" / "solid_profile.png").stat().st_size > 1000


def test_coupled_reference_not_applicable_at_zero_surface_tension(comm, mpi_tmp_path):
    """The coupled driver's summary and figures at α_s = 0 (no coupled solve: the pieces)."""
    from soft_wetting.coupling.driver import analytic_reference
    from soft_wetting.coupling.output import draw_figures
    from soft_wetting.io.rundir import RunDirectory

    coupled = SCENE.parent / "soft_wetting.toml"
    assert "analytic_phi_tip_deg" in analytic_reference(load_scene(coupled))
    scene = load_scene(coupled, overrides=("solid.surface_tension=0",))
    assert analytic_reference(scene) == {
        "analytic_reference": "not applicable: α_s = 0 (solid.surface_tension = 0)"}
    rd = RunDirectory.create(scene, comm, root=mpi_tmp_path)
    metrics = rd.metrics()
    for step in range(4):
        metrics.append({"t_over_tau": 0.1 * step, "z_cl": 1.0 + 0.1 * step, "v_cl": 1.0,
                        "phi_iso_deg": 2.0 + step})
    summary = {"speed_ratio": 1.0, "alpha_s": 0.0, "eps_over_ell": 0.1,
               **analytic_reference(scene)}
    assert rd.draw(draw_figures, rd, summary) is None  # drawn, without the analytic lines
    rd.close()
    if comm.rank == 0:
        assert (rd.figures_dir / "rotation_and_contact_line.png").stat().st_size > 1000
