"""`soft-wetting study`: the ladders, and the table and its errors on synthetic run directories.

Each rank writes into its own temporary root (tests/conftest.py), so these run under mpiexec too.
"""

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from soft_wetting import study
from soft_wetting.config import load_scene, scene_to_toml
from soft_wetting.errors import SceneError


def test_the_mesh_ladder_refines_the_fine_cells_by_root_two():
    scene = load_scene(overrides=["mesh.interface_far_size_over_ell=0.1"])
    levels = study.ladder(scene, "mesh", 3)
    assert [lv.index for lv in levels] == [0, 1, 2]
    assert [lv.run_id for lv in levels] == ["mesh_0", "mesh_1", "mesh_2"]
    assert levels[0].value == scene.mesh.contact_line_size_over_ell  # level 0: the scene
    assert levels[2].value == pytest.approx(scene.mesh.contact_line_size_over_ell / 2)
    fine = study.level_scene(scene, levels[2], Path("/tmp/x")).mesh
    assert fine.wall_size_over_ell == pytest.approx(scene.mesh.wall_size_over_ell / 2)
    assert fine.interface_far_size_over_ell == pytest.approx(0.05)
    assert fine.bulk_size_over_ell == scene.mesh.bulk_size_over_ell  # far cells unchanged


def test_the_dt_coupling_and_eps_ladders():
    scene = load_scene(overrides=["time.contact_line_step=0.2", "fluid.mobility=1e-9"])
    dt = study.level_scene(scene, study.ladder(scene, "dt", 2)[1], Path("/tmp/x")).time
    assert dt.dt_max_over_tau == scene.time.dt_max_over_tau / 2
    assert dt.dt_over_tau == scene.time.dt_over_tau / 2
    assert dt.contact_line_step == 0.1
    c = study.level_scene(scene, study.ladder(scene, "coupling", 3)[2], Path("/tmp/x")).coupling
    assert c.rel_tolerance == pytest.approx(scene.coupling.rel_tolerance / 100)
    assert c.abs_tolerance == pytest.approx(scene.coupling.abs_tolerance / 100)
    levels = study.ladder(scene, "eps", 2)
    assert levels[1].value == pytest.approx(0.0625)  # ε/ℓ
    e = study.level_scene(scene, levels[1], Path("/tmp/x"))
    assert e.fluid.interface_width == scene.fluid.interface_width / 2
    assert e.fluid.mobility == pytest.approx(scene.fluid.mobility / 4)  # l_D = √(Mη) ∝ ε
    assert e.mesh.contact_line_size_over_ell == scene.mesh.contact_line_size_over_ell / 2


def test_a_level_puts_its_run_in_its_own_directory(tmp_path):
    scene = load_scene()
    lv = study.ladder(scene, "mesh", 2)[1]
    sc = study.level_scene(scene, lv, tmp_path)
    assert sc.output.run_id == "mesh_1" and sc.output.directory == str(tmp_path)


@pytest.mark.parametrize("vary, levels, words", [
    ("time", 3, ["--vary", "'time'", "mesh, dt, coupling, eps"]),
    ("mesh", 1, ["--levels", "1", "[2, 8]"]),
])
def test_a_bad_request_names_the_option_value_and_choices(vary, levels, words):
    with pytest.raises(SceneError) as info:
        study.ladder(load_scene(), vary, levels)
    assert all(w in str(info.value) for w in words), str(info.value)


def test_an_invalid_level_names_its_level(tmp_path):
    """A level that breaks a scene rule (here: wall cells below ε/100) is refused before any
    run, naming the level and the rule's key."""
    scene = load_scene(overrides=["mesh.wall_size_over_ell=0.0015"])  # ε/100 = 0.00125ℓ
    lv = study.ladder(scene, "mesh", 2)[1]
    with pytest.raises(SceneError, match=r"study level 1 \(mesh = 0.0353553\): "
                                         r"mesh.wall_size_over_ell"):
        study.level_scene(scene, lv, tmp_path)


