"""Fluid rung 4 (VALIDATION.md): a planar drop on a rigid wall with the wall energy of angle θ
relaxes to the circular cap of the same area, A = R²(θ - sinθ cosθ)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import pytest
from mpi4py import MPI

from soft_wetting.fluid import observables as obs
from soft_wetting.testing.fluid_cases import relax_adaptively, wetting_drop

W, H, R0 = 1.5, 1.0, 0.5


def relax_drop(theta_deg: float, h: float, eps: float, t_end: float, viscosity: float = 1.0):
    """Half drop (symmetry x = 0) on the wall y = 0, started as a semicircle (90°) of radius R0;
    l_D = √(Mη) = ε; adaptive linearised steps. Returns the solver and the mass drift."""
    solver = wetting_drop(MPI.COMM_WORLD, W, H, h, eps, theta_deg, R0, viscosity)
    mass0 = solver.mass()
    relax_adaptively(solver, t_end)
    return solver, solver.mass() - mass0


@pytest.mark.parametrize("theta", [60.0, 120.0])
def test_drop_relaxes_to_cap(theta):
    """Measured at h = ε = 0.04, t = 30 (docs/fluid.md, "Drops on a rigid wall"): θ = 60°: angle
    −0.14°, R −0.15 %, max|u| 9.8e-5; θ = 120°: +0.26°, R −1.5 % (the ε/R ≈ 0.1 diffuse-interface
    offset), max|u| 3.3e-5. Asserted at ≈ 2–2.5× the larger of each: angle within 0.6°, radius
    within 3 %, the drop at rest (max|u| < 2.5e-4 γ/η; the initial speed is ~1e-2), mass to
    round-off."""
    solver, drift = relax_drop(theta, 0.04, 0.04, 30.0)
    cap = obs.planar_cap(solver)  # the definition the fluid run's summary reports
    assert abs(cap.angle_deg - theta) < 0.6
    assert abs(cap.radius_error) < 0.03
    assert obs.max_speed(solver) < 2.5e-4
    assert abs(drift) < 1e-12
    solver.destroy()


@pytest.mark.serial
def test_shipped_drop_scene_summary_carries_the_cap(tmp_path):
    """`soft-wetting run demos/scenes/drop_on_wall.toml`, as a user runs it (a subprocess), with
    only output overrides (no fields, no figures: the physics is the shipped scene's). Its
    summary's cap radius is `planar_cap`'s, against the cap of the drop's area at θ = 60°.

    docs/fluid.md ("Drops on a rigid wall") gives the measured error of this run; the radius
    tolerance is about 2× that, the angle's 2× its fitted error. The summary's former expected
    radius, from ∫(1 + c)/2, was 3.8 % off and fails here.
    """
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root)}
    done = subprocess.run(
        [sys.executable, "-m", "soft_wetting", "run", str(root / "demos/scenes/drop_on_wall.toml"),
         "--out", str(tmp_path), "--set", "output.fields_every=0", "--set", "output.figures=false"],
        capture_output=True, text=True, env=env, timeout=880)
    assert done.returncode == 0, done.stderr[-2000:]
    (path,) = tmp_path.glob("drop_on_wall-*/summary.json")
    summary = json.loads(path.read_text())
    final = summary["final"]
    assert summary["status"] == "end_time"
    assert abs(final["cap_radius"] / final["cap_radius_expected"] - 1.0) < 0.03
    assert final["cap_radius_error"] == pytest.approx(
        final["cap_radius"] / final["cap_radius_expected"] - 1.0, rel=1e-12)
    assert abs(final["cap_angle_deg"] - 60.0) < 1.0
    assert final["max_speed"] < 1e-4  # at rest (the initial speed is ~1e-2)
