"""The physics plan builds only what a scene calls for."""

from soft_wetting.config import load_scene
from soft_wetting.plan import physics_plan


def test_two_phase_on_rigid_wall_builds_no_solid_coupler_or_mesh_motion():
    plan = physics_plan(load_scene(overrides=["solid.model=rigid", "forcing.speed_ratio=0.3"]))
    assert plan.kind == "fluid_only"
    assert plan.fluid == "two_phase" and plan.builds_fluid
    assert not plan.builds_solid and plan.solid == "rigid"
    assert not plan.coupler and not plan.mesh_motion
    assert "contact_line_position" in plan.observables
    assert "ridge_height" not in plan.observables
    assert "coupling_iterations" not in plan.observables


def test_solid_under_prescribed_moving_traction_builds_no_fluid():
    plan = physics_plan(load_scene(overrides=["fluid.model=none", "forcing.load=phase_field",
                                              "forcing.speed_ratio=0.86"]))
    assert plan.kind == "solid_only"
    assert not plan.builds_fluid and plan.builds_solid
    assert plan.solid == "kelvin_voigt" and plan.load == "phase_field"
    assert not plan.coupler and not plan.mesh_motion
    assert "phi_ridge_tip" in plan.observables
    assert "contact_line_position" not in plan.observables


def test_full_soft_wetting_scene_builds_everything():
    plan = physics_plan(load_scene(overrides=["forcing.speed_ratio=1"]))
    assert plan.kind == "coupled"
    assert plan.builds_fluid and plan.builds_solid and plan.coupler and plan.mesh_motion
    assert plan.solid_surface_tension
    assert not plan.inertia and not plan.gravity
    assert {"ridge_height", "contact_line_position", "coupling_iterations"} <= set(
        plan.observables)


def test_switches_inertia_gravity_surface_tension_elastic():
    plan = physics_plan(load_scene(overrides=["fluid.inertia=true", "fluid.gravity=9.81",
                                              "solid.surface_tension=0", "solid.model=elastic"]))
    assert plan.inertia and plan.gravity
    assert plan.solid == "elastic" and not plan.solid_surface_tension
    assert "Navier-Stokes + gravity" in "\n".join(plan.describe())


def test_the_plan_names_the_time_scheme_and_what_it_reaches():
    assert "time scheme   : backward Euler" in physics_plan(load_scene()).describe()
    coupled = physics_plan(load_scene(overrides=["time.scheme=bdf2"])).describe()
    assert "time scheme   : BDF2 (variable step, first step BE) for phase field and solid" \
        in coupled
    rigid = physics_plan(load_scene(overrides=["time.scheme=bdf2", "solid.model=rigid",
                                               "forcing.speed_ratio=0.3"])).describe()
    assert any(line.endswith("for phase field") for line in rigid)
