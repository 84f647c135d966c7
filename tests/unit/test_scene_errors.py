"""Bad scene input is refused with one line naming the key, the value and the allowed range.

Pure Python (no dolfinx): `load_scene` is checked directly over a table of bad inputs, then a few
through `python -m soft_wetting validate --set ...` (exit status 2, one line, no traceback), and the
CLI's handling of an unexpected exception (one line, or the traceback with --debug).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from soft_wetting import cli
from soft_wetting.config import load_scene
from soft_wetting.errors import SceneError

ROOT = Path(__file__).resolve().parents[2]


def unprefixed(err: str) -> str:
    """The CLI's error line without the "[rank N] " it carries under mpiexec -n 2."""
    return re.sub(r"^\[rank \d+\] ", "", err.strip())

SOLID_ONLY = ["fluid.model=none", "forcing.load=phase_field", "forcing.speed_ratio=0.5"]
DROP = ["geometry.kind=planar", "fluid.contact_angle_deg=60", "solid.model=rigid"]

# (overrides, words the message must contain: the key, the bad value, the allowed range)
BAD = [
    # non-finite values, for required, optional and open-ended keys
    (["solid.viscosity=inf"], ["solid.viscosity", "= inf", "(0, inf) Pa s", "finite"]),
    (["solid.viscosity=-inf"], ["solid.viscosity", "= -inf", "(0, inf) Pa s"]),
    (["solid.viscosity=nan"], ["solid.viscosity", "= nan", "(0, inf) Pa s"]),
    (["time.end_time_over_tau=inf"], ["time.end_time_over_tau", "= inf", "(0, inf)", "finite"]),
    (["time.end_time_over_tau=nan"], ["time.end_time_over_tau", "= nan", "(0, inf)"]),
    (["time.wall_time_limit=-inf"], ["time.wall_time_limit", "= -inf", "(0, inf] s"]),
    (["time.wall_time_limit=nan"], ["time.wall_time_limit", "= nan", "(0, inf] s"]),
    (["fluid.mobility=inf"], ["fluid.mobility", "= inf", "(0, inf) m^2/(Pa s)"]),
    (["fluid.mobility=nan"], ["fluid.mobility", "= nan", "(0, inf)"]),
    (["forcing.speed_ratio=inf"], ["forcing.speed_ratio", "= inf", "[0, inf)"]),
    (["forcing.speed=nan"], ["forcing.speed", "= nan", "[0, inf) m/s"]),
    (["forcing.flux=-inf"], ["forcing.flux", "= -inf", "[0, inf) m^3/s"]),
    (["fluid.gravity=inf", "fluid.inertia=true"], ["fluid.gravity", "= inf", "[0, inf)"]),
    (["fluid.contact_angle_deg=nan"], ["fluid.contact_angle_deg", "= nan", "(0, 180) deg"]),
    (["coupling.relaxation=inf"], ["coupling.relaxation", "= inf", "(0, 1]"]),
    (["forcing.load_pressure=-inf"], ["forcing.load_pressure", "= -inf", "(-inf, inf) Pa"]),
    (["geometry.meniscus_position=nan"], ["geometry.meniscus_position", "= nan", "(0, 1)"]),
    (["mesh.refine_travel_over_ell=inf"], ["mesh.refine_travel_over_ell", "= inf", "[0, inf)"]),
    (["solid.surface_tension=inf"], ["solid.surface_tension", "= inf", "[0, inf) N/m"]),
    (["fluid.interface_width=-inf"], ["fluid.interface_width", "= -inf", "(0, inf) m"]),
    (["mesh.contact_line_size_over_ell=nan"], ["mesh.contact_line_size_over_ell", "nan",
                                               "(0, inf)"]),
    (["forcing.load_width=inf"], ["forcing.load_width", "= inf", "(0, inf) m"]),
    # finite values out of their range
    (["time.dt_min_over_tau=0"], ["time.dt_min_over_tau", "= 0", "(0, inf)"]),
    (["geometry.meniscus_position=1"], ["geometry.meniscus_position", "= 1", "(0, 1)"]),
    (["fluid.viscosity_ambient=-1"], ["fluid.viscosity_ambient", "= -1", "(0, inf) Pa s"]),
    (["output.fields_every=-1"], ["output.fields_every", "= -1", "[0, 2147483648]"]),
    (["coupling.reuse_steps=1001"], ["coupling.reuse_steps", "= 1001", "[0, 1000]"]),
    (["time.settled_cycles=1"], ["time.settled_cycles", "= 1", "[2, 1000]"]),
    (["time.wall_time_limit=0"], ["time.wall_time_limit", "= 0", "(0, inf] s"]),
    (["solver.fluid_krylov_rtol=1"], ["solver.fluid_krylov_rtol", "= 1", "(0, 1)"]),
    (["solver.fluid_refactor_dt_ratio=0.5"], ["solver.fluid_refactor_dt_ratio", "= 0.5",
                                              "[1, inf)"]),
    (["solver.fluid_refactor_krylov=0"], ["solver.fluid_refactor_krylov", "= 0", "[1, 1000]"]),
    (["solver.fluid_factorisation=reused"], ["solver.fluid_factorisation", "'reused'",
                                             "fresh, reuse"]),
    (["forcing.speed_ratio=-1"], ["forcing.speed_ratio", "= -1", "[0, inf)"]),
    # wrong types
    (['time.adaptive="yes"'], ["time.adaptive", "'yes'", "true or false"]),
    (["output.run_id=5"], ["output.run_id", "5", "a string"]),
    (["geometry.length=[1, 2]"], ["geometry.length", "[1, 2]", "a number", "m"]),
    (["coupling.scheme=newton"], ["coupling.scheme", "'newton'", "constant, aitken, iqn_ils"]),
    (["time.stop_rule=cycles"], ["time.stop_rule", "'cycles'", "end_time, steady, settled"]),
    (["time.scheme=bdf3"], ["time.scheme", "'bdf3'", "backward_euler, bdf2", "'bdf2'"]),
    (["time.scheme=bdf2", "fluid.inertia=true"], ["time.scheme = 'bdf2'", "fluid.inertia",
                                                   "time.scheme = 'backward_euler'"]),
    (["geometry.kind=spherical"], ["geometry.kind", "'spherical'", "axisymmetric, planar"]),
    (['mesh.conforming="true"'], ["mesh.conforming", "'true'", "true or false"]),
    (["fluid=3"], ["'fluid'", "3", "a table"]),
    # unknown keys
    (["time.end_time=1"], ["time.end_time", "did you mean 'end_time_over_tau'"]),
    (["solid.poisson_ratio=0.3"], ["solid.poisson_ratio", "allowed: model, shear_modulus"]),
    (["petsc.stokes.ksp_type=cg"], ["petsc.stokes", "allowed: fluid, solid, mesh"]),
    (["meshh.bulk_size_over_ell=1"], ["meshh", "did you mean 'mesh'"]),
    # cross-key rules tied to the scene's physics (defaults: ℓ = 38 µm, ε = 0.125ℓ, L = 8 mm)
    (["mesh.contact_line_size_over_ell=1e-7"], ["mesh.contact_line_size_over_ell", "1e-07",
                                                "ε/100", "[0.00125, inf)"]),
    (["mesh.interface_size_over_ell=1e-3"], ["mesh.interface_size_over_ell", "0.001", "ε/100",
                                             "[0.00125, inf)"]),
    (["mesh.wall_size_over_ell=1e-4"], ["mesh.wall_size_over_ell", "0.0001", "[0.00125, inf)"]),
    (["mesh.bulk_size_over_ell=1e-4"], ["mesh.bulk_size_over_ell", "0.0001", "[0.05, inf)"]),
    (["fluid.model=none", "forcing.load=gaussian", "forcing.load_width=1e-3",
      "forcing.speed_ratio=0.5"], ["mesh.contact_line_size_over_ell", "0.05",
                                   "forcing.load_width/100", "[0.263158, inf)"]),
    (["geometry.meniscus_position=0.001"], ["geometry.meniscus_position", "0.001",
                                            "[0.002969, 0.997"]),
    (["geometry.meniscus_position=0.9999"], ["geometry.meniscus_position", "0.9999",
                                             "[0.002969, 0.997"]),
    (["geometry.length=4e-5", "solid.model=rigid"], ["geometry.length", "4e-05",
                                                     "[4.75e-05, inf) m"]),
    (["mesh.interface_band_over_ell=200", "forcing.speed_ratio=0.1"],
     ["geometry.length", "0.008", "interface_band", "[0.0152, inf) m"]),
    ([*DROP, "geometry.length=1e-5"], ["geometry.length", "1e-05", "4ε", "(1.9e-05, inf) m"]),
    (["geometry.wall_thickness=3e-6"], ["geometry.wall_thickness", "3e-06", "two cells",
                                        "[3.8e-06, inf) m"]),
    (["time.end_time_over_tau=1e12"], ["time.end_time_over_tau", "1e+12", "(0, 5e+06]"]),
    (["forcing.speed_ratio=1e6"], ["V̄ = 1e+06", "time.dt_max_over_tau", "50000 ℓ",
                                   "[0, 210.526)"]),
    (["time.dt_min_over_tau=0.1"], ["time.dt_over_tau", "0.01", "[0.1, 0.05]"]),
    (["solid.viscosity=1e308", "solid.shear_modulus=1e-300"],
     ["solid.viscosity = 1e+308", "solid.shear_modulus = 1e-300", "τ = η_s/G0",
      "floating-point range"]),
    (["output.run_id=../x"], ["output.run_id", "'../x'", "plain folder name", "-_."]),
    (['output.run_id="/tmp/abs"'], ["output.run_id", "'/tmp/abs'", "plain folder name"]),
    (['output.run_id="a/b"'], ["output.run_id", "'a/b'", "plain folder name"]),
    (['output.run_id=".."'], ["output.run_id", "'..'", "not '.' or '..'"]),
    (['output.run_id="a\\\\b"'], ["output.run_id", "a\\\\b", "plain folder name"]),
    (['name="../up"'], ["name", "'../up'", "without '/'"]),
    # the translating frame is the coupled meniscus run's
    ([*SOLID_ONLY, "frame.kind=translating"], ["frame.kind = 'translating'", "coupled",
                                               "fluid.model = 'none'", "allowed here: 'lab'"]),
    (["solid.model=rigid", "frame.kind=translating"], ["frame.kind", "solid.model = 'rigid'"]),
    (["solid.model=rigid", "solid.kinematics=finite"],
     ["solid.kinematics = 'finite'", "solid.model = 'rigid'", "'elastic', 'kelvin_voigt'"]),
    (["solid.kinematics=large"], ["solid.kinematics", "large", "linear", "finite"]),
    (["fluid.capillary_form=stress"], ["fluid.capillary_form", "stress", "potential",
                                       "korteweg"]),
    (["solid.kinematics=finite", "solver.solid_factorisation=reuse"],
     ["solver.solid_factorisation = 'reuse'", "solid.kinematics = 'finite'", "allowed: 'fresh'"]),
    (["solver.solid_factorisation=again"], ["solver.solid_factorisation", "'again'", "fresh",
                                            "reuse"]),
    (["frame.kind=translating", "frame.velocity=contact_line", "fluid.inertia=true"],
     ["frame.velocity = 'contact_line'", "fluid.inertia = true", "allowed: 'mean'"]),
    (["frame.kind=moving"], ["frame.kind", "moving", "lab", "translating"]),
    (["solid.model=rigid", "time.stop_rule=settled"], ["time.stop_rule = 'settled'",
                                                       "solid.model = 'rigid'",
                                                       "allowed here: 'end_time', 'steady'"]),
    (["frame.follow_time_over_tau=0"], ["frame.follow_time_over_tau", "= 0", "(0, inf)"]),
    # the reservoir inlet: a softer spring than the tube's own meniscus, for a coupled meniscus
    (["forcing.inlet=reservoir"], ["forcing.reservoir_radius_over_ell = not set",
                                   "twice the tube radius", "(52.63, inf)"]),
    (["forcing.inlet=reservoir", "forcing.reservoir_radius_over_ell=40"],
     ["forcing.reservoir_radius_over_ell = 40", "(52.63, inf)"]),
    ([*SOLID_ONLY, "forcing.inlet=reservoir", "forcing.reservoir_radius_over_ell=100"],
     ["forcing.inlet = 'reservoir'", "allowed here: 'flux'"]),
    (["forcing.inlet=reservoir", "forcing.reservoir_radius_over_ell=100",
      "forcing.reservoir_start_radius_over_ell=40"],
     ["forcing.reservoir_start_radius_over_ell = 40", "(52.63, 100)", "or 0 for none"]),
    (["forcing.inlet=reservoir", "forcing.reservoir_radius_over_ell=100",
      "forcing.reservoir_start_radius_over_ell=100"],
     ["forcing.reservoir_start_radius_over_ell = 100", "(52.63, 100)"]),
    (["forcing.reservoir_start_radius_over_ell=-1"],
     ["forcing.reservoir_start_radius_over_ell", "-1"]),
    (["forcing.inlet=pump"], ["forcing.inlet", "pump", "flux", "reservoir"]),
]


