"""The regime classifier on synthetic records: steady, decaying, limit cycle, noise, cell wiggle."""

import math

import numpy as np
import pytest

from soft_wetting.analysis.regime import Rule, classify


def record(t, v, **signals):
    """Metrics rows: t, v_cl, the lab-frame z_cl (∫ v dt) and the given signals at each t."""
    t = np.asarray(t, float)
    v = np.asarray(v, float)
    z = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    rows = []
    for i in range(t.size):
        row = {"t_over_tau": t[i], "v_cl": v[i], "z_cl": z[i]}
        row.update({k: float(np.asarray(s)[i]) for k, s in signals.items()})
        rows.append(row)
    return rows


def uneven_times(end, rng, small=0.005, large=0.05):
    """Adaptive-like steps: random between `small` and `large`."""
    return np.concatenate(([0.0], np.cumsum(rng.uniform(small, large, int(2 * end / small)))))


def test_plateau_after_an_approach_is_steady_and_the_transient_ends_where_it_enters_the_band():
    rng = np.random.default_rng(1)
    t = uneven_times(6.0, rng)
    t = t[t <= 6.0]
    phi = 8.0 - 4.0 * np.exp(-t / 0.5)
    out = classify(record(t, 1.0 - 0.5 * np.exp(-t / 0.5), phi_iso_deg=phi), 0.1, 1.0)
    assert out["regime"] == "steady"
    # the band is ±5 % of 8°: 4 e^(−t/0.5) < 0.4 from t = 1.15τ; the trailing mean over
    # T_cell = 0.1τ lags by up to 0.1τ
    assert 1.1 < out["transient_end_over_tau"] < 1.3
    a = out["window_start_over_tau"]  # the time mean of φ over [a, 6]
    exact = 8.0 - 2.0 * (math.exp(-2 * a) - math.exp(-12.0)) / (6.0 - a)
    assert out["phi_iso_deg_mean"] == pytest.approx(exact, rel=1e-4)
    assert out["v_cl_max"] == pytest.approx(1.0, rel=1e-3)
    assert math.isnan(out["period_over_tau"]) and out["cycles"] == 0


def decaying(end):
    t = np.arange(0.0, end, 0.02)
    envelope = np.exp(-t / 2.0)
    return record(t, 1.0 + 0.5 * envelope * np.cos(2 * np.pi * t / 1.5),
                  phi_iso_deg=8.0 + 3.0 * envelope * np.sin(2 * np.pi * t / 1.5))


def test_a_decaying_oscillation_is_steady_once_decayed_and_unsettled_while_decaying():
    out = classify(decaying(12.0), 0.1, 1.0)
    assert out["regime"] == "steady"
    # the swing enters the ±5 % band when 0.5 e^(−t/2) < 0.05 (v_cl, the later one): t = 4.6τ
    assert 3.5 < out["transient_end_over_tau"] < 4.8
    early = classify(decaying(4.5), 0.1, 1.0)
    assert early["regime"] == "unsettled"
    assert early["cycles"] < 3  # each cycle is e^(−0.75) = 0.47 of the one before


P, T_STICK, V_STICK, V_BAR = 2.3, 2.0, 0.2, 1.0
T_SLIP = P - T_STICK
# slip: v = V_STICK + (peak − V_STICK) sin²(π s/T_SLIP), so the cycle's mean speed is V̄
V_PEAK = V_STICK + 2 * (V_BAR * P - V_STICK * P) / T_SLIP


def relaxation_oscillator(cycles_transient=2, cycles_settled=6, tail=0.7):
    """Stick: φ ramps 4° → 12°, v_cl = 0.2; slip: φ drops back, v_cl spikes. Steps of 0.05τ in
    stick, 0.005τ in slip; the first cycles swing 1.5× wider (a transient)."""
    t_list, t = [0.0], 0.0
    end = (cycles_transient + cycles_settled + tail) * P
    while t < end:
        t += 0.005 if (t % P) > T_STICK - 0.05 else 0.05
        t_list.append(t)
    t = np.array(t_list)
    s = t % P
    stick = s < T_STICK
    phi = np.where(stick, 4.0 + 8.0 * s / T_STICK, 12.0 - 8.0 * (s - T_STICK) / T_SLIP)
    v = np.where(stick, V_STICK,
                 V_STICK + (V_PEAK - V_STICK) * np.sin(np.pi * (s - T_STICK) / T_SLIP) ** 2)
    wide = np.where(t < cycles_transient * P, 1.5, 1.0)
    phi = 8.0 + (phi - 8.0) * wide
    v = V_BAR + (v - V_BAR) * wide
    return record(t, v, phi_iso_deg=phi, phi_ridge_tip_deg=phi + 2.0)


