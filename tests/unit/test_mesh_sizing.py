"""The tube's size field follows the meniscus along its expected travel."""

import dataclasses

import pytest

from soft_wetting.config import load_scene
from soft_wetting.mesh.builders import tube_size_field
from soft_wetting.mesh.scene import sizes_from_scene
from soft_wetting.mesh.sizing import MeshSizes


def test_refinement_covers_the_travel_of_the_meniscus():
    R, L, zm = 5.0, 40.0, 10.0
    moving = MeshSizes(contact_line=0.1, interface=0.12, wall=0.5, bulk=2.0, refine_radius=1.0,
                       interface_band=0.5, travel=6.0)
    field = tube_size_field(R, L, zm, moving)
    for dz in (0.0, 1.7, 3.3, 6.0):  # everywhere on the path: contact line and meniscus sizes
        assert field(R, zm + dz) == pytest.approx(0.1)
        assert field(0.5 * R, zm + dz) == pytest.approx(0.12)
    assert field(0.5 * R, zm + 10.0) > 0.5  # beyond the path it grades out again
    resting = tube_size_field(R, L, zm, dataclasses.replace(moving, travel=0.0))
    assert resting(0.5 * R, zm + 3.3) > 0.5


def test_scene_travel_is_a_key_and_a_short_one_is_warned_about():
    from soft_wetting.config import scene_warnings

    small_steps = "time.dt_max_over_tau=0.01"  # 0.003ℓ per step: no time-step warning
    long_tube = "geometry.length=9e-3"  # the clamped ends ≥ 4 h_s from the meniscus (no warning)
    scene = load_scene(overrides=["forcing.speed_ratio=0.3", "time.end_time_over_tau=20",
                                  "mesh.interface_band_over_ell=0.75", small_steps, long_tube])
    sizes = sizes_from_scene(scene)
    assert sizes.travel == 0.0 and sizes.interface_band == 0.75
    # 0.3 × 20 = 6ℓ of travel against 0 + 3ℓ of refinement: warned, naming the key and the need
    # (and the meniscus's bulge, 1.8ℓ at R = 26ℓ, beyond the band: test_plan_cost.py)
    (warning,) = [w for w in scene_warnings(scene) if "travel V̄·end_time" in w]
    assert "mesh.refine_travel_over_ell ≥ 6" in warning
    # the path and the bulge at its end: 6 + 1.8ℓ
    covered = load_scene(overrides=["forcing.speed_ratio=0.3", "time.end_time_over_tau=20",
                                    "mesh.refine_travel_over_ell=8", small_steps, long_tube])
    assert sizes_from_scene(covered).travel == 8.0
    assert scene_warnings(covered) == []
    # in a translating frame the meniscus stays in its band: only its bulge to cover
    translating = load_scene(overrides=["forcing.speed_ratio=0.3", "time.end_time_over_tau=20",
                                        "frame.kind=translating", "mesh.meniscus_sweep_deg=9",
                                        small_steps, long_tube])
    assert scene_warnings(translating) == []


def test_a_time_step_that_moves_the_contact_line_far_is_warned_about():
    """V̄·Δt above 0.005ℓ per step: the rotations carry a time-step error (docs/coupled.md)."""
    from soft_wetting.config import scene_warnings

    # the meniscus's bulge (1.8ℓ at R = 26ℓ) covered in either frame: no warning of its own
    base = ["forcing.speed_ratio=0.3", "time.end_time_over_tau=1", "geometry.length=9e-3",
            "mesh.refine_travel_over_ell=2.5", "mesh.meniscus_sweep_deg=9"]
    (warning,) = scene_warnings(load_scene(overrides=[*base, "time.dt_max_over_tau=0.05"]))
    assert "0.015 ℓ per step" in warning and "time.dt_max_over_tau ≤ 0.0167" in warning
    fixed = [*base, "time.adaptive=false", "time.dt_over_tau=0.05"]
    (warning,) = scene_warnings(load_scene(overrides=fixed))
    assert "time.dt_over_tau ≤" in warning
    assert scene_warnings(load_scene(overrides=[*base, "time.dt_max_over_tau=0.015"])) == []
    rigid = load_scene(overrides=[*base, "time.dt_max_over_tau=0.05", "solid.model=rigid"])
    assert scene_warnings(rigid) == []  # no ridge to rotate against
    # the translating frame: a steady state is a fixed point of the step, whatever Δt
    translating = load_scene(overrides=[*base, "time.dt_max_over_tau=0.05",
                                        "frame.kind=translating"])
    assert scene_warnings(translating) == []
