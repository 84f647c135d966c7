"""Sweeps: expansion, precedence, validation up front, run_ids, the Slurm script, local runs,
restart decisions, status and collect. No solver runs: points are run with command = "validate"
or with a stand-in interpreter that records its arguments."""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import signal
import stat
import threading
import time
from pathlib import Path

import pytest

from soft_wetting.config import load_scene
from soft_wetting.errors import SceneError
from soft_wetting.io.rundir import run_id_for
from soft_wetting.sweep.cli import main
from soft_wetting.sweep.runner import decide, execute_point, run_points, write_manifest
from soft_wetting.sweep.slurm import array_ranges, array_script
from soft_wetting.sweep.spec import load_sweep, parse_indices
from soft_wetting.sweep.state import PointLock, point_state

pytestmark = pytest.mark.serial  # subprocesses and files; nothing to share between ranks


@pytest.fixture
def scene(tmp_path) -> Path:
    """A scene of our own (the demos change): the schema's paper defaults plus a few values."""
    path = tmp_path / "scene.toml"
    path.write_text('name = "sweeptest"\n[forcing]\nspeed_ratio = 0.3\n'
                    '[time]\nend_time_over_tau = 1.0\ndt_over_tau = 0.02\n')
    return path


def write_sweep(tmp_path: Path, scene: Path, body: str, name: str = "s") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'scene = "{scene}"\nname = "{name}"\n{body}')
    return path


@pytest.fixture
def fake_python(tmp_path, monkeypatch) -> tuple[Path, Path]:
    """An 'interpreter' that appends its arguments to a file; exits 7 with an error line for
    speed_ratio=0.3."""
    args = tmp_path / "fake_args.txt"
    exe = tmp_path / "fake_python"
    exe.write_text('#!/bin/sh\necho "$@" >> "$FAKE_ARGS"\n'
                   'case "$*" in *speed_ratio=0.3*) echo "step 1"; echo "error: disk full" >&2;'
                   ' echo "a last line"; exit 7;; esac\nexit 0\n')
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("FAKE_ARGS", str(args))
    return exe, args


def test_grid_is_the_cartesian_product_last_key_fastest(tmp_path, scene):
    path = write_sweep(tmp_path, scene, '[parameters]\n"forcing.speed_ratio" = [0.1, 1.0]\n'
                       '"solid.viscosity" = [1.0, 3.0, 9.0]\n')
    sweep = load_sweep(path, out=tmp_path / "out")
    assert [p.parameters for p in sweep.points][:4] == [
        {"forcing.speed_ratio": 0.1, "solid.viscosity": 1.0},
        {"forcing.speed_ratio": 0.1, "solid.viscosity": 3.0},
        {"forcing.speed_ratio": 0.1, "solid.viscosity": 9.0},
        {"forcing.speed_ratio": 1.0, "solid.viscosity": 1.0}]
    assert len(sweep.points) == 6
    assert [p.scene.solid.viscosity for p in sweep.points] == [1.0, 3.0, 9.0] * 2
    assert sweep.root == (tmp_path / "out" / "s").resolve()


def test_zip_pairs_the_lists_and_needs_equal_lengths(tmp_path, scene):
    body = ('mode = "zip"\n[parameters]\n"forcing.speed_ratio" = [0.1, 0.3, 1.0]\n'
            'solid.viscosity = [1.0, 2.0, 4.0]\n')  # the unquoted (nested) key form works too
    sweep = load_sweep(write_sweep(tmp_path, scene, body))
    assert [(p.scene.forcing.speed_ratio, p.scene.solid.viscosity) for p in sweep.points] == [
        (0.1, 1.0), (0.3, 2.0), (1.0, 4.0)]
    bad = body.replace("[1.0, 2.0, 4.0]", "[1.0, 2.0]")
    with pytest.raises(SceneError, match=r"equal length.*forcing.speed_ratio: 3.*viscosity: 2"):
        load_sweep(write_sweep(tmp_path, scene, bad))


