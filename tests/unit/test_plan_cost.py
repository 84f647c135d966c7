"""The graded size field, the a-priori cell count, and what `validate` says a run needs."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from soft_wetting.config import load_scene, scene_warnings
from soft_wetting.mesh.sizing import MeshSizes, SizeField, scene_sizes, tube_size_field
from soft_wetting.plan_cost import (
    FINITE_STEP_FACTOR,
    SOLID_REUSE_STEP_FACTOR,
    SPEED_UP_2_RANKS,
    DomainCheck,
    Machine,
    cost_warnings,
    domain_check,
    domain_warnings,
    estimate,
    ideal_cells,
    speed_up,
)

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "demos" / "scenes"
# the paper scene as it was before the grading: 0.05ℓ over the whole meniscus along its 20ℓ path
OLD_PAPER_MESH = ["mesh.interface_far_size_over_ell=0.05", "mesh.wall_grading=0",
                  "mesh.refine_radius_over_ell=3"]


def test_grading_keeps_the_contact_line_fine_and_coarsens_the_meniscus_and_wall():
    R, L, zm = 26.0, 200.0, 100.0
    graded = MeshSizes(contact_line=0.05, interface=0.05, wall=0.2, bulk=2.0, refine_radius=2.0,
                       interface_far=0.1, wall_grading=0.1)
    field = tube_size_field(R, L, zm, graded)
    assert field(R, zm) == pytest.approx(0.05)  # contact line
    assert field(R + 1.5, zm) == pytest.approx(0.05)  # the ridge, in the solid
    assert field(R - 2.0, zm) == pytest.approx(0.05)  # meniscus next to the wall
    assert field(R - 2.2, zm) == pytest.approx(0.05 + 0.25 * 0.2)  # grows at the grading ...
    assert field(0.0, zm) == pytest.approx(0.1)  # ... to the far size on the axis
    assert field(R, zm + 10.0) == pytest.approx(0.2 + 0.1 * 10.0)  # wall away from the line
    assert field(R, zm - 10.0) == pytest.approx(0.2 + 0.1 * 10.0)
    assert field(R, 0.0) == pytest.approx(2.0)  # capped by the bulk size
    # the defaults of the new keys are the ungraded field: the meniscus fine up to the axis
    default = tube_size_field(R, L, zm, MeshSizes(contact_line=0.05, interface=0.05, wall=0.2,
                                                  bulk=2.0, refine_radius=2.0))
    assert default(0.0, zm) == pytest.approx(0.05)
    assert default(R, 0.0) == pytest.approx(0.2)


def test_ideal_cell_count_integrates_the_size_field():
    uniform = SizeField(0.5, 0.25)
    # 10 × 4 at h = 0.5: 40 / (√3/4 · 0.25) equilateral cells, exactly for a constant size
    assert ideal_cells(uniform, 0.0, 10.0, 0.0, 4.0) == pytest.approx(40 / (math.sqrt(3) / 16))
    graded = SizeField(2.0, 0.25).with_segment((0.0, 5.0), (4.0, 5.0), 0.05, 0.5)
    n = 2000  # midpoint sum of 4/(√3 h²) on a grid finer than the smallest size
    x, y = np.meshgrid((np.arange(n) + 0.5) * 4.0 / n, (np.arange(n) + 0.5) * 10.0 / n)
    h = graded.evaluate(np.column_stack([x.ravel(), y.ravel()]))
    brute = float(np.sum(4.0 / (math.sqrt(3) * h**2))) * 40.0 / n**2
    # the quadtree accepts boxes where 1/h² varies by < 50 %: measured −0.2 % from the brute sum
    assert ideal_cells(graded, 0.0, 4.0, 0.0, 10.0) == pytest.approx(brute, rel=0.005)


def test_the_old_paper_scene_does_not_fit_and_the_graded_one_does():
    machine = Machine(memory_bytes=24e9, cores=2)  # the workstation of the issue
    old = estimate(load_scene(SCENES / "soft_wetting.toml", OLD_PAPER_MESH))
    # the user's run of the old scene built 3.0 M fluid and 0.39 M solid dofs (issue 13)
    assert old.fluid_dofs == pytest.approx(3.0e6, rel=0.15)
    assert old.solid_dofs == pytest.approx(0.39e6, rel=0.15)
    (warning,) = cost_warnings(old, machine)
    assert "GB but this machine has 24 GB" in warning and "mesh.interface_far" in warning
    for name in ("soft_wetting", "paper_point"):
        graded = estimate(load_scene(SCENES / f"{name}.toml"))
        assert graded.fluid_dofs < old.fluid_dofs / 2
        assert cost_warnings(graded, machine) == []


def test_validate_prints_the_cost_and_warns_when_it_will_not_fit():
    cmd = [sys.executable, "-m", "soft_wetting", "validate", str(SCENES / "soft_wetting.toml")]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert "cost (a-priori" in out and "dofs (P1 c, P1 μ, P2 u, P1 p)" in out
    assert "memory        : ≈" in out and "time per step : ≈" in out and "domain        :" in out
    # its one warning: the 20ℓ path ends with the meniscus's 2.9ℓ bulge outside the band
    (warning,) = [ln for ln in out.splitlines() if "warning" in ln]
    assert "bulge 2.9 ℓ" in warning and "mesh.refine_travel_over_ell ≥ 22.9" in warning
    # 0.05ℓ everywhere in the paper's tube: ≈ 30 M dofs, more than any machine here
    big = subprocess.run([*cmd, "--set", "mesh.bulk_size_over_ell=0.05"], capture_output=True,
                         text=True, check=True).stdout
    assert "warning: the run needs ≈" in big


def test_the_scene_keys_reach_the_size_field():
    graded = scene_sizes(load_scene(SCENES / "soft_wetting.toml"))
    assert (graded.interface_far, graded.wall_grading, graded.travel) == (0.1, 0.1, 20.0)
    default = scene_sizes(load_scene())
    assert (default.interface_far, default.wall_grading) == (None, 0.0)


def test_the_clamped_ends_must_clear_the_meniscus_by_four_thicknesses():
    # the default tube (h_s = 26ℓ, L = 210ℓ, meniscus half-way) at V̄ = 1 for 20τ: the meniscus
    # ends 85ℓ from the outlet end, below 4 h_s = 105ℓ; (20 + 105.3)/0.5 = 250.5ℓ = 9.52 mm pass
    scene = load_scene(overrides=["forcing.speed_ratio=1", "time.end_time_over_tau=20",
                                  "time.dt_over_tau=0.005", "time.dt_max_over_tau=0.005",
                                  "mesh.refine_travel_over_ell=23"])  # 20ℓ + the 2.9ℓ bulge
    dc = domain_check(scene)
    assert dc.frame == "lab" and dc.travel == pytest.approx(20.0)
    assert dc.ahead == pytest.approx(210.5 - 105.3 - 20, abs=0.1)
    (warning,) = scene_warnings(scene)
    assert "ahead of the meniscus" in warning and "geometry.length ≥ 0.00952 m" in warning
    fixed = load_scene(overrides=["forcing.speed_ratio=1", "time.end_time_over_tau=20",
                                  "time.dt_over_tau=0.005", "time.dt_max_over_tau=0.005",
                                  "mesh.refine_travel_over_ell=23",
                                  "geometry.length=0.00952"])
    assert scene_warnings(fixed) == []
    # the translating frame: nothing travels, but the wake (3 V̄τ) lies behind the meniscus
    translating = DomainCheck(frame="translating", length=220.0, meniscus_z=106.0, travel=0.0,
                              clamp=105.0, wake=3.0, ell=3.8e-5)
    (warning,) = domain_warnings(translating)
    assert "behind the meniscus is 103 ℓ" in warning and "geometry.length" in warning
    assert domain_warnings(DomainCheck(frame="translating", length=220.0, meniscus_z=108.0,
                                       travel=0.0, clamp=105.0, wake=3.0, ell=3.8e-5)) == []


def test_the_meniscus_sweep_keeps_every_cap_in_its_band():
    """A cap rotated by φ meets the wall at the contact line and has its apex R·tan(φ/2) ahead:
    with a 16° sweep every cap from flat to 16° lies in cells of the far size; a 25° cap does
    not; the solid beyond the wall is meshed as without the sweep."""
    R, L, zm, far = 66.0, 240.0, 120.0, 0.125
    sizes = dict(contact_line=0.05, interface=0.05, wall=0.2, bulk=2.0, refine_radius=2.0,
                 interface_far=far, wall_grading=0.1)
    swept = tube_size_field(R, L, zm, MeshSizes(**sizes, meniscus_sweep=16.0))
    flat = tube_size_field(R, L, zm, MeshSizes(**sizes))

    def cap(phi_deg, r, sign=1.0):
        phi = math.radians(phi_deg)
        radius = R / math.sin(phi)
        return zm + sign * (R * math.tan(phi / 2) - radius + math.sqrt(radius**2 - r**2))

    rs = np.linspace(0.0, R, 23)
    for phi in (1.0, 4.0, 9.5, 16.0):
        assert max(swept(r, cap(phi, r)) for r in rs) <= far + 1e-9, phi
    assert flat(0.0, cap(16.0, 0.0)) == pytest.approx(2.0)  # the bulk size without the sweep
    assert swept(0.0, cap(25.0, 0.0)) > 4 * far
    for point in ((R + 3.0, zm - 4.0), (R + 10.0, zm + 1.0), (R + 0.5, zm - 30.0)):
        assert swept(*point) == pytest.approx(flat(*point)), point
    # a receding meniscus bulges the other way
    receding = tube_size_field(R, L, zm, MeshSizes(**sizes, meniscus_sweep=-16.0))
    assert receding(0.0, cap(12.0, 0.0, -1.0)) <= far + 1e-9
    assert receding(0.0, cap(12.0, 0.0)) > 4 * far


def test_validate_warns_when_the_meniscus_bulges_out_of_its_band():
    # the paper point: R = 66ℓ, V̄ = 1 beyond the model's maximum, whose φ_w = 12.6° bulges
    # the meniscus 66·tan(6.3°) = 7.3ℓ ahead of the contact line
    point, flat = SCENES / "paper_point.toml", "mesh.meniscus_sweep_deg=0"
    (warning,) = scene_warnings(load_scene(point, [flat]))
    assert "bulge 7.26 ℓ" in warning and "mesh.meniscus_sweep_deg ≥ 13" in warning
    assert scene_warnings(load_scene(point)) == []  # the shipped scene sweeps 13°
    # below the maximum the bulge is the model's φ_w at V̄: 7.94° at V̄ = 0.3
    (slow,) = scene_warnings(load_scene(point, [flat, "forcing.speed_ratio=0.3"]))
    assert "φ_w ≈ 7.94°" in slow and "mesh.meniscus_sweep_deg ≥ 8" in slow
    # the sweep adds cells: the estimate grows with it (0.24 M → 0.68 M fluid dofs at 13°)
    swept, unswept = estimate(load_scene(point)), estimate(load_scene(point, [flat]))
    assert swept.fluid_dofs > 2.5 * unswept.fluid_dofs


def test_validate_warns_of_the_bulge_in_a_planar_channel_too():
    # Fig. 4's channel (half-width 10ℓ): at V̄ = 1 the cap of φ_w = 12.6° reaches
    # 10·tan(6.3°) = 1.1ℓ ahead, beyond the flat band's 0.5ℓ. Left out of the check until the
    # twelfth session (tube only), it loaded the wall with 3.5× the meniscus's Laplace pressure
    # (docs/coupled.md, "The meniscus's pressure").
    # The shipped scene (and with it Fig. 4's sweep) holds the caps; its flat band does not.
    channel = SCENES / "paper_channel.toml"
    wide = ["geometry.radius=3.8e-4", "forcing.speed_ratio=1"]
    flat = load_scene(channel, [*wide, "mesh.meniscus_sweep_deg=0"])
    (warning,) = [w for w in scene_warnings(flat) if "bulge" in w]
    assert "bulge 1.1 ℓ" in warning and "mesh.meniscus_sweep_deg ≥ 13" in warning
    assert not [w for w in scene_warnings(load_scene(channel, wide)) if "bulge" in w]


def test_a_solid_that_reuses_its_factors_plans_cheaper_steps_in_the_translating_frame():
    channel = SCENES / "paper_channel.toml"
    reuse = estimate(load_scene(channel))  # the scene reuses the solid's factors
    fresh = estimate(load_scene(channel, ["solver.solid_factorisation=fresh"]))
    assert reuse.fluid_dofs == fresh.fluid_dofs
    assert reuse.seconds_per_step == pytest.approx(SOLID_REUSE_STEP_FACTOR
                                                   * fresh.seconds_per_step)
    lab = ["frame.kind=lab", "mesh.refine_travel_over_ell=3"]  # no measured ratio in the lab
    lab_reuse = estimate(load_scene(channel, lab))
    lab_fresh = estimate(load_scene(channel, [*lab, "solver.solid_factorisation=fresh"]))
    assert lab_reuse.seconds_per_step == lab_fresh.seconds_per_step


def test_the_finite_strain_wall_plans_its_measured_dearer_steps_in_either_frame():
    stick_slip = SCENES / "stick_slip.toml"  # translating, fresh factors
    for frame in ("translating", "lab"):
        extra = [] if frame == "translating" else ["frame.kind=lab",
                                                  "mesh.refine_travel_over_ell=3"]
        linear = estimate(load_scene(stick_slip, extra))
        finite = estimate(load_scene(stick_slip, [*extra, "solid.kinematics=finite"]))
        assert finite.fluid_dofs == linear.fluid_dofs
        assert finite.seconds_per_step == pytest.approx(FINITE_STEP_FACTOR[frame]
                                                        * linear.seconds_per_step)


def test_other_rank_counts_scale_by_the_measured_speed_up():
    assert speed_up(5e4, 1) == 1.0
    # the measured points, held at the ends, interpolated in log dofs between them
    for dofs, gain in SPEED_UP_2_RANKS:
        assert speed_up(dofs, 2) == pytest.approx(gain)
    assert speed_up(1e3, 2) == pytest.approx(SPEED_UP_2_RANKS[0][1])
    assert speed_up(1e7, 2) == pytest.approx(SPEED_UP_2_RANKS[-1][1])
    (n0, s0), (n1, s1) = SPEED_UP_2_RANKS[:2]
    assert speed_up(math.sqrt(n0 * n1), 2) == pytest.approx(0.5 * (s0 + s1))
    assert speed_up(5e4, 8) == pytest.approx(4 * speed_up(5e4, 2))  # ideal beyond 2 ranks
    # so a small point is barely faster on 2 ranks: two 1-rank points side by side do more
    scene = load_scene(SCENES / "stick_slip.toml")
    one, two = estimate(scene, 1), estimate(scene, 2)
    assert one.seconds_per_step / two.seconds_per_step == pytest.approx(
        speed_up(one.fluid_dofs, 2))
    assert one.seconds_per_step < 1.35 * two.seconds_per_step
