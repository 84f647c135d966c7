"""Fidelity presets: what a preset sets, that explicit keys win, and validate's report."""

import subprocess
import sys

import pytest

from soft_wetting.config import fidelity as fid
from soft_wetting.config import load_scene
from soft_wetting.errors import SceneError

EPS_OVER_ELL = 0.125  # the default scene's ε/ℓ (the paper's materials)


@pytest.mark.parametrize("name", list(fid.PRESETS))
def test_a_preset_sets_its_keys_on_a_scene_that_gives_none(name):
    preset = fid.PRESETS[name]
    scene = load_scene(overrides=[f"fidelity={name}"])
    assert scene.fidelity == name
    assert scene.mesh.contact_line_size_over_ell == min(preset.contact_line_size,
                                                        preset.eps_cap * EPS_OVER_ELL)
    assert scene.mesh.wall_size_over_ell == preset.wall_size
    assert scene.time.contact_line_step == preset.contact_line_step
    assert scene.time.dt_max_over_tau == preset.dt_max
    assert scene.coupling.rel_tolerance == preset.rel_tolerance
    assert scene.time.scheme == preset.scheme


def test_the_presets_time_scheme_yields_to_inertia_and_to_the_scene():
    """Standard and paper integrate in time by BDF2, except with fluid inertia (BDF2 is refused
    there: the preset would make a valid scene invalid); a scheme the scene gives wins."""
    assert load_scene(overrides=["fidelity=standard"]).time.scheme == "bdf2"
    inertial = load_scene(overrides=["fidelity=paper", "fluid.inertia=true"])
    assert inertial.time.scheme == "backward_euler"
    found = {k: (v, p) for k, v, p in fid.provenance(inertial)}
    assert found["time.scheme"] == ("backward_euler", "backward_euler")
    own = load_scene(overrides=["fidelity=paper", "time.scheme=backward_euler"])
    assert own.time.scheme == "backward_euler"
    text = "\n".join(fid.describe(own))
    assert "time.scheme = backward_euler (the scene's own; the preset's: bdf2)" in text


def test_presets_get_finer_from_draft_to_paper():
    """No control of a finer preset is coarser; standard shares the paper's fine cells (the
    slow-speed rotations need them) and is cheaper in every other control."""
    d, s, p = (fid.PRESETS[n] for n in ("draft", "standard", "paper"))
    for key in ("contact_line_size", "interface_size", "eps_cap"):
        assert getattr(d, key) > getattr(s, key) == getattr(p, key), key
    for key in ("wall_size", "contact_line_step", "rel_tolerance", "abs_tolerance"):
        assert getattr(d, key) > getattr(s, key) > getattr(p, key), key
    assert d.dt_max == s.dt_max > p.dt_max


def test_the_fine_cells_are_capped_at_a_fraction_of_eps():
    """At ε/ℓ = 0.05 the draft's 0.12ℓ cells would be coarser than ε (a scene error): the preset
    caps them at its fraction of ε, so a preset is valid at any ε."""
    scene = load_scene(overrides=["fidelity=draft", "fluid.interface_width=1.9e-6"])  # 0.05ℓ
    assert scene.mesh.contact_line_size_over_ell == pytest.approx(0.05)
    assert scene.mesh.interface_size_over_ell == pytest.approx(0.05)


def test_explicit_keys_win_over_the_preset(tmp_path):
    """Scene file and --set beat the preset; the preset still fills what neither gives."""
    path = tmp_path / "s.toml"
    path.write_text('fidelity = "paper"\n[mesh]\ncontact_line_size_over_ell = 0.1\n')
    scene = load_scene(path, ["coupling.rel_tolerance=3e-3"])
    assert scene.mesh.contact_line_size_over_ell == 0.1  # the file's
    assert scene.coupling.rel_tolerance == 3e-3  # --set's
    assert scene.mesh.interface_size_over_ell == 0.05  # the preset's
    assert scene.time.contact_line_step == fid.PRESETS["paper"].contact_line_step