def test_a_limit_cycle_is_stick_slip_with_its_period_travel_and_cycle_count():
    out = classify(relaxation_oscillator(), 0.1, V_BAR)
    assert out["regime"] == "stick_slip"
    assert out["period_over_tau"] == pytest.approx(P, rel=0.02)
    assert out["period_travel_over_ell"] == pytest.approx(V_BAR * P, rel=0.02)
    # v_cl (the widest swing) rises through its mean early in each slip: 8 such crossings in
    # 8.7 periods, 7 cycles between them; the two that hold a 1.5× slip are not repeatable
    assert out["cycles"] == 5
    assert 2 * P - 0.1 < out["transient_end_over_tau"] < 2 * P + T_STICK + 0.1
    assert out["phi_iso_deg_min"] == pytest.approx(4.0, abs=0.05)
    assert out["phi_iso_deg_max"] == pytest.approx(12.0, abs=0.05)
    assert out["phi_iso_deg_mean"] == pytest.approx(8.0, rel=0.01)
    assert out["v_cl_max"] == pytest.approx(V_PEAK, rel=0.01)
    assert out["v_cl_min"] == pytest.approx(V_STICK, rel=1e-9)
    # slipping (v_cl above its mean 1) is part of the slip phase only
    assert 0.0 < out["slip_fraction"] < T_SLIP / P
    assert out["repeatability"] < 0.01


def test_too_few_cycles_are_unsettled_and_the_required_count_is_a_parameter():
    rows = relaxation_oscillator(cycles_transient=0, cycles_settled=3, tail=0.1)
    assert classify(rows, 0.1, V_BAR)["regime"] == "unsettled"  # 2 complete cycles
    assert classify(rows, 0.1, V_BAR, rule=Rule(cycles=2))["regime"] == "stick_slip"


def test_a_noisy_plateau_is_steady():
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 5.0, 0.02)
    out = classify(record(t, 1.0 + 0.01 * rng.normal(size=t.size),
                          phi_iso_deg=8.0 + 0.08 * rng.normal(size=t.size)), 0.1, 1.0)
    assert out["regime"] == "steady"
    assert out["transient_end_over_tau"] < 0.5


def test_the_contact_line_crossing_cells_is_steady_not_stick_slip():
    """V̄ = 2, h_cl = 0.12ℓ: a sawtooth wiggle of period h/V̄ = 0.06τ, ±0.3° in the ridge-tip
    slope and ±0.27 in v_cl (the lab-frame validation runs' numbers)."""
    h, v_bar = 0.12, 2.0
    t = np.arange(0.0, 4.0, 0.004)
    saw = 2 * ((t * v_bar / h) % 1.0) - 1.0
    rows = record(t, v_bar + 0.27 * saw, phi_ridge_tip_deg=10.1 + 0.3 * saw,
                  phi_iso_deg=8.0 + 0.25 * np.sin(2 * np.pi * t * v_bar / h))
    out = classify(rows, h, v_bar)
    assert out["regime"] == "steady"
    assert out["cell_period_over_tau"] == pytest.approx(0.06)
    # the reported extremes are the raw wiggle's, ±0.3° sampled 15 times a period
    swing = out["phi_ridge_tip_deg_max"] - out["phi_ridge_tip_deg_min"]
    assert 0.6 * 14 / 15 - 1e-9 <= swing <= 0.6
    # without the cell period the ±13.5 % v_cl wiggle is outside the band: not steady
    assert classify(rows, 0.0, v_bar)["regime"] != "steady"


