"""The tube meniscus at a contact angle θ ≠ 90° (issue 11, C7/C8 follow-up).

Started from the flat meniscus, the wetting condition at θ = 30° asks the interface at the wall
to turn by 60° within one cell: the linearised step, one Newton step from that state, threw c
into [−5.7, 4.2]. The run now starts from the equilibrium cap (`meniscus_distance`): a sphere
meeting the wall at θ through the liquid, the contact line at z_m. Here: its geometry, its
initial isoline angle on the mesh, and a few fluid-only steps on the tiny tube that stay bounded
and keep the angle.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
from mpi4py import MPI

from soft_wetting.config import load_scene
from soft_wetting.fluid import observables as obs
from soft_wetting.fluid.scene import build_problem, meniscus_depth, meniscus_distance

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "coupling"))
from test_coupled_run import TINY  # noqa: E402  (the same tiny tube)

R, Z_M = 4.0, 6.0  # the tiny tube: radius and meniscus height in ℓ
EPS = 0.125  # ε/ℓ of the tiny tube, also its cell size at the meniscus
# the refined band must hold the deepest cap tested (θ = 30°/150°: 2.31ℓ)
BAND = "mesh.interface_band_over_ell=2.4"


def wall_angle(points: np.ndarray) -> float:
    """θ (degrees, through the liquid below) where the circle fitted to the isoline meets the
    wall r = R: the angle between the downward wall and the interface's inward tangent."""
    xc, zc, rho = obs.fit_circle(points)
    roots = zc + np.array([-1.0, 1.0]) * math.sqrt(max(rho**2 - (R - xc) ** 2, 0.0))
    z_w = roots[np.argmin(np.abs(roots - Z_M))]
    n = np.array([R - xc, z_w - zc]) / rho
    t = np.array([n[1], -n[0]])
    t = t if t[0] < 0.0 else -t  # the tangent pointing into the tube
    return math.degrees(math.acos(-t[1]))


@pytest.mark.parametrize("theta", [30.0, 60.0, 120.0, 150.0])
def test_cap_meets_the_wall_at_theta_with_the_liquid_below(theta):
    """d = 0 at the contact point (R, z_m), ∂_r d = cos θ there (so tanh(d/√2ε) satisfies the
    wetting condition at once), |∇d| = 1, liquid (d > 0) at the inlet, ambient at the outlet,
    and for θ < 90° the liquid climbs the wall: the apex lies below the contact line by
    R(1 − sin θ)/|cos θ|."""
    h = 1e-6
    d = lambda r, z: float(meniscus_distance(np.array([r]), np.array([z]), R, Z_M, theta)[0])  # noqa: E731
    assert abs(d(R, Z_M)) < 1e-12
    d_r = (d(R + h, Z_M) - d(R - h, Z_M)) / (2 * h)
    d_z = (d(R, Z_M + h) - d(R, Z_M - h)) / (2 * h)
    assert d_r == pytest.approx(math.cos(math.radians(theta)), abs=1e-8)
    assert math.hypot(d_r, d_z) == pytest.approx(1.0, abs=1e-8)
    assert d(2.0, 0.0) > 3.0 and d(2.0, 12.0) < -3.0
    apex = Z_M - math.copysign(meniscus_depth(R, theta), 90.0 - theta)
    assert abs(d(0.0, apex)) < 1e-12
    assert d(0.0, apex - 0.1) > 0.0 > d(0.0, apex + 0.1)


def test_ninety_degrees_is_the_flat_meniscus_exactly():
    """No trajectory of the θ = 90° scenes changes: the distance is z_m − x[1], bit for bit."""
    z = np.linspace(0.0, 12.0, 97)
    r = np.linspace(0.0, R, 97)
    assert np.array_equal(meniscus_distance(r, z, R, Z_M, 90.0), Z_M - z)


def tiny_tube(theta, *extra):
    scene = load_scene(overrides=[*TINY, "solid.model=rigid", BAND,
                                  f"fluid.contact_angle_deg={theta!r}", *extra])
    return build_problem(scene, MPI.COMM_WORLD).solver


@pytest.mark.parametrize("theta, kind", [(30.0, "axisymmetric"), (150.0, "axisymmetric"),
                                         (60.0, "planar")])