def test_precedence_scene_file_base_parameters_set(tmp_path, scene):
    # the scene file: speed_ratio 0.3, end_time_over_tau 1.0, dt_over_tau 0.02
    body = ('[base]\nforcing.speed_ratio = 0.5\ntime.end_time_over_tau = 2.0\n'
            '[base.solid]\nviscosity = 5.0\n'
            '[parameters]\n"solid.viscosity" = [7.0]\n')
    sweep = load_sweep(write_sweep(tmp_path, scene, body), overrides=["time.end_time_over_tau=4"])
    s = sweep.points[0].scene
    assert s.time.dt_over_tau == 0.02          # scene file (not overridden)
    assert s.forcing.speed_ratio == 0.5        # base beats the scene file
    assert s.solid.viscosity == 7.0            # parameters beat base
    assert s.time.end_time_over_tau == 4.0     # --set beats base
    # The subprocess gets the same layers in the same order, as --set arguments.
    args = sweep.set_arguments(sweep.points[0])
    sets = [args[i + 1] for i in range(0, len(args), 2)]
    assert sets == ["forcing.speed_ratio=0.5", "time.end_time_over_tau=2.0",
                    "solid.viscosity=5.0", "solid.viscosity=7.0", "time.end_time_over_tau=4"]


@pytest.mark.parametrize("body, message", [
    ('paramters = {}\n', r"unknown key 'paramters'; did you mean 'parameters'"),
    ('[parameters]\n"forcing.sped_ratio" = [1.0]\n',
     r"unknown key 'parameters.forcing.sped_ratio'; did you mean 'forcing.speed_ratio'"),
    ('[parameters]\n"forcing.speed_ratio" = 0.3\n', r"expected a list of values, e.g. \[0.3\]"),
    ('[parameters]\n"forcing.speed_ratio" = []\n', r"empty list"),
    ('[parameters]\n', r"\[parameters\] is missing or empty"),
    ('mode = "product"\n[parameters]\n"forcing.speed_ratio" = [1.0]\n',
     r"mode = 'product' is not allowed: choose one of grid, zip"),
    ('[parameters]\n"output.fields_every" = [1, 2]\n', r"output section is not part"),
    ('[parameters]\n"forcing.speed_ratio" = [1.0]\n[run]\ncommand = "go"\n',
     r"run.command = 'go' is not allowed: choose one of run, validate"),
    ('[parameters]\n"forcing.speed_ratio" = [1.0]\n[slurm]\ncpus_per_tasks = 4\n',
     r"unknown key 'slurm.cpus_per_tasks'; did you mean 'cpus_per_task'"),
    ('[parameters]\n"forcing.speed_ratio" = [1.0]\n[slurm]\ncpus = 4\n',
     r"unknown key 'slurm.cpus'; allowed: partition, time, cpus_per_task"),
    ('[parameters]\n"forcing.speed_ratio" = [1.0]\n[slurm]\ntime = "2 hours"\n',
     r"slurm.time = '2 hours'"),
    ('[parameters]\n"forcing.speed_ratio" = [0.3, 0.3]\n', r"points 0 and 1 .* same scene"),
])
def test_bad_sweep_files_name_the_key_and_the_allowed_values(tmp_path, scene, body, message):
    with pytest.raises(SceneError, match=message):
        load_sweep(write_sweep(tmp_path, scene, body))


def test_an_impossible_point_fails_the_sweep_before_anything_runs(tmp_path, scene, capsys):
    body = ('[parameters]\n"forcing.speed_ratio" = [0.1, 0.3]\n'
            '"solid.viscosity" = [1.0, -2.0]\n[run]\ncommand = "validate"\n')
    path = write_sweep(tmp_path, scene, body)
    with pytest.raises(SceneError) as err:
        load_sweep(path)
    # point 1 = (0.1, -2.0): the first with the bad viscosity; the schema's range is named
    assert "sweep point 1 (forcing.speed_ratio=0.1, solid.viscosity=-2.0)" in str(err.value)
    assert "solid.viscosity = -2 Pa s is out of range: allowed (0, inf)" in str(err.value)
    assert main(["run", str(path), "--directory", str(tmp_path / "out")]) == 2
    assert "sweep point 1" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing was written, nothing ran