def test_a_too_short_record_is_unsettled():
    t = np.arange(0.0, 0.6, 0.02)
    out = classify(record(t, np.ones_like(t), phi_iso_deg=np.full_like(t, 8.0)), 0.1, 1.0)
    assert out["regime"] == "unsettled" and "record" in out["reason"]
    assert classify(record([0.0], [1.0]), 0.1, 1.0)["regime"] == "unsettled"
    # shorter than one cell period (0.1τ here): nothing left after the smoothing
    short = classify(record([0.0, 0.02, 0.04], [1.0] * 3), 0.1, 1.0)
    assert short["regime"] == "unsettled" and "record" in short["reason"]


def test_uneven_steps_give_time_weighted_means():
    """Dense steps in one half of the record must not weigh it more: the mean of a step in φ
    sampled 10× denser after t = 3 is still the time average."""
    t = np.concatenate((np.arange(0.0, 3.0, 0.05), np.arange(3.0, 6.0 + 1e-9, 0.005)))
    phi = 8.0 + 0.2 * (t >= 3.0)  # within the band: steady from the start
    out = classify(record(t, np.ones_like(t), phi_iso_deg=phi), 0.1, 1.0)
    assert out["regime"] == "steady"
    start = out["window_start_over_tau"]
    expected = 8.0 + 0.2 * (6.0 - 3.0) / (6.0 - start)
    assert out["phi_iso_deg_mean"] == pytest.approx(expected, abs=0.01)