@pytest.mark.parametrize("overrides,words", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_scene_input_names_key_value_and_range(overrides, words):
    with pytest.raises(SceneError) as info:
        load_scene(overrides=overrides)
    msg = str(info.value)
    assert "\n" not in msg
    for word in words:
        assert word in msg, f"{word!r} not in {msg!r}"


def test_the_table_is_large_enough():
    assert len(BAD) >= 40


@pytest.mark.parametrize("value", ["inf", "+inf", "-inf", "nan"])
def test_non_finite_toml_values_in_a_file_are_refused(tmp_path, value):
    path = tmp_path / "s.toml"
    path.write_text(f"[solid]\nviscosity = {value}\n")
    with pytest.raises(SceneError, match=r"solid\.viscosity = .*(inf|nan).*\(0, inf\) Pa s"):
        load_scene(path)


GOOD = [
    ["time.wall_time_limit=inf"],  # the default: no wall-time limit
    ["solid.surface_tension=0"],  # a wall without surface tension is valid physics
    [*SOLID_ONLY, "solid.surface_tension=0"],
    ["output.run_id=run-1.b_2"],
    ["mesh.contact_line_size_over_ell=0.00125", "mesh.interface_size_over_ell=0.00125"],
    [*DROP, "geometry.length=2e-5", "geometry.radius=2e-5"],
    ["forcing.inlet=reservoir", "forcing.reservoir_radius_over_ell=52.7"],
    ["forcing.inlet=reservoir", "forcing.reservoir_radius_over_ell=100",
     "forcing.reservoir_start_radius_over_ell=52.7"],
]


@pytest.mark.parametrize("overrides", GOOD, ids=[" ".join(g) for g in GOOD])
def test_edge_values_that_are_valid_are_accepted(overrides):
    load_scene(overrides=overrides)


def test_wall_time_limit_inf_reads_back_from_a_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[time]\nwall_time_limit = inf\n")
    assert load_scene(path).time.wall_time_limit == float("inf")


@pytest.mark.parametrize("path", sorted((ROOT / "demos/scenes").glob("*.toml")),
                         ids=lambda p: p.name)
def test_shipped_scenes_still_validate(path):
    load_scene(path)


@pytest.mark.parametrize("path", sorted((ROOT / "demos/sweeps").glob("*.toml")),
                         ids=lambda p: p.name)
def test_shipped_sweep_points_still_validate(path):
    from soft_wetting.sweep.spec import load_sweep

    assert len(load_sweep(path).points) >= 3  # each point is validated by load_scene


# --- the command line ---------------------------------------------------------------------------

def _validate(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "soft_wetting", *args], capture_output=True,
                          text=True, cwd=ROOT, env={**os.environ, **(env or {})}, timeout=60)