def test_run_ids_are_unique_stable_and_follow_the_physics(tmp_path, scene):
    body = '[parameters]\n"forcing.speed_ratio" = [0.1, 0.3, 1.0]\n"solid.viscosity" = [1.0, 3.0]\n'
    path = write_sweep(tmp_path, scene, body)
    ids = [p.run_id for p in load_sweep(path).points]
    assert len(set(ids)) == 6 and all(i.startswith("sweeptest-") for i in ids)
    assert ids == [p.run_id for p in load_sweep(path, out=tmp_path / "elsewhere").points]
    changed = write_sweep(tmp_path, scene, "[base]\ntime.dt_over_tau = 0.01\n" + body, name="t")
    assert not set(ids) & {p.run_id for p in load_sweep(changed).points}
    # output-only settings do not change the physics, so they keep the run_ids
    same = write_sweep(tmp_path, scene, "[base]\noutput.fields_every = 3\n" + body, name="u")
    assert ids == [p.run_id for p in load_sweep(same).points]


def test_slurm_array_script(tmp_path, scene):
    body = ('[parameters]\n"forcing.speed_ratio" = [0.1, 0.3, 1.0]\n'
            '[slurm]\npartition = "compute"\ntime = "04:00:00"\ncpus_per_task = 2\nmem = 4000\n'
            'max_concurrent = 2\nextra = ["--constraint=avx2", "#SBATCH --exclusive"]\n'
            'setup = ["module load mpich"]\n[run]\nranks = 4\n')
    sweep = load_sweep(write_sweep(tmp_path, scene, body), overrides=["time.dt_over_tau=0.01"],
                       out=tmp_path / "out")
    text = array_script(sweep, python="/opt/py/bin/python", workdir=tmp_path)
    lines = text.splitlines()
    assert lines[0] == "#!/bin/bash"
    for expected in ("#SBATCH --array=0-2%2", "#SBATCH --job-name=s", "#SBATCH --ntasks=4",
                     f"#SBATCH --output={sweep.root}/logs/slurm_%A_%a.out",
                     f"#SBATCH --chdir={tmp_path.resolve()}", "#SBATCH --partition=compute",
                     "#SBATCH --time=04:00:00", "#SBATCH --cpus-per-task=2",
                     "#SBATCH --mem=4000M", "#SBATCH --constraint=avx2", "#SBATCH --exclusive",
                     "module load mpich"):
        assert expected in lines, expected
    assert lines[-1] == (f"exec /opt/py/bin/python -m soft_wetting.sweep task {sweep.path} "
                         f"--directory {sweep.root.parent} --set time.dt_over_tau=0.01 "
                         '--index "${SLURM_ARRAY_TASK_ID}"')
    # sbatch reads #SBATCH lines only before the first command
    first_command = next(i for i, ln in enumerate(lines) if ln and not ln.startswith("#"))
    assert all(not ln.startswith("#SBATCH") for ln in lines[first_command:])
    assert "#SBATCH --array=0,2%2" in array_script(sweep, [0, 2]).splitlines()


def test_array_ranges_and_point_lists():
    assert array_ranges([0, 1, 2, 5, 7, 8]) == "0-2,5,7-8"
    assert array_ranges([3]) == "3"
    assert parse_indices("0,2,4-6", 8) == [0, 2, 4, 5, 6]
    with pytest.raises(SceneError, match="point 9 does not exist: allowed 0 to 7"):
        parse_indices("9", 8)


def test_submit_dry_run_writes_the_script_and_the_manifest(tmp_path, repo_root, capsys):
    tiny = repo_root / "demos" / "sweeps" / "tiny.toml"
    assert main(["submit", str(tiny), "--directory", str(tmp_path), "--dry-run"]) == 0
    script = (tmp_path / "tiny" / "slurm_array.sh").read_text()
    assert "#SBATCH --array=0-2\n" in script and "task" in script
    manifest = json.loads((tmp_path / "tiny" / "sweep.json").read_text())
    assert [p["index"] for p in manifest["points"]] == [0, 1, 2]