def test_the_fidelity_override_replaces_the_scene_key(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('fidelity = "paper"\n')
    scene = load_scene(path, fidelity="draft")
    assert scene.fidelity == "draft"
    assert scene.mesh.contact_line_size_over_ell == fid.PRESETS["draft"].contact_line_size
    assert load_scene(path, fidelity="none").mesh.contact_line_size_over_ell == 0.05  # schema


def test_no_preset_leaves_the_schema_defaults():
    assert load_scene() == load_scene(overrides=["fidelity=none"])


def test_a_resolved_scene_reads_back_to_itself(tmp_path):
    """The run directory's scene.toml (every key explicit) gives the same scene."""
    from soft_wetting.config import scene_to_toml

    scene = load_scene(overrides=["fidelity=standard", "mesh.wall_size_over_ell=0.4"])
    path = tmp_path / "scene.toml"
    path.write_text(scene_to_toml(scene))
    assert load_scene(path) == scene


@pytest.mark.parametrize("how", ["set", "override"])
def test_an_unknown_preset_names_the_key_value_and_choices(how):
    with pytest.raises(SceneError) as info:
        if how == "set":
            load_scene(overrides=["fidelity=fast"])
        else:
            load_scene(fidelity="fast")
    msg = str(info.value)
    assert ("--fidelity" if how == "override" else "fidelity") in msg
    assert "'fast'" in msg and "none, draft, standard, paper" in msg


def test_provenance_tells_the_scene_keys_from_the_preset():
    scene = load_scene(overrides=["fidelity=paper", "time.dt_max_over_tau=0.04"])
    found = {k: (v, p) for k, v, p in fid.provenance(scene)}
    assert found["time.dt_max_over_tau"] == (0.04, 0.02)
    assert found["coupling.rel_tolerance"] == (1e-6, 1e-6)


def test_describe_reads_the_measured_csv_and_says_not_measured_otherwise(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("# a comment line\n"
                    "preset,scene,measure,error,against,wall_time_s,source,command\n"
                    "draft,demo,phi_iso,-0.031,h 0.06,42,study.csv,soft-wetting study demo.toml\n"
                    "draft,demo,tip,0.01,h 0.06,42,study.csv,soft-wetting study demo.toml\n")
    lines = fid.describe(load_scene(overrides=["fidelity=draft"]), path)
    text = "\n".join(lines)
    assert "fidelity: draft" in text
    assert "draft     phi_iso -3.1 %, tip +1 %; 42 s" in text
    assert "(demo, against h 0.06; study.csv: soft-wetting study demo.toml)" in text
    assert "standard  not measured" in text and "paper     not measured" in text
    assert fid.measured(tmp_path / "absent.csv") == {}


def test_the_shipped_measurements_name_known_presets_and_their_commands():
    rows = fid.measured()
    assert set(rows) <= set(fid.PRESETS)
    for found in rows.values():
        for r in found:
            assert r["command"] and r["source"] and float(r["wall_time_s"]) > 0
            assert abs(float(r["error"])) < 1.0


@pytest.mark.serial
def test_validate_prints_the_preset_and_exits_2_on_a_bad_one():
    cmd = [sys.executable, "-m", "soft_wetting", "validate", "--fidelity", "standard"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "fidelity: standard" in out.stdout
    assert "mesh.contact_line_size_over_ell = 0.05 (as the preset)" in out.stdout
    assert "mesh.wall_size_over_ell = 0.3 (as the preset)" in out.stdout
    bad = subprocess.run([*cmd[:-1], "fast"], capture_output=True, text=True)
    assert bad.returncode == 2
    assert "--fidelity = 'fast'" in bad.stderr and "none, draft, standard, paper" in bad.stderr


def test_a_scene_without_a_preset_keeps_its_run_id():
    """fidelity = "none" is left out of the resolved scene, so the hash names of run directories
    made before presets existed (a sweep's points, restarts) do not change."""
    from soft_wetting.config import scene_to_dict, scene_to_toml

    assert "fidelity" not in scene_to_dict(load_scene())
    assert "fidelity" not in scene_to_toml(load_scene())
    assert scene_to_dict(load_scene(overrides=["fidelity=draft"]))["fidelity"] == "draft"