@pytest.mark.serial
@pytest.mark.parametrize("setting,words", [
    ("solid.viscosity=inf", ["solid.viscosity = inf", "(0, inf) Pa s"]),
    ("mesh.contact_line_size_over_ell=1e-7", ["mesh.contact_line_size_over_ell", "[0.00125"]),
    ("output.run_id=../x", ["output.run_id", "'../x'"]),
])
def test_cli_refuses_with_status_2_and_one_line(setting, words):
    done = _validate("validate", "--set", setting)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scene error: "), done.stderr
    for word in words:
        assert word in lines[0]


@pytest.mark.serial
def test_cli_error_line_names_the_rank_under_mpi():
    done = _validate("validate", "--set", "solid.viscosity=nan",
                     env={"PMI_SIZE": "2", "PMI_RANK": "1"})
    assert done.returncode == 2
    assert done.stderr.strip() == ("[rank 1] scene error: solid.viscosity = nan is not a number: "
                                   "allowed (0, inf) Pa s")


INJECT = ("import soft_wetting.cli as c, sys\n"
          "def boom(args):\n    raise RuntimeError('injected\\nfailure')\n"
          "c.cmd_validate = boom\nraise SystemExit(c.main(sys.argv[1:]))\n")


@pytest.mark.serial
def test_unexpected_exception_is_one_line_without_debug_and_a_traceback_with_it():
    plain = subprocess.run([sys.executable, "-c", INJECT, "validate"], capture_output=True,
                           text=True, timeout=60)
    assert plain.returncode == 1
    assert plain.stderr.strip().splitlines() == [
        "unexpected error: RuntimeError: injected failure (run with --debug for the traceback)"]
    debug = subprocess.run([sys.executable, "-c", INJECT, "--debug", "validate"],
                           capture_output=True, text=True, timeout=60)
    assert debug.returncode == 1
    assert "Traceback (most recent call last)" in debug.stderr
    assert "in boom" in debug.stderr
    last = debug.stderr.strip().splitlines()[-1]
    assert last == "unexpected error: RuntimeError: injected failure"