def test_local_run_of_tiny_then_status_and_collect(tmp_path, repo_root, capsys):
    tiny = str(repo_root / "demos" / "sweeps" / "tiny.toml")
    out = ["--directory", str(tmp_path)]
    assert main(["expand", tiny, *out]) == 0
    assert "demo-" in capsys.readouterr().out
    assert main(["status", tiny, *out]) == 0
    assert "3 pending of 3 points" in capsys.readouterr().out
    assert main(["run", tiny, *out, "--jobs", "3"]) == 0
    assert ("3 done, 0 stopped, 0 skipped, 0 busy, 0 cancelled, 0 interrupted, 0 failed"
            in capsys.readouterr().out)
    root = tmp_path / "tiny"
    for i in range(3):
        log = (root / "logs" / f"point_{i}.log").read_text()
        assert "is valid" in log  # the validate subprocess ran and said so
    assert main(["status", tiny, *out]) == 0
    table = capsys.readouterr().out
    assert [ln.split()[3] for ln in table.splitlines()[1:4]] == ["done"] * 3
    assert "3 done of 3 points" in table
    assert main(["run", tiny, *out]) == 0  # done points are skipped, not run again
    assert "0 done, 0 stopped, 3 skipped" in capsys.readouterr().out
    csv_path = tmp_path / "table.csv"
    assert main(["collect", tiny, *out, "--out", str(csv_path)]) == 0
    rows = list(csv.DictReader(csv_path.open()))
    assert [float(r["forcing.speed_ratio"]) for r in rows] == [0.1, 0.3, 1.0]
    assert {r["state"] for r in rows} == {"done"} and {r["task_exit_code"] for r in rows} == {"0"}


def test_task_takes_its_index_from_slurm(tmp_path, repo_root, monkeypatch, capsys):
    tiny = str(repo_root / "demos" / "sweeps" / "tiny.toml")
    monkeypatch.delenv("SLURM_ARRAY_TASK_ID", raising=False)
    assert main(["task", tiny, "--directory", str(tmp_path)]) == 2
    assert "give --index" in capsys.readouterr().err
    monkeypatch.setenv("SLURM_ARRAY_TASK_ID", "2")
    assert main(["task", tiny, "--directory", str(tmp_path)]) == 0
    assert "point 2 (forcing.speed_ratio=1.0) done" in capsys.readouterr().out
    record = json.loads((tmp_path / "tiny" / "tasks" / "2.json").read_text())
    assert record["exit_code"] == 0 and not (tmp_path / "tiny" / "tasks" / "0.json").exists()


def test_task_refuses_a_sweep_edited_after_expand(tmp_path, scene, capsys):
    path = write_sweep(tmp_path, scene, '[parameters]\n"forcing.speed_ratio" = [0.1, 0.3]\n'
                       '[run]\ncommand = "validate"\n')
    out = ["--directory", str(tmp_path / "out")]
    assert main(["expand", str(path), *out]) == 0
    path.write_text(path.read_text().replace("[0.1, 0.3]", "[0.2, 0.3]"))
    assert main(["task", str(path), *out, "--index", "1"]) == 2
    assert "points [0] differ" in capsys.readouterr().err


def test_one_failing_point_does_not_stop_the_others(tmp_path, scene, fake_python):
    exe, args = fake_python
    body = '[parameters]\n"forcing.speed_ratio" = [0.1, 0.3, 1.0]\n'
    path = write_sweep(tmp_path, scene, body + '[run]\ncommand = "validate"\n')
    sweep = load_sweep(path, out=tmp_path / "out")
    outcomes = run_points(sweep, [0, 1, 2], jobs=2, python=str(exe))
    assert [(o.result, o.exit_code) for o in outcomes] == [("done", 0), ("failed", 7),
                                                           ("done", 0)]
    assert len(args.read_text().splitlines()) == 3
    state = point_state(sweep, sweep.points[1])
    assert (state.state, state.detail) == ("failed", "exit 7: error: disk full")  # the cause
    # command = run: exit 0 without a summary.json is not done either
    run_sweep = load_sweep(write_sweep(tmp_path, scene, body, name="r"), out=tmp_path / "out")
    outcome = execute_point(run_sweep, run_sweep.points[0], python=str(exe))
    assert (outcome.result, outcome.exit_code) == ("failed", 0)
    assert outcome.message == "exit 0 but no summary.json"


def _fake_run(sweep, point, summary=None, checkpoint=None, stop=False):
    run_dir = sweep.run_dir(point)
    (run_dir / "checkpoint").mkdir(parents=True)
    (run_dir / "log.txt").write_text("a log\n")
    if summary is not None:
        (run_dir / "summary.json").write_text(json.dumps(summary))
    if checkpoint is not None:
        (run_dir / "checkpoint" / "latest.json").write_text(json.dumps(checkpoint))
    if stop:
        (run_dir / "STOP").write_text("")


