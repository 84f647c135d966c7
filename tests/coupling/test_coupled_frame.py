"""The coupled run in a translating frame (`frame.kind = "translating"`, issue 13).

On the tiny tube (`soft_wetting.testing.cases.TINY`): at V_f = 0 the translating system is the lab
system to round-off (the same step, the solid's transport rows reducing to d^{n+1} = d^n + Δt v);
at V_f = V̄ the contact line stays in the mesh while it advances in the lab, the wall the fluid sees
moves at −V_f, and ∫c is balanced through the shifted inflow. The frame controller itself is a
pure object (`coupling.frame.FrameMotion`), tested on prescribed contact-line paths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_wetting.coupling.frame import FrameMotion
from soft_wetting.testing.cases import tiny_scene

DT = 0.05  # τ, the tiny tube's fixed step
VOLUME = 4.0**2 / 2 * 12.0  # ∫ r dr dz over the fluid: the scale of the ∫c balance


def advance(system, steps: int, dt: float = DT) -> list[dict]:
    rows, t = [], 0.0
    for _ in range(steps):
        system.try_step(t, dt)
        system.accept()
        t += dt
        rows.append(system.observables())
    return rows


def test_at_rest_the_translating_frame_is_the_lab_frame(comm):
    from mpi4py import MPI

    from soft_wetting.coupling.system import CoupledSoftWetting

    states = {}
    for kind in ("lab", "translating"):
        system = CoupledSoftWetting(tiny_scene("forcing.speed_ratio=1.0",
                                               f"frame.kind={kind}"), comm)
        if kind == "translating":  # a frame held at rest
            system.frame = FrameMotion("fixed", 0.0, home=system.frame.home)
        rows = advance(system, 6)
        states[kind] = (rows[-1], system.fluid.x_old.x.array.copy(),
                        system.solid.d_n.x.array.copy())
    (lab, fluid_lab, solid_lab), (tr, fluid_tr, solid_tr) = states["lab"], states["translating"]
    # measured on 1 rank: fluid state 1.8e-12, solid 8.5e-15 (of a 0.1ℓ ridge); on 2 ranks
    # MUMPS's parallel round-off reaches ~5e-11 relative (test_fluid restart tests)
    def largest(a):  # over every rank (a rank may hold no solid dof)
        return comm.allreduce(float(np.abs(a).max()) if a.size else 0.0, op=MPI.MAX)

    assert largest(fluid_tr - fluid_lab) < 2e-10
    assert largest(solid_tr - solid_lab) < 2e-10 * largest(solid_lab)
    for key in ("z_cl", "phi_iso_deg", "phi_ridge_tip_deg", "ridge_height_over_ell"):
        assert tr[key] == pytest.approx(lab[key], rel=1e-8), key


@pytest.fixture(scope="module")
def translating_run():
    """V̄ = 1 with V_f = V̄ for 10 steps (0.5τ): the rows and the system."""
    from mpi4py import MPI

    from soft_wetting.coupling.system import CoupledSoftWetting

    system = CoupledSoftWetting(tiny_scene("forcing.speed_ratio=1.0",
                                           "frame.kind=translating"), MPI.COMM_WORLD)
    return system, advance(system, 10)


def test_the_meniscus_stays_in_the_mesh_and_advances_in_the_lab(translating_run):
    system, rows = translating_run
    assert system.frame_position == pytest.approx(10 * DT * 1.0)
    assert system.solid.frame_position == system.frame_position  # one sum, in one order
    home = system.frame.home
    for r in rows:
        assert r["frame_velocity"] == 1.0
        assert r["z_cl"] == pytest.approx(r["z_cl_mesh"] + r["frame_position"], abs=1e-12)
    # the contact line starts at rest on the wall, so it lags the frame while the ridge builds:
    # measured z_cl_mesh − home = −0.2ℓ after 0.5τ, z_cl − 6ℓ = +0.3ℓ in the lab
    assert rows[-1]["z_cl"] - home > 0.15
    assert -0.4 < rows[-1]["z_cl_mesh"] - home < 0.0
    # the lab speed is what a user measures: between 0 and V̄ while the contact line brakes
    assert 0.2 < rows[-1]["v_cl"] < 1.0


def test_the_fluid_sees_the_wall_move_at_minus_v_f(translating_run):
    from mpi4py import MPI

    system, _ = translating_run
    comm = system.comm
    wall = system.fluid.wall_velocity.x.array.reshape(-1, 2)[
        system.fluid.wall_dofs[::2] // 2]
    # tangential (z) wall velocity: −V_f plus the wall's own ḋ_z (≲ 0.1 here)
    assert np.all(np.abs(wall[:, 1] + 1.0) < 0.3)
    assert np.all(np.abs(wall[:, 0]) < 0.3)
    inflow = system.fluid.inflow.x.array.reshape(-1, 2)[:, 1]  # every node of the field
    low = comm.allreduce(float(inflow.min()), op=MPI.MIN)
    high = comm.allreduce(float(inflow.max()), op=MPI.MAX)
    # the lab Poiseuille 2V̄(1 − r²/R²) minus V_f: from −V_f at the wall to V̄ on the axis
    assert low == pytest.approx(-1.0, abs=1e-9)
    assert high == pytest.approx(1.0, abs=1e-9)


def test_the_phase_field_balance_holds_in_the_frame(translating_run):
    _, rows = translating_run
    # the ends let c in and out through the shifted profile (in at the inlet's axis, out near
    # its wall). Measured |drift| ≤ 3.5e-4 VOLUME over the 10 steps; the lab frame drifts as
    # much (1.6e-4 against 1.9e-4 VOLUME over 0.5τ at Δt = 0.025τ, where both can run), and an
    # inflow left unshifted would add V_f·R²/2·t ≈ 4e-2 VOLUME
    assert max(abs(r["mass_drift"]) for r in rows) < 1e-3 * VOLUME
    assert all(r["c_max"] < 1.01 and r["c_min"] > -1.01 for r in rows)


# ------------------------------------------------------------------ the frame controller
def path(frame: FrameMotion, z_lab, dt: float = 0.01):
    """Drive the controller along a prescribed lab contact-line path z_lab(t); returns V_f(t)."""
    frame.start(0.0, z_lab(0.0) - frame.position)
    out, t = [], 0.0
    for _ in range(int(round(5.0 / dt))):
        t += dt
        frame.accepted(t, dt, z_lab(t) - (frame.position + frame.velocity * dt))
        out.append((t, frame.velocity, z_lab(t) - frame.position))
    return np.array(out)


def test_the_mean_frame_moves_at_the_imposed_speed():
    frame = FrameMotion("mean", 2.0, home=6.0)
    v = path(frame, lambda t: 6.0 + 1.5 * t)  # the contact line lags: the frame does not care
    assert np.all(v[:, 1] == 2.0)
    assert frame.position == pytest.approx(10.0)


def test_the_following_frame_catches_a_steady_contact_line_without_offset():
    frame = FrameMotion("contact_line", 2.0, home=6.0, follow_time=0.2)
    v = path(frame, lambda t: 6.0 + 1.5 * t)
    # after 25 follow times: V_f = v_cl and the contact line back home (decay e^{-25})
    assert v[-1, 1] == pytest.approx(1.5, rel=1e-6)
    assert v[-1, 2] == pytest.approx(6.0, abs=1e-6)


def test_the_following_frame_keeps_a_stick_slip_contact_line_near_home():
    """A stick-slip path: pinned for 0.4τ, then a slip at 10 V̄ for 0.04τ (mean V̄ = 1)."""
    period, slip = 0.44, 0.04

    def z_lab(t):
        k, phase = divmod(t, period)
        return 6.0 + k * 0.4 + max(0.0, phase - (period - slip)) * 10.0

    follow = FrameMotion("contact_line", 1.0, home=6.0, follow_time=0.05)
    mean_speed = 0.4 / period
    mean = FrameMotion("mean", mean_speed, home=6.0)
    excursion = {name: np.abs(path(f, z_lab, dt=0.002)[:, 2] - 6.0).max()
                 for name, f in (("follow", follow), ("mean", mean))}
    # the mean frame lets the contact line wander by the jump less the frame's travel during
    # the slip (0.4 − V̄·0.04 = 0.364ℓ); the following frame halves that (measured 0.184ℓ at a
    # follow time of 0.05τ, 0.267ℓ at 0.1τ)
    assert excursion["mean"] == pytest.approx(0.4 - mean_speed * slip, rel=1e-6)
    assert excursion["follow"] < 0.6 * excursion["mean"]


def test_a_frame_started_at_rest_keeps_a_pinned_contact_line_home():
    """Behind a reservoir the contact line is pinned at first; a frame started at V̄ runs ahead
    of it and drags it back through the mesh (what cut the first steps of the V̄ = 10 reservoir
    point to 0.1·h/V̄); one started at rest does not move."""
    pinned = lambda t: 6.0  # noqa: E731
    at_mean = FrameMotion("contact_line", 10.0, home=6.0, follow_time=0.2)
    at_rest = FrameMotion("contact_line", 10.0, home=6.0, follow_time=0.2, initial_speed=0.0)
    drift = {name: np.abs(path(f, pinned, dt=0.01)[:, 2] - 6.0).max()
             for name, f in (("mean", at_mean), ("rest", at_rest))}
    # the drift obeys ë + 2ė/T + e/T² = 0 from ė(0) = −V̄ (critically damped): its largest
    # excursion is V̄·T/e = 0.736ℓ (0.755ℓ with steps of T/20)
    assert drift["mean"] == pytest.approx(10.0 * 0.2 / math.e, rel=0.05)
    assert drift["rest"] == 0.0 and at_rest.velocity == 0.0
    # "mean" ignores it: that frame moves at V̄ by definition
    assert FrameMotion("mean", 2.0, home=6.0, initial_speed=0.0).velocity == 2.0


def test_a_checkpointed_frame_continues_the_same_way():
    a = FrameMotion("contact_line", 1.0, home=6.0, follow_time=0.2)
    path(a, lambda t: 6.0 + 0.7 * t + 0.1 * math.sin(5 * t))
    b = FrameMotion("contact_line", 9.0, home=0.0)
    b.restore(a.state())
    for frame in (a, b):
        frame.accepted(5.01, 0.01, 6.2)
    assert (b.velocity, b.last_velocity, b.position, b.smoothed_speed) == (
        a.velocity, a.last_velocity, a.position, a.smoothed_speed)


def test_a_lost_contact_line_keeps_the_frame_velocity():
    frame = FrameMotion("contact_line", 1.0, home=6.0)
    frame.start(0.0, 6.0)
    assert math.isnan(frame.last_velocity)
    frame.accepted(0.1, 0.1, math.nan)
    assert frame.velocity == frame.last_velocity == 1.0
    assert frame.position == pytest.approx(0.1)
    with pytest.raises(ValueError, match="frame velocity"):
        FrameMotion("wobbly", 1.0, home=0.0)
