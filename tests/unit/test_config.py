"""Scene loading: defaults are the paper's Table 1, overrides win, bad input is one clear line."""

from __future__ import annotations

import math

import pytest

from soft_wetting.cli import main
from soft_wetting.config import derived_groups, load_scene, scene_to_toml
from soft_wetting.errors import SceneError


def test_defaults_are_the_paper_table(tmp_path):
    g = derived_groups(load_scene())
    # MODEL.md §1: ℓ = 38 µm, τ = 3 ms, v_ℓ = 0.01267 m/s, α_s = 0.038, ε/ℓ = 0.125, η/η_s = 3.3e-4
    assert g.ell == pytest.approx(38e-6, rel=1e-12)
    assert g.tau == pytest.approx(3e-3, rel=1e-12)
    assert g.v_ell == pytest.approx(0.0126667, rel=1e-5)
    assert g.alpha_s == pytest.approx(0.038, rel=1e-12)
    assert g.eps_over_ell == pytest.approx(0.125, rel=1e-12)
    assert g.eta_ratio == pytest.approx(1 / 3000, rel=1e-12)
    # MODEL §6: M* ≈ 47 for l_D = ε
    assert g.mobility_scaled == pytest.approx(46.875, rel=1e-9)
    assert g.diffusion_length_over_ell == pytest.approx(0.125, rel=1e-12)


def test_speed_flux_and_ratio_agree():
    v = load_scene(overrides=["forcing.speed_ratio=2"])
    g = derived_groups(v)
    f = derived_groups(load_scene(overrides=[f"forcing.flux={g.flux!r}"]))
    s = derived_groups(load_scene(overrides=[f"forcing.speed={g.speed!r}"]))
    assert f.speed_ratio == pytest.approx(2.0, rel=1e-12)
    assert s.speed_ratio == pytest.approx(2.0, rel=1e-12)
    assert g.flux == pytest.approx(math.pi * 1e-3**2 * 2 * 0.038 / 3.0, rel=1e-12)
    # Ca = η v̄/γ = (η/η_s)(γ_s/γ) V̄
    assert g.capillary_number == pytest.approx(2 / 3000, rel=1e-12)


def test_file_then_overrides_precedence_and_roundtrip(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\n[fluid]\nviscosity_liquid = 2e-3\n[solid]\nshear_modulus = 500\n')
    scene = load_scene(path, overrides=["solid.shear_modulus=750", "solid.model=elastic"])
    assert scene.fluid.viscosity_liquid == 2e-3
    assert scene.solid.shear_modulus == 750.0
    assert scene.solid.model == "elastic"
    again = tmp_path / "again.toml"
    again.write_text(scene_to_toml(scene))
    assert load_scene(again) == scene


def test_petsc_tables_are_kept(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[petsc.solid]\nksp_type = "preonly"\npc_type = "lu"\n')
    assert load_scene(path).petsc == {"solid": {"ksp_type": "preonly", "pc_type": "lu"}}


BAD = [
    # (overrides, words the message must contain)
    (["fluid.viscosty_liquid=1e-3"], ["fluid.viscosty_liquid", "did you mean 'viscosity_liquid'"]),
    (["geometri.radius=1"], ["geometri", "did you mean 'geometry'"]),
    (["fluid.viscosity_liquid=-1e-3"], ["fluid.viscosity_liquid", "-0.001", "(0, inf)"]),
    (["solid.shear_modulus=0"], ["solid.shear_modulus", "= 0", "(0, inf)", "Pa"]),
    (["geometry.wall_thickness=-1"], ["geometry.wall_thickness", "(0, inf)"]),
    (["geometry.radius=0"], ["geometry.radius", "(0, inf)"]),
    (["fluid.interface_width=1e-4"], ["fluid.interface_width", "0.0001", "ℓ", "3.8e-05"]),
    (["mesh.interface_size_over_ell=0.5"], ["mesh.interface_size_over_ell", "0.5", "ε",
                                            "(0, 0.125]"]),
    (["fluid.contact_angle_deg=180"], ["fluid.contact_angle_deg", "180", "(0, 180)"]),
    (["fluid.contact_angle_deg=0"], ["fluid.contact_angle_deg", "(0, 180)"]),
    (["fluid.model=none", "forcing.speed_ratio=1"], ["no fluid to drive it"]),
    (["solid.model=plastic"], ["solid.model", "'plastic'", "rigid, elastic, kelvin_voigt"]),
    (["fluid.inertia=1"], ["fluid.inertia", "true or false"]),
    (["solid.viscosity='three'"], ["solid.viscosity", "'three'", "number"]),
    (["coupling.max_iterations=2.5"], ["coupling.max_iterations", "whole number"]),
    (["coupling.max_iterations=0"], ["coupling.max_iterations", "[1, 10000]"]),
    (["forcing.speed=1", "forcing.flux=1"], ["only one of", "speed", "flux"]),
    (["fluid.gravity=9.81"], ["fluid.gravity", "fluid.inertia = true"]),
    (["forcing.load=phase_field"], ["forcing.load", "fluid.model = 'none'"]),
    (["time.dt_over_tau=1"], ["time.dt_over_tau", "dt_max_over_tau"]),
    (["coupling.relaxation=1.5"], ["coupling.relaxation", "(0, 1]"]),
    (["petsc.fluidd.ksp_type=cg"], ["petsc.fluidd", "did you mean 'fluid'"]),
]


@pytest.mark.parametrize("overrides,words", BAD, ids=[b[0][0] for b in BAD])
def test_bad_input_is_one_clear_message(overrides, words):
    with pytest.raises(SceneError) as info:
        load_scene(overrides=overrides)
    msg = str(info.value)
    for word in words:
        assert word in msg, f"{word!r} not in {msg!r}"


def test_cli_exit_status_2_and_no_traceback(capsys):
    status = main(["validate", "--set", "solid.shear_modulus=-5"])
    err = capsys.readouterr().err
    assert status == 2
    # under mpiexec -n 2 the line starts with "[rank N] "
    assert err.split("] ")[-1].startswith("scene error: solid.shear_modulus = -5")
    assert "Traceback" not in err


def test_bad_toml_file_and_missing_file(tmp_path, capsys):
    path = tmp_path / "broken.toml"
    path.write_text("[fluid\nviscosity_liquid = 1\n")
    assert main(["validate", str(path)]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["validate", str(tmp_path / "nope.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_validate_prints_groups_and_plan(capsys):
    assert main(["validate", "--set", "forcing.speed_ratio=0.3"]) == 0
    out = capsys.readouterr().out
    for word in ("ℓ = γ_s/G0", "3.8e-05 m", "α_s", "0.038", "ε/ℓ", "0.125", "V̄", "0.3", "Ca",
                 "physics plan", "Dirichlet-Neumann"):
        assert word in out
