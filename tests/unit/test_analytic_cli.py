"""`soft-wetting analytic curve|profile` via a stand-alone argparse harness; demo_outputs."""

from __future__ import annotations

import argparse
import csv
import math

import numpy as np
import pytest

from soft_wetting.analytic import cli, ridge

pytestmark = pytest.mark.serial  # writes files into a per-process tmp_path; no MPI content


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="soft-wetting")
    sub = parser.add_subparsers(dest="command", required=True)
    cli.register(sub)
    args = parser.parse_args(argv)
    return args.func(args)


def _read(path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def test_curve_writes_columns_and_marks_maximum(tmp_path, capsys):
    rc = _run(["analytic", "curve", "--v-min", "0.1", "--v-max", "10", "--n", "25",
               "--out", str(tmp_path)])
    assert rc == 0
    header, data = _read(tmp_path / "phi_curve.csv")
    assert header == ["V", "phi_rad", "phi_exact_rad", "phi_w_rad"]
    assert data.shape == (25, 4)
    np.testing.assert_allclose(data[:, 0], np.geomspace(0.1, 10, 25), rtol=1e-9)
    np.testing.assert_allclose(data[:, 1], ridge.rotation(data[:, 0]), rtol=1e-9)
    np.testing.assert_allclose(data[:, 2], np.arctan(data[:, 1]), rtol=1e-9)
    np.testing.assert_allclose(data[:, 3], ridge.interface_rotation(data[:, 0]), rtol=1e-9)
    assert (tmp_path / "phi_curve.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "15.091 deg at V = 0.8596" in out  # the maximum is printed (MODEL: 15.09° at 0.86)


def test_curve_flags_override(tmp_path):
    rc = _run(["analytic", "curve", "--alpha-s", "0.12", "--eps-over-ell", "0.3",
               "--gamma-ratio", "2", "--v-min", "0.5", "--v-max", "2", "--n", "3",
               "--out", str(tmp_path)])
    assert rc == 0
    _, data = _read(tmp_path / "phi_curve.csv")
    expected = ridge.rotation(data[:, 0], alpha_s=0.12, eps_over_ell=0.3, gamma_ratio=2.0)
    np.testing.assert_allclose(data[:, 1], expected, rtol=1e-9)


def test_profile_writes_long_format(tmp_path, capsys):
    rc = _run(["analytic", "profile", "--V", "0,1", "--xi-min", "-2", "--xi-max", "2",
               "--n", "41", "--out", str(tmp_path)])
    assert rc == 0
    header, data = _read(tmp_path / "profiles.csv")
    assert header == ["V", "xi_over_ell", "H_over_ell"]
    assert data.shape == (82, 3)
    assert set(data[:, 0]) == {0.0, 1.0}
    at_origin = data[data[:, 1] == 0.0]
    np.testing.assert_allclose(at_origin[:, 2], [0.54213, 0.43790], rtol=1e-4)  # MODEL §5.5
    assert (tmp_path / "profiles.png").stat().st_size > 10_000
    assert "H(0)/ell = 0.54213" in capsys.readouterr().out


def test_scene_sets_parameters(tmp_path):
    scene = tmp_path / "stiff.toml"
    # G0 = 2 kPa halves ℓ: α_s = 0.019, ε/ℓ = 0.25; γ = 0.076 N/m gives γ/γ_s = 2.
    scene.write_text("[solid]\nshear_modulus = 2000.0\n[fluid]\nsurface_tension = 0.076\n")
    rc = _run(["analytic", "curve", "--scene", str(scene), "--v-min", "0.5", "--v-max", "2",
               "--n", "3", "--out", str(tmp_path)])
    assert rc == 0
    _, data = _read(tmp_path / "phi_curve.csv")
    expected = ridge.rotation(data[:, 0], alpha_s=0.019, eps_over_ell=0.25, gamma_ratio=2.0)
    np.testing.assert_allclose(data[:, 1], expected, rtol=1e-9)
    # an explicit flag wins over the scene
    rc = _run(["analytic", "curve", "--scene", str(scene), "--gamma-ratio", "1", "--v-min",
               "0.5", "--v-max", "2", "--n", "3", "--out", str(tmp_path)])
    _, data = _read(tmp_path / "phi_curve.csv")
    np.testing.assert_allclose(data[:, 1], expected / 2.0, rtol=1e-9)


def test_bad_speed_list_is_an_argparse_error(tmp_path):
    with pytest.raises(SystemExit):
        _run(["analytic", "profile", "--V", "0,fast", "--out", str(tmp_path)])


def test_demo_outputs(tmp_path):
    summary = cli.demo_outputs(0.038, 0.125, 1.0, tmp_path / "demo")
    assert summary["V_max"] == pytest.approx(0.8596, abs=5e-4)
    assert summary["phi_max_deg"] == pytest.approx(15.09, abs=5e-3)
    assert summary["phi_w_max_deg"] == pytest.approx(12.59, abs=5e-3)
    assert summary["H0_static_over_ell"] == pytest.approx(0.54213, rel=1e-4)
    for name in ("phi_curve.csv", "phi_curve.png", "profiles.csv", "profiles.png"):
        assert (tmp_path / "demo" / name).is_file()
    assert math.isfinite(summary["V_max_w"])