def test_initial_isoline_meets_the_wall_at_theta(theta, kind):
    """The P1 interpolant's c = 0 isoline is the cap to O(h²/ρ) in position (c is odd about
    the interface, so the linear crossing errs only through the cap's curvature 1/ρ); the
    circle fitted over the whole cap meets the wall at θ within 0.08°, 3× the largest error
    measured (0.026° at 30°, 0.001° at 150°, 0.008° at 60°). The planar channel (V̄ > 0, or
    it would be a drop) starts from the circular arc of the same formula. Started flat, the fit
    would give 90°."""
    solver = tiny_tube(theta, f"geometry.kind={kind}", "forcing.speed_ratio=0.3")
    assert wall_angle(obs.isoline_points(solver)) == pytest.approx(theta, abs=0.08)
    lo, hi = solver.c_bounds()
    assert -1.0 <= lo and hi <= 1.0


# θ → (|c| − 1, |θ_fit − θ|) measured over the three steps below, 1 rank. The overshoot is
# there from the first step and stays (the θ = 30° tube, held at V̄ = 0, settles about 1.2°
# above θ at this h = ε: the wetting condition's discretisation error, docs/reliability.md)
MEASURED = {30.0: (0.065, 0.57), 60.0: (0.0134, 0.37), 150.0: (0.067, 0.79)}


@pytest.mark.parametrize("theta", sorted(MEASURED))
def test_meniscus_far_from_ninety_stays_bounded_and_keeps_theta(theta):
    """A fluid-only tiny tube at θ, V̄ = 0.3, three linearised steps of 0.05τ from the cap:
    c stays within 1 + 2.5× the measured overshoot (the overshoot sits at a wall node in the
    ambient for θ < 90°, in the liquid for θ > 90°, and is there from the first step), the
    mass balance closes, and the fitted wall angle stays within 2.5× its measured deviation
    from θ (the cap relaxes its diffuse profile, the advancing contact line tilts it little)."""
    solver = tiny_tube(theta, "forcing.speed_ratio=0.3")
    excess, angle_dev = MEASURED[theta]
    mass0, outflow = solver.mass(), 0.0
    for _ in range(3):
        solver.solve(0.05)
        outflow += 0.05 * solver.boundary_flux()
        solver.advance()
        lo, hi = solver.c_bounds()
        assert -1.0 - 2.5 * excess <= lo and hi <= 1.0 + 2.5 * excess, (lo, hi)
    assert abs(solver.mass() - mass0 + outflow) < 1e-9 * abs(mass0)
    assert wall_angle(obs.isoline_points(solver)) == pytest.approx(theta, abs=2.5 * angle_dev)


def test_cap_through_coarse_cells_stops_cleanly_naming_the_phase_field(mpi_tmp_path, comm,
                                                                       monkeypatch):
    """The finding's scene: the 30° cap (2.31ℓ deep) on the tiny tube's default band (0.5ℓ)
    crosses cells up to 4ε wide, and the first linearised step throws c into [−3.6, 2.0]. The
    fluid driver refuses a c beyond ±(1 + C_WILD) with fixed Δt too: a clean stop at step 1,
    nothing accepted, the step-0 checkpoint and a failed summary (before, the run went on).
    The run warned first that the cap leaves the band, naming the key and the depth."""
    import json

    from soft_wetting.errors import SolverError
    from soft_wetting.reporting import LOG
    from soft_wetting.run import run_scene

    warned = []
    monkeypatch.setattr(LOG, "warning", lambda msg, *args: warned.append(msg % args))

    scene = load_scene(overrides=[*TINY, "solid.model=rigid", "forcing.speed_ratio=0.3",
                                  "fluid.contact_angle_deg=30.0", 'output.run_id="wild"',
                                  "time.end_time_over_tau=0.1"])
    with pytest.raises(SolverError, match=r"phase field left \[-1\.5, 1\.5\]") as info:
        run_scene(scene, out=mpi_tmp_path, comm=comm)
    assert "step 1 at t = 0" in str(info.value) and "checkpoint at step 0" in str(info.value)
    summary = json.loads((mpi_tmp_path / "wild" / "summary.json").read_text())
    assert summary["status"] == "failed" and "phase field left" in summary["cause"]
    assert summary["checkpoint"]["step"] == 0
    assert any("mesh.interface_band_over_ell = 0.5" in w and "≥ 2.31" in w for w in warned), warned