def write_run(path, rows, *overrides):
    """A run directory as `soft-wetting run` leaves it: scene.toml and metrics.csv."""
    import csv

    from soft_wetting.config import load_scene, scene_to_toml

    path.mkdir()
    scene = load_scene(overrides=["forcing.speed_ratio=1", *overrides])
    (path / "scene.toml").write_text(scene_to_toml(scene))
    with open(path / "metrics.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


@pytest.mark.serial
def test_analyse_prints_the_regime_of_a_run_directory(tmp_path, capsys):
    import json

    from soft_wetting.cli import main

    write_run(tmp_path / "cycle", relaxation_oscillator(), "mesh.contact_line_size_over_ell=0.1")
    assert main(["analyse", str(tmp_path / "cycle"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["regime"] == "stick_slip" and out["cycles"] == 5
    assert out["period_over_tau"] == pytest.approx(P, rel=0.02)
    # settled_cycles comes from the run's scene: 6 repeatable cycles are asked for, 5 are there
    write_run(tmp_path / "strict", relaxation_oscillator(), "time.settled_cycles=6")
    assert main(["analyse", str(tmp_path / "strict")]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith(f"{tmp_path / 'strict'}: unsettled")
    assert "phi_iso_deg_mean: " in text and "where the time went" not in text
    # a finished coupled run's summary also says where its time went, as shares of the loop
    (tmp_path / "strict" / "summary.json").write_text(json.dumps(
        {"time_breakdown_s": {"fluid solve": 3.0, "solid solve": 1.0}}))
    assert main(["analyse", str(tmp_path / "strict")]) == 0
    text = capsys.readouterr().out
    assert "where the time went (4 s" in text and "75.0 %" in text and "25.0 %" in text
    # not a run directory: a scene error (status 2) naming the missing file
    assert main(["analyse", str(tmp_path)]) == 2
    assert "metrics.csv does not exist" in capsys.readouterr().err


def test_a_slow_drift_inside_the_band_is_unsettled_with_last_half_statistics():
    """A ramp of 2 % per τ stays inside the ±5 % band but drifts (> 1 % per τ): unsettled, and
    Fig. 4 still needs its min/mean/max, taken over the last half as for other unsettled records."""
    t = np.arange(0.0, 3.0, 0.01)
    phi = 8.0 * (1.0 + 0.02 * (t - 1.5))
    out = classify(record(t, np.ones_like(t), phi_iso_deg=phi), 0.1, 1.0)
    assert out["regime"] == "unsettled" and "drifts" in out["reason"]
    assert out["window_start_over_tau"] == pytest.approx(1.5, abs=0.11)
    # the time mean of the ramp over [1.5, 2.99]: its middle, 8·(1 + 0.02·0.745)
    assert out["phi_iso_deg_mean"] == pytest.approx(8.0 * (1 + 0.02 * 0.745), rel=2e-3)
    assert out["phi_iso_deg_max"] == pytest.approx(phi[-1])


def test_a_plateau_below_the_imposed_speed_is_a_spring_still_filling_not_steady():
    """v_cl flat at 0.89 V̄ with φ flat: every band and drift test passes, but a steady meniscus
    fed at V̄ moves at V̄ (the reservoir-fed V̄ = 0.1 run of docs/paper.md looked like this)."""
    t = np.arange(0.0, 10.0, 0.02)
    rows = record(t, np.full_like(t, 0.089), phi_iso_deg=np.full_like(t, 2.4))
    out = classify(rows, 0.12, 0.1)
    assert out["regime"] == "unsettled" and "not the imposed" in out["reason"]
    assert out["v_cl_mean"] == pytest.approx(0.089)
    at_speed = classify(record(t, np.full_like(t, 0.098), phi_iso_deg=np.full_like(t, 2.4)),
                        0.12, 0.1)
    assert at_speed["regime"] == "steady"  # within the 5 % band of V̄


def test_a_reservoirs_stiff_start_is_transient_whatever_the_signals_do():
    """The flat record at 0.98 V̄ that is steady above is unsettled while its rows say the
    reservoir is still in its stiff start, and steady over the rows after it ended, whose window
    the statistics then cover (V̄ = 0.1 on the paper channel stopped at 0.975 V̄ before this).
    After the start 10τ remain: more than the smoothing's cell period 1.2τ and the 3.6τ span."""
    t = np.arange(0.0, 16.0, 0.02)
    flat = dict(phi_iso_deg=np.full_like(t, 2.4))
    still = record(t, np.full_like(t, 0.098), **flat, reservoir_starting=np.ones_like(t))
    out = classify(still, 0.12, 0.1)
    assert out["regime"] == "unsettled" and "stiff start has not ended" in out["reason"]
    ended = record(t, np.where(t < 6.0, 0.098, 0.1), **flat,
                   reservoir_starting=(t < 6.0).astype(float))
    out = classify(ended, 0.12, 0.1)
    assert out["regime"] == "steady" and out["window_start_over_tau"] >= 6.0
    assert out["v_cl_mean"] == pytest.approx(0.1)
    never = record(t, np.full_like(t, 0.1), **flat, reservoir_starting=np.zeros_like(t))
    assert classify(never, 0.12, 0.1)["regime"] == "steady"  # soft from the start


def period_doubled(end=30.0, big=1.0, small=0.8):
    """Two slips per period that alternate in size (Fig. 4's channel at V̄ = 3): v_cl swings
    about V̄ = 3 with sub-cycles of 2.6τ whose swing alternates `big`/`small`."""
    t = np.arange(0.0, end, 0.01)
    sub = 2.6
    k = np.floor(t / sub)
    amp = np.where(k % 2 == 0, big, small)
    s = np.sin(2 * np.pi * t / sub)
    return record(t, 3.0 + 1.4 * amp * s, phi_iso_deg=8.4 - 1.5 * amp * s)


def test_a_period_doubled_cycle_is_stick_slip_with_two_slips_per_period():
    out = classify(period_doubled(), 0.05, 3.0)
    assert out["regime"] == "stick_slip" and "period doubled" in out["reason"]
    assert out["crossings_per_period"] == 2
    assert out["period_over_tau"] == pytest.approx(5.2, rel=0.01)
    assert out["v_cl_max"] == pytest.approx(4.4, rel=0.01)  # the bigger slip's peak
    # equal slips are the ordinary cycle of one crossing per period
    plain = classify(period_doubled(big=1.0, small=1.0), 0.05, 3.0)
    assert plain["regime"] == "stick_slip" and plain["crossings_per_period"] == 1
    assert plain["period_over_tau"] == pytest.approx(2.6, rel=0.01)
    # slips of random sizes repeat neither way
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 30.0, 0.01)
    amp = rng.uniform(0.5, 1.0, 20)[np.floor(t / 2.6).astype(int)]
    s = np.sin(2 * np.pi * t / 2.6)
    noisy = classify(record(t, 3.0 + 1.4 * amp * s, phi_iso_deg=8.4 - 1.5 * amp * s), 0.05, 3.0)
    assert noisy["regime"] == "unsettled"
