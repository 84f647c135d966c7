"""The paper's figures from synthetic run directories: steady slow, a limit cycle, steady fast.

Each rank writes into its own temporary root (tests/conftest.py), so these run under mpiexec too.
"""

import csv
import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from soft_wetting.analysis import paper_figures as pf
from soft_wetting.errors import SceneError

# the limit cycle: stick (v_cl = V_STICK, φ ramps up) then slip (v_cl spikes, φ drops back)
P, T_STICK, V_STICK = 2.0, 1.6, 0.2


def write_run(path: Path, v_bar: float, t, v, phi, profile: bool = False, overrides=()) -> Path:
    """A run directory as `soft-wetting run` leaves it (the paper's α_s and ε/ℓ are the default
    scene's): scene.toml, metrics.csv, summary.json and, if asked, ridge_profiles.csv."""
    from soft_wetting.config import load_scene, scene_to_toml

    path.mkdir(parents=True)
    scene = load_scene(overrides=[f"forcing.speed_ratio={v_bar}",
                                  "mesh.contact_line_size_over_ell=0.1", *overrides])
    (path / "scene.toml").write_text(scene_to_toml(scene))
    z = 10.0 + np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    with open(path / "metrics.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "t_over_tau", "z_cl", "v_cl", "phi_iso_deg", "phi_force_deg",
                    "phi_ridge_tip_deg"])
        for i in range(t.size):
            w.writerow([i, t[i], z[i], v[i], 0.8 * phi[i], 0.85 * phi[i], phi[i]])
    (path / "summary.json").write_text(json.dumps(
        {"speed_ratio": v_bar, "ranks": 2, "fluid_dofs": 1000, "solid_dofs": 500,
         "loop_wall_time_s": 12.5, "wall_time_s": 13.0}))
    if profile:
        xi = np.linspace(-8.0, 8.0, 65)
        with open(path / "ridge_profiles.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t_over_tau", "z_over_ell", "z_minus_z_cl_over_ell", "H_over_ell"])
            for t_out, height in ((1.0, 0.1), (t[-1], 0.3)):  # the last one is drawn
                for x in xi:
                    w.writerow([t_out, x + z[-1], x, height * math.exp(-abs(x))])
    return path


def steady(path: Path, v_bar: float, **kw) -> Path:
    t = np.arange(0.0, 6.0, 0.01)
    approach = np.exp(-t / 0.4)
    return write_run(path, v_bar, t, v_bar * (1 - 0.5 * approach), 8.0 * (1 - approach), **kw)


def cycle(path: Path, v_bar: float = 1.0) -> Path:
    t = np.arange(0.0, 8.5 * P, 0.005)
    s = t % P
    stick = s < T_STICK
    t_slip = P - T_STICK
    peak = V_STICK + 2 * (v_bar - V_STICK) * P / t_slip  # the cycle's mean speed is V̄
    v = np.where(stick, V_STICK,
                 V_STICK + (peak - V_STICK) * np.sin(np.pi * (s - T_STICK) / t_slip) ** 2)
    phi = np.where(stick, 4.0 + 8.0 * s / T_STICK, 12.0 - 8.0 * (s - T_STICK) / t_slip)
    return write_run(path, v_bar, t, v, phi)


def table(fig) -> dict[str, dict[str, str]]:
    with open(fig.csv) as fh:
        return {r["run"]: r for r in csv.DictReader(fh)}