def test_restart_skip_and_refusal_decisions(tmp_path, scene, fake_python):
    exe, args = fake_python
    body = '[parameters]\n"forcing.speed_ratio" = [0.1, 0.2, 0.4, 0.5, 0.6, 0.7]\n'
    sweep = load_sweep(write_sweep(tmp_path, scene, body), out=tmp_path / "out")
    p = sweep.points
    _fake_run(sweep, p[0], summary={"status": "end_time", "steps": 10, "final": {"x": 1.5}})
    _fake_run(sweep, p[1], checkpoint={"step": 5, "ranks": 1})  # killed mid-run
    _fake_run(sweep, p[2], summary={"status": "wall_time_limit", "t_over_tau": 0.4},
              checkpoint={"step": 8, "ranks": 1})
    _fake_run(sweep, p[3], checkpoint={"step": 5, "ranks": 1}, stop=True)
    _fake_run(sweep, p[4], checkpoint={"step": 5, "ranks": 2})
    states = [point_state(sweep, q).state for q in p]
    assert states == ["done", "interrupted", "stopped", "interrupted", "interrupted", "pending"]
    decisions = [decide(sweep, q) for q in p]
    assert [(d.action, d.restart) for d in decisions] == [
        ("skip", False), ("run", True), ("run", True), ("refuse", False), ("refuse", False),
        ("run", False)]
    assert "STOP" in decisions[3].message and "2 ranks" in decisions[4].message
    assert (decide(sweep, p[0], force=True).action, decide(sweep, p[1], force=True).restart) == (
        "run", False)
    # the real command line: --restart for the interrupted point, not for a fresh one
    assert execute_point(sweep, p[1], python=str(exe)).restarted
    assert not execute_point(sweep, p[5], python=str(exe)).restarted
    called = args.read_text().splitlines()
    assert called[0].endswith("--restart") and not called[1].endswith("--restart")
    assert f"--out {sweep.runs_dir}" in called[0] and called[0].startswith("-m soft_wetting run")


def test_status_sees_a_held_lock_and_collect_flattens_the_summary(tmp_path, scene, capsys,
                                                                  monkeypatch):
    monkeypatch.setattr("soft_wetting.sweep.state.LOCK_WAIT_S", 0.1)
    body = '[parameters]\n"forcing.speed_ratio" = [0.1, 0.2]\n[run]\nreport = ["final.x"]\n'
    path = write_sweep(tmp_path, scene, body)
    sweep = load_sweep(path, out=tmp_path / "out")
    _fake_run(sweep, sweep.points[0], summary={"status": "end_time", "final": {"x": 1.5},
                                               "list": [1, 2]})
    write_manifest(sweep)
    with PointLock(sweep.tasks_dir / "1.lock"):
        assert point_state(sweep, sweep.points[1]).state == "running"
        # a second task on the same point backs off instead of running it twice
        assert execute_point(sweep, sweep.points[1]).result == "busy"
    assert point_state(sweep, sweep.points[1]).state == "pending"  # released
    out = ["--directory", str(tmp_path / "out")]
    assert main(["status", str(path), *out]) == 0
    assert "final.x" in capsys.readouterr().out
    assert main(["collect", str(path), *out]) == 0
    rows = list(csv.DictReader((sweep.root / "results.csv").open()))
    assert rows[0]["final.x"] == "1.5" and rows[0]["status"] == "end_time"
    assert rows[1]["final.x"] == "" and "list" not in rows[0]  # lists are not scalars
    assert os.path.exists(sweep.manifest_path)