@pytest.mark.parametrize("exc,status,line", [
    (KeyboardInterrupt(), 130, "interrupted"),
    (ZeroDivisionError("float division by zero"), 1,
     "unexpected error: ZeroDivisionError: float division by zero"),
    (SceneError("x = 1 is out of range: allowed [2, 3]"), 2,
     "scene error: x = 1 is out of range: allowed [2, 3]"),
])
def test_each_error_kind_has_its_status(monkeypatch, capsys, exc, status, line):
    def boom(args):
        raise exc

    monkeypatch.setattr(cli, "cmd_validate", boom)
    assert cli.main(["validate"]) == status
    err = unprefixed(capsys.readouterr().err)
    assert "Traceback" not in err
    assert err.splitlines() == [err] and err.startswith(line)


def test_a_failing_parser_build_is_reported_too(monkeypatch, capsys):
    def broken(argv=None):
        raise ImportError("no module named 'scipy'")

    monkeypatch.setattr(cli, "build_parser", broken)
    assert cli.main(["validate"]) == 1
    err = unprefixed(capsys.readouterr().err)
    assert err.startswith("unexpected error: ImportError: no module named")


def test_warnings_for_a_meniscus_leaving_the_tube_and_a_load_never_switched_on():
    from soft_wetting.config import scene_warnings

    # default tube: L = 210.5ℓ, meniscus at 105.3ℓ; V̄ = 10 for 60τ travels 600ℓ
    (leaves,) = [w for w in scene_warnings(load_scene(overrides=[
        "forcing.speed_ratio=10", "time.end_time_over_tau=60", "time.dt_max_over_tau=0.0005",
        "time.dt_over_tau=0.0005"])) if "outlet" in w]
    assert "z = 705.3 ℓ" in leaves and "geometry.length = 210.5 ℓ" in leaves
    assert not [w for w in scene_warnings(load_scene(overrides=["forcing.speed_ratio=1"]))
                if "outlet" in w]
    (never,) = scene_warnings(load_scene(overrides=[*SOLID_ONLY, "time.end_time_over_tau=2",
                                                    "forcing.load_start_time_over_tau=2"]))
    assert "forcing.load_start_time_over_tau = 2" in never and "never switched on" in never


def test_a_reservoir_radius_without_the_reservoir_inlet_is_warned_about_not_refused():
    """`--set forcing.inlet=flux` on a reservoir scene compares the stiff tube with the soft one;
    the radius left behind is then unused, which validate says."""
    from soft_wetting.config import scene_warnings

    flux = load_scene(overrides=["forcing.reservoir_radius_over_ell=100"])
    (unused,) = [w for w in scene_warnings(flux) if "reservoir" in w]
    assert "forcing.reservoir_radius_over_ell = 100 is not used" in unused
    fed = load_scene(overrides=["forcing.reservoir_radius_over_ell=100",
                                "forcing.inlet=reservoir"])
    assert not [w for w in scene_warnings(fed) if "is not used" in w]
    started = load_scene(overrides=["forcing.reservoir_start_radius_over_ell=60"])
    (unused,) = [w for w in scene_warnings(started) if "reservoir" in w]
    assert "forcing.reservoir_start_radius_over_ell = 60 is not used" in unused