def test_the_four_figures_are_written_with_each_runs_regime_and_the_stick_slip_range(tmp_path):
    slow = steady(tmp_path / "slow", 0.3, profile=True)
    runs = pf.load_runs([cycle(tmp_path / "cycle"), steady(tmp_path / "fast", 5.0), slow])
    assert [r.name for r in runs] == ["slow", "cycle", "fast"]  # sorted by V̄
    out = tmp_path / "figures"
    fig4 = pf.fig4_phi_vs_speed(runs, out)
    rows = table(fig4)
    assert {k: r["regime_class"] for k, r in rows.items()} == {
        "slow": "steady_slow", "cycle": "stick_slip", "fast": "steady_fast"}
    c = rows["cycle"]
    for m in pf.MEASURES:
        assert float(c[f"{m}_min"]) < float(c[f"{m}_mean"]) < float(c[f"{m}_max"])
    assert float(c["phi_ridge_tip_deg_min"]) == pytest.approx(4.0, abs=0.05)
    assert float(c["phi_ridge_tip_deg_max"]) == pytest.approx(12.0, abs=0.05)
    assert float(c["period_over_tau"]) == pytest.approx(P, rel=0.02)
    assert (c["ranks"], c["fluid_dofs"], c["loop_wall_time_s"]) == ("2", "1000", "12.5")
    lo, hi = fig4.stick_slip_range
    assert lo <= 1.0 <= hi and hi < 5.0 and lo > 0.3
    for draw in (pf.fig2_phi_vs_position, pf.fig3_phase_portraits, pf.fig1b_ridge_profiles):
        fig1b = draw(runs, out)
        assert fig1b.png.stat().st_size > 10_000 and fig1b.csv.is_file()
    assert sorted(n.split(":")[0] for n in fig1b.notes) == sorted(
        [str(tmp_path / "cycle"), str(tmp_path / "fast")])  # they have no profiles
    with open(fig1b.csv) as fh:
        prof = list(csv.DictReader(fh))
    assert {r["run"] for r in prof} == {"slow"} and len(prof) == 65
    assert all(float(r["t_over_tau"]) > 1.0 for r in prof)  # the last profile
    assert all(math.isfinite(float(r["H_model_over_ell"])) for r in prof)


def test_the_fast_colour_starts_at_the_analytic_maximums_speed(tmp_path):
    runs = pf.load_runs([steady(tmp_path / "a", 0.8), steady(tmp_path / "b", 0.9)])
    assert pf.analytic_peak_speed(runs[0].groups) == pytest.approx(0.86, abs=0.01)
    assert [pf.regime_class(r) for r in runs] == ["steady_slow", "steady_fast"]


def test_without_stick_slip_nothing_is_shaded_and_a_drifting_run_still_has_its_points(tmp_path):
    t = np.arange(0.0, 4.0, 0.01)
    creeping = write_run(tmp_path / "creep", 0.5, t, np.full_like(t, 0.5), 6.0 + 0.2 * t)
    runs = pf.load_runs([steady(tmp_path / "slow", 0.3), creeping])
    fig = pf.fig4_phi_vs_speed(runs, tmp_path / "out", measure="phi_iso_deg")
    assert fig.stick_slip_range is None
    assert fig.notes == ["no stick-slip run: nothing shaded"]
    row = table(fig)["creep"]
    assert row["regime"] == "unsettled"
    # over the classifier's last half, from ≈ 2τ to 4τ: φ_iso = 0.8 (6 + 0.2 t); its grid starts
    # after the smoothing width (≈ 0.1τ here), which moves the window's start by up to 0.1τ
    # (0.016 in φ: 0.0144 measured)
    assert float(row["phi_iso_deg_min"]) == pytest.approx(0.8 * 6.4, abs=0.02)
    assert float(row["phi_iso_deg_mean"]) == pytest.approx(0.8 * 6.6, abs=0.02)


def test_runs_at_two_alpha_s_get_a_model_curve_each(tmp_path):
    from soft_wetting.config import load_scene

    h_s = load_scene().geometry.wall_thickness
    runs = pf.load_runs([steady(tmp_path / "thin", 0.3),
                         steady(tmp_path / "thick", 0.3,
                                overrides=[f"geometry.wall_thickness={2 * h_s}"])])
    fig = pf.fig4_phi_vs_speed(runs, tmp_path / "out")
    assert sorted(g[0] for g in fig.model_groups) == pytest.approx(
        sorted(r.alpha_s for r in runs))
    assert runs[0].alpha_s != pytest.approx(runs[1].alpha_s)


def load_script_cli():
    path = Path(__file__).parents[2] / "demos" / "paper" / "_cli.py"
    spec = importlib.util.spec_from_file_location("paper_cli", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_directory_that_is_not_a_run_is_an_input_error_naming_it(tmp_path, capsys):
    good = steady(tmp_path / "good", 0.3)
    bad = tmp_path / "empty"
    bad.mkdir()
    with pytest.raises(SceneError, match="metrics.csv missing"):
        pf.load_run(bad)
    cli = load_script_cli()
    assert cli.main("fig4", "", [str(good), str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{bad}: not a run directory" in err
    assert cli.main("fig2", "", [str(good), "--out", str(tmp_path / "o")]) == 0
    assert "fig2_phi_vs_position.png" in capsys.readouterr().out
