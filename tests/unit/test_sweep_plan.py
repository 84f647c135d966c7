"""`sweep plan` (cost per point, sums, nodes, ranks), the Slurm limits from it, the regime columns
of `collect` and the phase diagram of `sweep plot` (docs/sweeps.md)."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import pytest

from soft_wetting.sweep import plan
from soft_wetting.sweep.cli import main
from soft_wetting.sweep.diagram import STYLE, classify_points, draw, vertical_key
from soft_wetting.sweep.report import collect_rows, plan_rows
from soft_wetting.sweep.spec import load_sweep

pytestmark = pytest.mark.serial  # files and subprocess-free CLI calls; nothing to share

GB = 1e9


@pytest.fixture(scope="module")
def eta_sweep(repo_root):
    return load_sweep(repo_root / "demos" / "sweeps" / "phase_diagram_eta_s.toml")


def test_plan_of_the_phase_diagram_specs(repo_root, eta_sweep):
    gamma = load_sweep(repo_root / "demos" / "sweeps" / "phase_diagram_gamma.toml")
    planned = {}  # each sweep planned once: a plan estimates every point's mesh
    for name, sweep, n_rows in (("gamma", gamma, 4), ("eta_s", eta_sweep, 5)):
        rows = planned[name] = plan_rows(sweep, 128 * GB, 32)
        assert len(rows) >= 20 and len({r[vertical_key(sweep)] for r in rows}) == n_rows
        for r in rows:
            assert r["fluid_dofs"] > 1e5 and r["steps"] > 0 and r["core_h"] > 0, r
            # translating frame, adaptive to dt_max = 0.05 τ over 60 τ, stopped when settled:
            # the expected regime's share of that count; the most a slip may take is the limit's
            count = plan.STEPS_PER_DT_MAX * 60 / 0.05
            factor = {"steady": plan.STEADY_STEPS_FACTOR, "fast_steady": plan.STEADY_STEPS_FACTOR,
                      "stick_slip": plan.SLIP_STEPS_FACTOR}[r["regime_expected"]]
            assert r["steps"] == round(factor * count)
            slow = r["forcing.speed_ratio"] < 0.8  # below every row's analytical onset
            assert r["steps_max"] == round(count if slow else plan.SLIP_STEPS_FACTOR_MAX * count)
    # η_s changes no length: one mesh for every row; lower γ is a larger tube in units of ℓ
    assert len({r["fluid_dofs"] for r in planned["eta_s"]}) == 1
    dofs = [r["fluid_dofs"] for r in planned["gamma"][::6]]
    assert dofs == sorted(dofs, reverse=True)


def test_plan_cli_sum_and_nodes(repo_root, capsys):
    path = str(repo_root / "demos" / "sweeps" / "phase_diagram_eta_s.toml")
    args = ["plan", path, "--directory", "/nonexistent", "--cores-per-node", "32",
            "--memory-per-node", "128"]
    assert main(args + ["--nodes", "1"]) == 0
    one = capsys.readouterr().out
    assert main(args + ["--nodes", "30"]) == 0
    many = capsys.readouterr().out
    line = next(x for x in one.splitlines() if "core-hours" in x)
    assert "30 of 30 points planned" in line
    wall = [float(next(x for x in o.splitlines() if x.startswith("wall time on")).split(": ")[1]
                  .split(" h")[0].replace(",", "")) for o in (one, many)]
    # 30 equal points: 32 slots on one node run all at once, capped by max_concurrent = 32; so
    # 30 nodes are no faster, and the sum of core-hours is 30 × a point's
    assert wall[0] == pytest.approx(wall[1])
    assert main(args + ["--nodes", "0"]) == 2
    assert "--nodes = 0: allowed (0, inf)" in capsys.readouterr().err


def test_the_expected_regime_follows_the_measured_window(eta_sweep):
    point = eta_sweep.points[0]
    onset = plan.onset_speed(point.scene)
    assert 0.8 < onset < 0.9  # the maximum of −H′(0) at the paper's α_s, ε/ℓ, γ/γ_s

    def at(speed, stop_rule="settled"):
        scene = dataclasses.replace(point.scene, forcing=dataclasses.replace(
            point.scene.forcing, speed_ratio=speed), time=dataclasses.replace(
            point.scene.time, stop_rule=stop_rule))
        return plan.expected_regime(scene)

    count = plan.expected_steps(point.scene)
    # below the onset: steady, and it cannot slip, so the count is its most
    assert at(0.5 * onset) == ("steady", plan.STEADY_STEPS_FACTOR * count, count)
    # past the analytical onset but before the measured one: expected steady, may slip
    assert at(1.2 * onset) == ("steady", plan.STEADY_STEPS_FACTOR * count,
                               plan.SLIP_STEPS_FACTOR_MAX * count)
    assert at(2.0) == ("stick_slip", plan.SLIP_STEPS_FACTOR * count,
                       plan.SLIP_STEPS_FACTOR_MAX * count)
    assert at(plan.SLIP_RETURN)[0] == "stick_slip"
    assert at(10.0) == ("fast_steady", plan.STEADY_STEPS_FACTOR * count,
                        plan.SLIP_STEPS_FACTOR_MAX * count)
    # a run to its end time takes the count whatever its regime
    assert at(2.0, "end_time") == ("to end_time", count, count)


def test_makespan_and_ranks_rule(eta_sweep):
    assert plan.makespan([4.0, 3.0, 2.0, 1.0], 2) == 5.0  # longest first: 4+1, 3+2
    assert plan.makespan([5.0, 1.0], 4) == 5.0
    scene = eta_sweep.points[0].scene
    est = plan.estimate(scene, 1)
    assert plan.recommended_ranks(scene, 100 * est.memory_bytes, 8) == 1
    # a core's share (80 % of a node / 8) of half the 1-rank memory: 2 ranks still hold more
    # than half each (each rank has its own base memory), 4 fit
    assert plan.recommended_ranks(scene, 8 * est.memory_bytes / (2 * 0.8), 8) == 4


def test_slurm_limits_from_the_plan(repo_root, eta_sweep, tmp_path, capsys):
    pp = plan.plan_point(eta_sweep.points[0], 1)
    limit = plan.task_limit_s(pp, eta_sweep.points[0].scene, None)
    assert limit >= 1.5 * pp.wall_max_s + 600 and limit < 1.5 * pp.wall_max_s + 1200
    # the limit is set from the most a point may take, never from less than its plan
    assert pp.wall_max_s >= pp.wall_s
    slipping = next(plan.plan_point(p, 1) for p in eta_sweep.points
                    if p.scene.forcing.speed_ratio == 3.0)
    assert slipping.regime == "stick_slip"
    assert slipping.wall_max_s == pytest.approx(
        plan.SLIP_STEPS_FACTOR_MAX / plan.SLIP_STEPS_FACTOR * slipping.wall_s)
    # capped by the scene's wall_time_limit + the margin, and by the site's maximum
    assert plan.task_limit_s(pp, eta_sweep.points[0].scene.__class__(), 3600.0) <= 3600.0
    assert plan.slurm_seconds("1-02:03:04") == 93784 and plan.slurm_seconds("90") == 5400
    assert plan.slurm_time(3601) == "01:01:00"
    groups = plan.task_limits(eta_sweep, list(range(len(eta_sweep.points))))
    assert sum(len(v) for v in groups.values()) == 30
    assert all(plan.slurm_seconds(t) <= 24 * 3600 for t in groups)
    assert main(["submit", str(repo_root / "demos" / "sweeps" / "phase_diagram_eta_s.toml"),
                 "--directory", str(tmp_path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    limit_text = plan.slurm_time(limit)
    # V̄ = 0.3 and 0.6 (the first two of each row of six) are below the onset and cannot slip;
    # the faster points get the longer limit of a possible slip
    slow = "0-1,6-7,12-13,18-19,24-25"
    assert f"sbatch --array={slow}%32 --time={limit_text} slurm_array.sh" in out
    fast = next(line for line in out.splitlines() if line.startswith("sbatch --array=2-5,"))
    assert plan.slurm_seconds(fast.split("--time=")[1].split()[0]) > limit
    # a validate sweep has no plan: the script's [slurm] time alone
    assert plan.task_limits(load_sweep(repo_root / "demos" / "sweeps" / "tiny.toml"), [0]) is None


def _summary(regime: str, period: float = float("nan")) -> dict:
    return {"status": "settled", "steps": 700, "t_over_tau": 12.5, "wall_time_s": 3600.0,
            "regime": {"regime": regime, "reason": "why", "period_over_tau": period,
                       "cycles": 3, "phi_iso_deg_min": 1.0, "phi_iso_deg_mean": 2.0,
                       "phi_iso_deg_max": 3.0, "phi_ridge_tip_deg_mean": 4.0,
                       "v_cl_max": 5.0}}


def test_collect_writes_the_regime_columns(repo_root, tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text('name = "plantest"\n[time]\nend_time_over_tau = 1.0\n')
    path = tmp_path / "s.toml"
    path.write_text(f'scene = "{scene}"\nname = "s"\n[parameters]\n'
                    '"solid.viscosity" = [1.0]\n"forcing.speed_ratio" = [0.3, 1.0, 3.0]\n')
    sweep = load_sweep(path, out=tmp_path / "out")
    for point, summary in zip(sweep.points, (_summary("steady"), _summary("stick_slip", 2.5)),
                              strict=False):
        run = sweep.run_dir(point)
        run.mkdir(parents=True)
        (run / "summary.json").write_text(json.dumps(summary))
    assert main(["collect", str(path), "--directory", str(tmp_path / "out")]) == 0
    rows = list(csv.DictReader(open(sweep.root / "results.csv")))
    assert [r["state"] for r in rows] == ["done", "done", "pending"]
    assert [r["regime"] for r in rows] == ["steady", "stick_slip", ""]
    assert rows[1]["period_over_tau"] == "2.5" and rows[1]["phi_iso_deg_min"] == "1.0"
    assert rows[1]["phi_iso_deg_max"] == "3.0" and rows[1]["phi_ridge_tip_deg_mean"] == "4.0"
    assert rows[0]["steps"] == "700" and rows[0]["wall_time_s"] == "3600.0"
    assert collect_rows(sweep)[2]["regime"] is None


def test_collect_judges_a_run_by_the_current_rule_not_its_summarys(tmp_path):
    # summary.json keeps the verdict of the rule of the day the run ended; collect reads the
    # metrics again, as the figures do (a limit cycle the run's own rule had called unsettled)
    scene = tmp_path / "scene.toml"
    scene.write_text('name = "plantest"\n[time]\nend_time_over_tau = 12.0\n')
    path = tmp_path / "s.toml"
    path.write_text(f'scene = "{scene}"\nname = "s"\n[parameters]\n"forcing.speed_ratio" = [1.0]\n')
    sweep = load_sweep(path, out=tmp_path / "out")
    run = sweep.run_dir(sweep.points[0])
    run.mkdir(parents=True)
    (run / "summary.json").write_text(json.dumps(_summary("unsettled")))
    (run / "scene.toml").write_text(scene.read_text() + "[forcing]\nspeed_ratio = 1.0\n")
    lines = ["step,t_over_tau,v_cl,z_cl,phi_iso_deg"]
    for i in range(1201):
        t = 0.01 * i
        v, phi = 1 + 0.5 * math.sin(math.pi * t), 8 + 3 * math.cos(math.pi * t)
        lines.append(f"{i},{t},{v},{t},{phi}")
    (run / "metrics.csv").write_text("\n".join(lines) + "\n")
    (row,) = collect_rows(sweep)
    assert row["regime"] == "stick_slip"
    assert float(row["period_over_tau"]) == pytest.approx(2.0, rel=0.01)
    (run / "metrics.csv").unlink()  # no metrics: the summary's verdict
    assert collect_rows(sweep)[0]["regime"] == "unsettled"


def _row(v, y, state="done", regime="steady"):
    return {"forcing.speed_ratio": v, "solid.viscosity": y, "state": state, "regime": regime}


def test_fast_steady_is_steady_above_the_stick_slip_of_its_row():
    rows = [_row(0.3, 1.0), _row(1.0, 1.0, regime="stick_slip"), _row(3.0, 1.0),
            _row(0.3, 3.0), _row(3.0, 3.0),  # no stick-slip in this row: steady, not fast
            _row(1.0, 3.0, regime="unsettled"), _row(10.0, 3.0, state="failed"),
            _row(10.0, 1.0, state="stopped"), _row(0.6, 1.0, regime=None)]
    assert classify_points(rows, "solid.viscosity") == [
        "steady", "stick_slip", "fast_steady", "steady", "steady", "unsettled", "failed",
        "not_done", "unsettled"]


def test_plot_colours_by_regime_and_marks_the_rest(tmp_path, monkeypatch):
    import matplotlib.axes

    calls = []
    real = matplotlib.axes.Axes.scatter

    def spy(self, x, y, **kw):
        calls.append((kw.get("label"), kw.get("facecolors", kw.get("c")), list(x)))
        return real(self, x, y, **kw)

    monkeypatch.setattr(matplotlib.axes.Axes, "scatter", spy)
    rows = [_row(0.3, 1.0), _row(1.0, 1.0, regime="stick_slip"), _row(3.0, 1.0),
            _row(1.0, 3.0, regime="unsettled"), _row(10.0, 3.0, state="failed")]
    out = draw(rows, "solid.viscosity", tmp_path / "d.png", onset={1.0: 0.86, 3.0: 0.86})
    assert out.stat().st_size > 1000
    got = {label: (face, xs) for label, face, xs in calls}
    assert got == {"steady": ("tab:blue", [0.3]), "stick-slip": ("tab:red", [1.0]),
                   "fast steady": ("gold", [3.0]), "unsettled": ("none", [1.0]),
                   "failed": ("black", [10.0])}
    # the marks of points without a regime are not a regime's colour
    regime_colours = {STYLE[k][0] for k in ("steady", "stick_slip", "fast_steady")}
    assert not {STYLE[k][0] for k in ("unsettled", "failed", "not_done")} & regime_colours


def test_onset_line_of_the_specs(eta_sweep):
    from soft_wetting.sweep.diagram import onset_speeds

    speeds = onset_speeds(eta_sweep, "solid.viscosity")
    # η_s changes nothing the analytical model sees: the maximum of −H′(0) at the paper's α_s
    assert len(speeds) == 5 and all(abs(v - 0.86) < 0.01 for v in speeds.values())


def test_the_vertical_axis_of_a_single_zip_table_is_its_first_key_after_the_speed(repo_root):
    """The reservoir diagrams are one zip table (their tube lengths follow both axes): γ is the
    vertical axis of Fig. 5a's; --vertical names another swept key, and an unswept one is refused
    with the allowed keys."""
    gamma = load_sweep(repo_root / "demos" / "sweeps" / "phase_diagram_gamma_reservoir.toml")
    assert vertical_key(gamma) == "fluid.surface_tension"
    assert vertical_key(gamma, "solid.surface_tension") == "solid.surface_tension"
    with pytest.raises(ValueError, match=r"--vertical solid\.colour: neither a swept key.*"
                                         r"allowed: fluid\.surface_tension"):
        vertical_key(gamma, "solid.colour")
    # a number the sweep keeps fixed: a one-row sweep is drawn as the row it extends
    assert vertical_key(gamma, "solid.viscosity") == "solid.viscosity"


def test_a_one_row_sweep_is_drawn_at_the_fixed_value_it_names(repo_root, tmp_path):
    from soft_wetting.sweep.diagram import onset_speeds, plot_sweep

    matched = load_sweep(repo_root / "demos" / "sweeps"
                         / "phase_diagram_eta_s_reservoir_matched.toml")
    rows = [{"index": p.index, **p.parameters, "state": "done",
             "regime": "stick_slip" if p.parameters["forcing.speed_ratio"] > 1 else "steady"}
            for p in matched.points]
    out = plot_sweep(matched, rows, tmp_path / "row.png", "solid.viscosity")
    assert out.stat().st_size > 0
    assert list(onset_speeds(matched, "solid.viscosity")) == [1.0]  # one row, at η_s = 1