def test_collect_keeps_the_done_rows_of_purged_runs(tmp_path, scene, capsys):
    """`collect --keep CSV`: a point whose run directory is gone takes the earlier CSV's done row
    (same run_id); a point that ran here, or a row of another run_id, does not."""
    body = '[parameters]\n"forcing.speed_ratio" = [0.1, 0.2, 0.4]\n'
    path = write_sweep(tmp_path, scene, body)
    sweep = load_sweep(path, out=tmp_path / "out")
    p = sweep.points
    _fake_run(sweep, p[0], summary={"status": "end_time", "steps": 10, "regime":
                                    {"regime": "steady"}})
    out = ["--directory", str(tmp_path / "out")]
    first = tmp_path / "first.csv"
    assert main(["collect", str(path), *out, "--out", str(first)]) == 0
    shutil.rmtree(sweep.run_dir(p[0]))  # scratch purged
    _fake_run(sweep, p[1], summary={"status": "end_time", "steps": 7})
    assert main(["collect", str(path), *out, "--keep", str(first)]) == 0
    assert "1 of them kept" in capsys.readouterr().out
    rows = list(csv.DictReader((sweep.root / "results.csv").open()))
    assert [r["state"] for r in rows] == ["done", "done", "pending"]
    assert [r["source"] for r in rows] == [str(first), "run", "run"]
    assert rows[0]["steps"] == "10" and rows[0]["regime"] == "steady"
    assert rows[1]["steps"] == "7"
    assert main(["collect", str(path), *out, "--keep", str(tmp_path / "none.csv")]) == 2
    assert "--keep" in capsys.readouterr().err


def test_linked_keys_take_their_values_together(tmp_path, scene):
    body = ('[parameters]\n"fluid.surface_tension, solid.surface_tension" = [0.02, [0.03, 0.04]]\n'
            '"forcing.speed_ratio" = [0.1, 1.0]\n')
    sweep = load_sweep(write_sweep(tmp_path, scene, body))
    got = [(p.scene.fluid.surface_tension, p.scene.solid.surface_tension,
            p.scene.forcing.speed_ratio) for p in sweep.points]
    assert got == [(0.02, 0.02, 0.1), (0.02, 0.02, 1.0), (0.03, 0.04, 0.1), (0.03, 0.04, 1.0)]
    assert list(sweep.points[2].parameters) == ["fluid.surface_tension", "solid.surface_tension",
                                                "forcing.speed_ratio"]
    with pytest.raises(SceneError, match=r"linked keys take one value each \(2\)"):
        load_sweep(write_sweep(tmp_path, scene, body.replace("[0.03, 0.04]", "[0.03]")))
    twice = body.replace('"forcing.speed_ratio"', '"fluid.surface_tension"')
    with pytest.raises(SceneError, match="'fluid.surface_tension' is swept twice"):
        load_sweep(write_sweep(tmp_path, scene, twice))


@pytest.mark.parametrize("name, count", [("tiny", 3), ("phase_diagram", 21),
                                         ("phase_diagram_eta_s", 30),
                                         ("phase_diagram_gamma", 24)])
def test_demo_sweeps_expand(repo_root, name, count):
    sweep = load_sweep(repo_root / "demos" / "sweeps" / f"{name}.toml")
    assert len(sweep.points) == count
    # what a point's subprocess resolves from its --set arguments is the scene the sweep expects
    for point in sweep.points:
        args = sweep.set_arguments(point)
        scene = load_scene(sweep.scene_path, args[1::2])
        assert run_id_for(scene) == point.run_id, point.label()
    if name == "phase_diagram":  # α_s = γ_s/(G0 h_s) spans the rows; ε/ℓ stays the paper's
        from soft_wetting.config import derived_groups

        groups = [derived_groups(p.scene) for p in sweep.points[::7]]
        assert [round(g.alpha_s, 4) for g in groups] == [0.0127, 0.038, 0.114]
        assert all(abs(g.eps_over_ell - 0.125) < 1e-3 for g in groups)


@pytest.mark.parametrize("status, state", [
    ("end_time", "done"), ("steady", "done"), ("settled", "done"),
    ("wall_time_limit", "stopped"), ("stop_file", "stopped"), ("terminated", "interrupted"),
    ("stopped", "stopped"),
    ("failed", "failed"), ("diverged", "failed")])  # an unknown status is not taken as done
def test_summary_status_of_each_driver(tmp_path, scene, status, state):
    body = '[parameters]\n"forcing.speed_ratio" = [1.0]\n'
    sweep = load_sweep(write_sweep(tmp_path, scene, body), out=tmp_path / "out")
    _fake_run(sweep, sweep.points[0], summary={"status": status, "message": "why"})
    assert point_state(sweep, sweep.points[0]).state == state