def write_level(root: Path, run_id: str, phi: float, wall: float, h_cl: float,
                status: str = "end_time", overshoot_at: int | None = None) -> Path:
    """A coupled run directory as `soft-wetting run` leaves it: scene.toml, metrics.csv, summary."""
    path = root / run_id
    path.mkdir(parents=True)
    scene = load_scene(overrides=["forcing.speed_ratio=0.1",
                                  f"mesh.contact_line_size_over_ell={h_cl}"])
    (path / "scene.toml").write_text(scene_to_toml(scene))
    with open(path / "metrics.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "t_over_tau", "wall_time_s", "phi_iso_deg", "phi_force_deg",
                    "phi_ridge_tip_deg", "ridge_height_over_ell", "c_min", "c_max",
                    "max_phase_change"])
        for i in range(21):
            t = 0.1 * i
            c_max = 1.5 if overshoot_at is not None and i >= overshoot_at else 1.0
            # the rotations settle onto phi, 2phi, 3phi; the last τ is flat
            ramp = min(t, 1.0)
            w.writerow([i, t, wall * t / 2.0, phi * ramp, 2 * phi * ramp, 3 * phi * ramp,
                        0.1 * ramp, -1.0, c_max, 0.01])
    (path / "summary.json").write_text(json.dumps(
        {"status": status, "steps": 20, "fluid_dofs": 1000, "solid_dofs": 400,
         "loop_wall_time_s": wall}))
    return path


def test_the_table_errors_against_the_finest_level_and_the_model(tmp_path):
    scene = load_scene(overrides=["forcing.speed_ratio=0.1"])
    levels = study.ladder(scene, "mesh", 3)
    for lv, phi, wall in zip(levels, (1.2, 1.05, 1.0), (10.0, 25.0, 60.0), strict=True):
        write_level(tmp_path, lv.run_id, phi, wall, lv.value)
    rows = study.study_table(tmp_path, levels, window=0.5)
    assert [r["level"] for r in rows] == [0, 1, 2]
    assert rows[0]["dofs"] == 1400 and rows[0]["steps"] == 20 and rows[2]["wall_time_s"] == 60
    assert rows[0]["phi_iso_deg"] == pytest.approx(1.2)  # the mean over the last 0.5τ
    assert rows[0]["err_phi_iso_deg_vs_finest"] == pytest.approx(0.2)
    assert rows[1]["err_phi_ridge_tip_deg_vs_finest"] == pytest.approx(0.05)
    assert rows[2]["err_phi_iso_deg_vs_finest"] == 0.0
    from soft_wetting.analytic import ridge

    phi_w = math.degrees(float(ridge.interface_rotation(0.1, 0.038, 0.125)))
    assert rows[0]["phi_iso_deg_model"] == pytest.approx(phi_w, rel=1e-6)
    assert rows[0]["err_phi_force_deg_vs_model"] == pytest.approx(2.4 / phi_w - 1)
    path = study.write_csv(rows, tmp_path / "study.csv")
    back = list(csv.DictReader(open(path)))
    assert float(back[0]["err_phi_iso_deg_vs_finest"]) == pytest.approx(0.2)
    assert study.draw(rows, tmp_path / "study.png", "t").is_file()