def test_a_record_of_another_scene_at_the_same_index_is_ignored(tmp_path, scene):
    path = write_sweep(tmp_path, scene, '[parameters]\n"forcing.speed_ratio" = [0.1]\n')
    sweep = load_sweep(path, out=tmp_path / "out")
    sweep.tasks_dir.mkdir(parents=True)
    (sweep.tasks_dir / "0.json").write_text(json.dumps(
        {"index": 0, "run_id": "sweeptest-00000000", "state": "finished", "exit_code": 3}))
    assert point_state(sweep, sweep.points[0]).state == "pending"


def test_register_adds_the_sweep_command_to_a_main_parser(tmp_path, repo_root, capsys):
    from soft_wetting.sweep.cli import register

    parser = argparse.ArgumentParser(prog="soft-wetting")
    register(parser.add_subparsers(dest="command", required=True))
    tiny = str(repo_root / "demos" / "sweeps" / "tiny.toml")
    for sub in ("expand", "run", "task", "submit", "status", "collect"):
        assert parser.parse_args(["sweep", sub, tiny]).func.__name__ == f"cmd_{sub}"
    args = parser.parse_args(["sweep", "expand", tiny, "--directory", str(tmp_path)])
    assert args.func(args) == 0 and (tmp_path / "tiny" / "sweep.json").exists()


def test_sigterm_stops_the_running_points_and_starts_no_more(tmp_path, scene, monkeypatch):
    exe = tmp_path / "slow_python"
    exe.write_text("#!/bin/sh\nexec sleep 30\n")
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    body = '[parameters]\n"forcing.speed_ratio" = [0.1, 0.2, 0.4]\n[run]\ncommand = "validate"\n'
    sweep = load_sweep(write_sweep(tmp_path, scene, body), out=tmp_path / "out")
    before = signal.getsignal(signal.SIGTERM)
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGTERM))
    timer.start()
    started = time.monotonic()
    outcomes = run_points(sweep, [0, 1, 2], jobs=2, python=str(exe))
    timer.join()
    # the sleeps would take 30 s; the signal ends them after ~1 s (generous bound for a busy host)
    assert time.monotonic() - started < 15
    assert [(o.result, o.exit_code) for o in outcomes] == [
        ("interrupted", -signal.SIGTERM), ("interrupted", -signal.SIGTERM), ("cancelled", 0)]
    assert signal.getsignal(signal.SIGTERM) == before  # the handler is put back
    assert point_state(sweep, sweep.points[0]).detail == f"killed by signal {signal.SIGTERM}"


def test_set_given_to_expand_is_reused_by_status_and_run(tmp_path, scene, capsys):
    body = '[parameters]\n"forcing.speed_ratio" = [0.1, 0.3]\n[run]\ncommand = "validate"\n'
    path = str(write_sweep(tmp_path, scene, body))
    out = ["--directory", str(tmp_path / "out")]
    assert main(["expand", path, *out, "--set", "time.dt_over_tau=0.01"]) == 0
    expanded = [ln.split()[-1] for ln in capsys.readouterr().out.splitlines()[2:4]]
    assert main(["status", path, *out]) == 0  # no --set: the recorded one
    assert [ln.split()[2] for ln in capsys.readouterr().out.splitlines()[1:3]] == expanded
    plain = load_sweep(path, out=tmp_path / "out")
    assert not {p.run_id for p in plain.points} & set(expanded)  # --set did change them
    # a different --set is refused by run (its points are not the expanded ones)
    assert main(["run", path, *out, "--set", "time.dt_over_tau=0.04"]) == 2
    assert "lists other points" in capsys.readouterr().err


def test_the_cause_of_a_failure_is_the_last_error_line_of_its_log(tmp_path):
    from soft_wetting.sweep.state import last_error

    log = tmp_path / "point_0.log"
    long = "error: writing the checkpoint file " + "/d" * 200 + ": No space left on device (…)"
    log.write_text(f"step 1\nerror: an earlier one\n{long}\n[0]PETSC ERROR: noise\nstep 2\n")
    assert last_error(log) == "…No space left on device (…)"  # a long line: from the cause on
    log.write_text("step 1\nTraceback (most recent call last):\nOSError: boom\nstep 2\n")
    assert last_error(log) == "OSError: boom"
    assert last_error(tmp_path / "missing.log") == ""