def test_rows_after_the_overshoot_are_dropped_and_a_missing_level_is_nan(tmp_path):
    """A level whose phase field overshot is measured before it; the finest level that has a
    value is the reference; a level never run has NaN measures and errors."""
    scene = load_scene(overrides=["forcing.speed_ratio=0.1"])
    levels = study.ladder(scene, "mesh", 3)
    write_level(tmp_path, levels[0].run_id, 2.0, 10.0, levels[0].value, overshoot_at=10)
    write_level(tmp_path, levels[1].run_id, 1.0, 20.0, levels[1].value)
    rows = study.study_table(tmp_path, levels, window=0.25, with_model=False)
    # rows 0..9 kept: t ≤ 0.9, the last 0.25τ are t = 0.7, 0.8, 0.9 → phi·t mean = 0.8·2
    assert rows[0]["phi_iso_deg"] == pytest.approx(1.6)
    assert rows[0]["err_phi_iso_deg_vs_finest"] == pytest.approx(0.6)
    assert rows[2]["status"] == "not run" and math.isnan(rows[2]["phi_iso_deg"])
    assert math.isnan(rows[2]["err_phi_iso_deg_vs_finest"])
    assert math.isnan(rows[0]["err_phi_iso_deg_vs_model"])


@pytest.mark.serial
def test_the_cli_refuses_an_unknown_vary_with_status_2():
    out = subprocess.run([sys.executable, "-m", "soft_wetting", "study", "--vary", "time"],
                         capture_output=True, text=True)
    assert out.returncode == 2
    assert "--vary = 'time'" in out.stderr and "mesh, dt, coupling, eps" in out.stderr


def test_the_table_has_the_ladders_richardson_limit_and_measures_other_runs_against_it(tmp_path):
    """φ = 1 + 2h² on the mesh ladder (h_cl 0.12, 0.085, 0.06): the limit is 1 at order 2 and
    each level's error against it is 2h²; a run outside the ladder (a preset) gets errors
    against the same limit without entering it; the CLI's limit lines say the same."""
    scene = load_scene(overrides=["forcing.speed_ratio=0.1"])
    levels = study.ladder(scene, "mesh", 3)
    for lv, wall in zip(levels, (10.0, 25.0, 60.0), strict=True):
        write_level(tmp_path, lv.run_id, 1.0 + 2.0 * lv.value**2, wall, lv.value)
    preset = write_level(tmp_path, "preset", 1.1, 5.0, 0.12)
    runs = [(lv.setting, lv.value, tmp_path / lv.run_id) for lv in levels]
    rows = study.ladder_table(runs, window=0.5, with_model=False, others=[("draft", preset)])
    assert [r["level"] for r in rows] == [0, 1, 2, -1] and rows[3]["setting"] == "draft"
    for r, lv in zip(rows, levels, strict=False):
        assert r["phi_iso_deg_limit"] == pytest.approx(1.0, abs=1e-9)
        assert r["phi_iso_deg_order"] == pytest.approx(2.0, rel=1e-6)
        assert r["err_phi_iso_deg_vs_limit"] == pytest.approx(2.0 * lv.value**2, rel=1e-6)
        assert r["err_phi_ridge_tip_deg_vs_limit"] == pytest.approx(2.0 * lv.value**2, rel=1e-6)
    assert rows[3]["err_phi_iso_deg_vs_limit"] == pytest.approx(0.1, rel=1e-6)
    assert rows[3]["err_phi_iso_deg_vs_finest"] == pytest.approx(1.1 / rows[2]["phi_iso_deg"] - 1)
    lines = study.limits(rows)
    assert lines[0].startswith("φ_iso: limit 1 ± ") and "(order 2.00)" in lines[0]
    assert study.draw(rows, tmp_path / "study.png", "t").is_file()


def test_a_ladder_that_oscillates_has_no_limit_and_says_why(tmp_path):
    scene = load_scene(overrides=["forcing.speed_ratio=0.1"])
    levels = study.ladder(scene, "mesh", 3)
    for lv, phi in zip(levels, (1.0, 1.2, 1.1), strict=True):
        write_level(tmp_path, lv.run_id, phi, 10.0, lv.value)
    rows = study.study_table(tmp_path, levels, window=0.5, with_model=False)
    assert math.isnan(rows[0]["phi_iso_deg_limit"])
    assert math.isnan(rows[1]["err_phi_iso_deg_vs_limit"])
    assert "no limit (the differences change sign" in study.limits(rows)[0]
