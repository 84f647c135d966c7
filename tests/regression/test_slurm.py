"""Sweeps on a real Slurm: one one-node cluster (scripts/local_slurm.sh) for the whole file.

First tiny.toml (command = "validate": no solver) as an array, submitted twice (the second time
every task skips its done point). Then the faults of docs/sweeps.md "Faults", each on points that
really run: the solid-only demo scene on a coarse mesh, 0.25 τ steps, a checkpoint after every
step (seconds per point, most of it Python's start). Each ends with every finished point intact
and every unfinished one continued by `sweep submit --resume` from its checkpoint. Needs root
(local_slurm.sh may apt-get install slurm-wlm and munge); where the cluster cannot be started the
tests are skipped with the reason, which is also printed (CI shows it).
"""

from __future__ import annotations

import csv
import getpass
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest

from soft_wetting.sweep.spec import load_sweep
from soft_wetting.sweep.state import is_locked, lock_path, point_state

pytestmark = [pytest.mark.serial]

DEADLINE_S = 120  # per array: a few tasks of ~10 s each on 2 cores, plus Slurm's scheduling ticks
NODE = "localhost"
STEPS = 80  # steps of a fault point: seconds of stepping, to be hit in the middle
SOLID = """scene = "{scene}"
name = "{name}"

[base]
geometry.wall_thickness = 2.5e-4
geometry.length = 3.0e-3
mesh.contact_line_size_over_ell = 0.4
mesh.bulk_size_over_ell = 4.0
time.dt_over_tau = 0.25
time.end_time_over_tau = {end}
time.stop_rule = "end_time"
output.fields_every = 0
output.figures = false
output.checkpoint_every = 1

[parameters]
"forcing.speed_ratio" = {speeds}

[slurm]
time = "00:10:00"

[run]
command = "run"
ranks = 1
"""


def _free_port_pair() -> int:
    for port in range(6917, 7017, 2):
        try:
            for p in (port, port + 1):
                with socket.socket() as s:
                    s.bind(("", p))
        except OSError:
            continue
        return port
    pytest.fail("no free pair of ports in 6917-7016 for slurmctld/slurmd")


def _skip(reason: str):
    print(f"test_slurm.py skipped: {reason}", file=sys.stderr)  # -s or the captured-output report
    pytest.skip(reason)


@pytest.fixture(scope="module")
def slurm(tmp_path_factory, repo_root):
    """A running one-node cluster; yields the environment that points sbatch/squeue at it."""
    if os.geteuid() != 0 and shutil.which("slurmctld") is None:
        _skip("Slurm could not be started: not root, and slurm-wlm is not installed")
    # otherwise local_slurm.sh says why it cannot (no apt-get, apt-get failed, a daemon failed)
    script = repo_root / "scripts" / "local_slurm.sh"
    env = {**os.environ, "SW_SLURM_DIR": str(tmp_path_factory.mktemp("slurm")),
           "SW_SLURM_PORT": str(_free_port_pair())}
    env.pop("SOFT_WETTING_TEST_CHECKPOINT_PAUSE", None)
    try:
        started = subprocess.run(["bash", str(script), "start"], env=env, capture_output=True,
                                 text=True, timeout=600)
        if started.returncode != 0:
            lines = started.stderr.strip().splitlines() or ["(no message)"]
            _skip(f"Slurm could not be started: {lines[-1]}")
        conf = re.search(r"export SLURM_CONF=(\S+)", started.stdout).group(1)
        yield {**env, "SLURM_CONF": conf}
    finally:
        stopped = subprocess.run(["bash", str(script), "stop"], env=env, capture_output=True,
                                 text=True, timeout=60)
        assert stopped.returncode == 0, stopped.stderr


def _sweep_cli(*args, env: dict, check: bool = True) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, "-m", "soft_wetting.sweep", *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=120)
    if check:
        assert done.returncode == 0, done.stderr
    return done


def _submit(path: Path, out: Path, env: dict, *extra: str) -> str:
    done = _sweep_cli("submit", path, "--directory", out, *extra, env=env)
    return re.search(r"submitted job (\d+)", done.stdout).group(1)


def _cluster_report(env: dict) -> str:
    """The queue with its reasons, the node and the end of slurmctld's log: what a timed-out
    wait prints, so that a failure in CI says what Slurm was doing."""
    def run(*command: str) -> str:
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=20)
        return (done.stdout + done.stderr).strip()
    log = Path(env["SW_SLURM_DIR"]) / "slurmctld.log"
    tail = log.read_text().splitlines()[-15:] if log.exists() else ["(no slurmctld.log)"]
    return "\n".join([run("squeue", "-o", "%i %T %r"), run("sinfo", "-N", "-o", "%N %T %E"),
                      *tail])


def _wait_for(job: str, env: dict) -> float:
    """Seconds until the job has left the queue (squeue shows none of its tasks)."""
    start = time.monotonic()
    while time.monotonic() - start < DEADLINE_S:
        queue = subprocess.run(["squeue", "-h", "-j", job, "-o", "%i %T"], env=env,
                               capture_output=True, text=True, timeout=20)
        if queue.returncode == 0 and not queue.stdout.strip():
            return time.monotonic() - start
        time.sleep(0.5)
    pytest.fail(f"job {job} still queued after {DEADLINE_S} s:\n{_cluster_report(env)}")


def _until(condition, what: str, timeout: float = DEADLINE_S, env: dict | None = None):
    start = time.monotonic()
    while time.monotonic() - start < timeout:
        value = condition()
        if value:
            return value
        time.sleep(0.2)
    report = f":\n{_cluster_report(env)}" if env else ""
    pytest.fail(f"not within {timeout} s: {what}{report}")


@pytest.fixture(autouse=True)
def _an_empty_idle_cluster(slurm):
    """Each test ends with its jobs cancelled and the node back in service, so that one
    failure does not leave the next tests a drained node or a busy queue."""
    yield
    subprocess.run(["scancel", "--user", getpass.getuser()], env=slurm, capture_output=True,
                   timeout=20)
    _until(lambda: not subprocess.run(["squeue", "-h"], env=slurm, capture_output=True,
                                      text=True, timeout=20).stdout.strip(),
           "an empty queue after the test", env=slurm)
    _until(_no_job_step_on_the_node, "the node's job steps gone after the test", env=slurm)
    if _node_state(slurm) not in ("idle", "mixed", "allocated"):
        _scontrol("update", f"nodename={NODE}", "state=resume", env=slurm, check=False)
        _until(lambda: _node_state(slurm) == "idle", "the node back after the test", env=slurm)


def _solid_sweep(tmp_path: Path, repo_root: Path, speeds=(0.5,), steps: int = STEPS,
                 name: str = "faults", out: Path | None = None):
    path = tmp_path / f"{name}_{len(list(tmp_path.glob('*.toml')))}.toml"
    path.write_text(SOLID.format(scene=repo_root / "demos" / "scenes" /
                                 "solid_moving_traction.toml", name=name, end=steps * 0.25,
                                 speeds=list(speeds)))
    out = out or tmp_path / "out"
    return path, out, load_sweep(path, out=out)


def _status(path: Path, out: Path, env: dict) -> dict[int, str]:
    """`sweep status`: each point's state and detail, as printed."""
    done = _sweep_cli("status", path, "--directory", out, env=env)
    states = {}
    for line in done.stdout.splitlines():
        found = re.match(r"\s*(\d+)\s.*?\s(pending|running|done|stopped|interrupted|failed)\b"
                         r"\s*(.*)$", line)
        if found:
            states[int(found.group(1))] = f"{found.group(2)} {found.group(3)}".strip()
    return states


def _assert_intact(sweep, point, steps: int = STEPS) -> None:
    """Done, with the summary of a whole run, one metrics row per step and a readable last
    checkpoint at the last step."""
    state = point_state(sweep, point)
    assert state.state == "done", state.detail
    assert state.summary["steps"] == steps and state.summary["status"] == "end_time"
    run_dir = sweep.run_dir(point)
    rows = list(csv.DictReader(open(run_dir / "metrics.csv")))
    assert [int(r["step"]) for r in rows if int(r["step"]) > 0] == list(range(1, steps + 1))
    folder = run_dir / "checkpoint" / f"step_{steps:08d}"
    with h5py.File(folder / "rank_0.h5", "r") as fh:
        assert fh.attrs["step"] == steps


def _restarted_from(sweep, point) -> list[int]:
    log = (sweep.logs_dir / f"point_{point.index}.log").read_text()
    return [int(s) for s in re.findall(r"restart from step (\d+)", log)]


def test_tiny_sweep_as_a_slurm_array(slurm, tmp_path, repo_root):
    tiny = repo_root / "demos" / "sweeps" / "tiny.toml"
    out = tmp_path / "out"
    job = _submit(tiny, out, slurm)
    seconds = _wait_for(job, slurm)
    sweep = load_sweep(tiny, out=out)
    states = [point_state(sweep, p) for p in sweep.points]
    assert [s.state for s in states] == ["done"] * 3, [s.detail for s in states]
    for i, st in enumerate(states):
        assert st.record["slurm_job"] == f"{job}_{i}"  # each point ran in its own array task
        assert st.record["exit_code"] == 0
        log = (sweep.logs_dir / f"slurm_{job}_{i}.out").read_text()
        assert f"point {i} " in log and " done after " in log
    print(f"array of 3 validate tasks left the queue after {seconds:.1f} s")

    again = _submit(tiny, out, slurm)  # restart safety: done points are skipped
    _wait_for(again, slurm)
    for i in range(3):
        log = (sweep.logs_dir / f"slurm_{again}_{i}.out").read_text()
        assert f"point {i} " in log and " skipped" in log
    resumed = _sweep_cli("submit", tiny, "--directory", out, "--resume", env=slurm)
    assert "3 done and 0 running points left out, 0 to submit" in resumed.stdout
    assert "submitted job" not in resumed.stdout


def _read_latest(sweep, point) -> int:
    """The step of the point's checkpoint/latest.json, -1 if there is none yet."""
    try:
        return int(json.loads((sweep.run_dir(point) / "checkpoint" / "latest.json")
                              .read_text())["step"])
    except (OSError, ValueError, KeyError):
        return -1


def _resume(path: Path, out: Path, env: dict) -> str:
    done = _sweep_cli("submit", path, "--directory", out, "--resume", env=env)
    return re.search(r"submitted job (\d+)", done.stdout).group(1)


def test_a_task_cancelled_in_the_middle_of_a_run_resumes_from_its_checkpoint(
        slurm, tmp_path, repo_root):
    path, out, sweep = _solid_sweep(tmp_path, repo_root)
    point = sweep.points[0]
    job = _submit(path, out, slurm)
    _until(lambda: _read_latest(sweep, point) >= 3, "a checkpoint at step 3")
    subprocess.run(["scancel", job], env=slurm, check=True, timeout=20)
    _wait_for(job, slurm)
    at = _read_latest(sweep, point)
    assert 3 <= at < STEPS  # SIGTERM: the run ends after its step, with a checkpoint
    state = _status(path, out, slurm)[0]
    assert state.startswith("interrupted terminated") and f"checkpoint at step {at}" in state
    _wait_for(_resume(path, out, slurm), slurm)
    assert _restarted_from(sweep, point) == [at]  # from the checkpoint, not from step 0
    _assert_intact(sweep, point)
    assert _status(path, out, slurm)[0].startswith("done")


PAUSE_AT = 5  # the checkpoint write that is killed


def test_a_task_killed_in_the_middle_of_a_checkpoint_write_resumes_from_the_previous_one(
        slurm, tmp_path, repo_root):
    path, out, sweep = _solid_sweep(tmp_path, repo_root)
    point = sweep.points[0]
    paused = {**slurm, "SOFT_WETTING_TEST_CHECKPOINT_PAUSE": f"{PAUSE_AT}:60"}
    job = _submit(path, out, paused)
    tmp = sweep.run_dir(point) / "checkpoint" / f"step_{PAUSE_AT:08d}" / ".rank_0.h5.tmp"
    _until(tmp.exists, f"the paused write of {tmp}")
    os.kill(_run_pid(sweep, point), signal.SIGKILL)  # the run only: its task records the death
    _wait_for(job, slurm)
    assert _read_latest(sweep, point) == PAUSE_AT - 1  # latest.json still names the previous one
    previous = sweep.run_dir(point) / "checkpoint" / f"step_{PAUSE_AT - 1:08d}" / "rank_0.h5"
    with h5py.File(previous, "r") as fh:
        assert fh.attrs["step"] == PAUSE_AT - 1
    state = _status(path, out, slurm)[0]
    assert state.startswith("interrupted killed by signal 9"), state
    assert state.endswith(f"checkpoint at step {PAUSE_AT - 1}"), state
    _wait_for(_resume(path, out, slurm), slurm)  # without the pause
    assert _restarted_from(sweep, point) == [PAUSE_AT - 1]
    _assert_intact(sweep, point)


def _run_pid(sweep, point) -> int:
    """The pid of the point's `soft_wetting run` process (the child of its sweep task)."""
    task = json.loads((sweep.tasks_dir / f"{point.index}.json").read_text())["pid"]
    children = Path(f"/proc/{task}/task/{task}/children").read_text().split()
    assert len(children) == 1, children
    return int(children[0])


def _scontrol(*args: str, env: dict, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["scontrol", *args], env=env, capture_output=True, text=True,
                          timeout=20, check=check)


def _no_job_step_on_the_node() -> bool:
    """No slurmstepd runs: the one-node cluster's jobs have all left the node."""
    return subprocess.run(["pgrep", "-x", "slurmstepd"], capture_output=True).returncode == 1


def _node_state(env: dict) -> str:
    return subprocess.run(["sinfo", "-h", "-n", NODE, "-o", "%T"], env=env, capture_output=True,
                          text=True, timeout=20).stdout.strip()


def test_a_node_taken_down_and_brought_back_loses_no_point(slurm, tmp_path, repo_root):
    path, out, sweep = _solid_sweep(tmp_path, repo_root)
    point = sweep.points[0]
    job = _submit(path, out, slurm)
    _until(lambda: _read_latest(sweep, point) >= 3, "a checkpoint at step 3")
    _scontrol("update", f"nodename={NODE}", "state=down", "reason=test", env=slurm)
    try:
        _until(lambda: not is_locked(lock_path(sweep, point)), "the task ended by the node loss")
        at = _read_latest(sweep, point)
        state = _status(path, out, slurm)[0]
        assert state.startswith("interrupted") and f"checkpoint at step {at}" in state, state
    finally:  # ReturnToService=2 may have brought it back already: then resume is refused
        _scontrol("update", f"nodename={NODE}", "state=resume", env=slurm, check=False)
        _until(lambda: _node_state(slurm) in ("idle", "mixed", "allocated"), "the node back")
    # Slurm requeued the task, held by a BeginTime a couple of minutes ahead: start it now, but
    # only once the node's slurmstepd of the killed task has exited. Relaunched before, the
    # task's job id is still running there: slurmd refuses the "second copy" and slurmctld
    # drains the node (seen on a loaded machine, slurm 22.05). The BeginTime is what spares a
    # real cluster that race.
    _until(_no_job_step_on_the_node, "the killed task's slurmstepd gone", env=slurm)
    _until(lambda: subprocess.run(["squeue", "-h", "-j", job, "-o", "%i %T"], env=slurm,
                                  capture_output=True, text=True, timeout=20).stdout.split()
           == [f"{job}_0", "PENDING"], f"task {job}_0 requeued, pending", env=slurm)
    _scontrol("update", f"jobid={job}_0", "starttime=now", env=slurm)
    _wait_for(job, slurm)
    assert _restarted_from(sweep, point) == [at]
    _assert_intact(sweep, point)
    assert _sweep_cli("submit", path, "--directory", out, "--resume",
                      env=slurm).stdout.count("0 to submit") == 1


ATTEMPT = re.compile(r"^=== .* attempt \d+ on ", re.MULTILINE)


def test_two_submissions_into_one_folder_run_no_point_twice(slurm, tmp_path, repo_root):
    path, out, sweep = _solid_sweep(tmp_path, repo_root, speeds=(0.5, 0.4), steps=8)
    command = [sys.executable, "-m", "soft_wetting.sweep", "submit", str(path), "--directory",
               str(out)]
    procs = [subprocess.Popen(command, env=slurm, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    outputs = [proc.communicate(timeout=120) for proc in procs]
    assert [proc.returncode for proc in procs] == [0, 0], [e for _, e in outputs]
    jobs = [re.search(r"submitted job (\d+)", o).group(1) for o, _ in outputs]
    # while a point runs, another sweep file of the same name is refused in that folder
    _until(lambda: any(is_locked(lock_path(sweep, p)) for p in sweep.points), "a point running")
    other, _, _ = _solid_sweep(tmp_path, repo_root, speeds=(0.3,), steps=8, out=out)
    refused = _sweep_cli("submit", other, "--directory", out, env=slurm, check=False)
    assert refused.returncode == 2 and str(sweep.root) in refused.stderr, refused.stderr
    assert "another sweep" in refused.stderr
    for job in jobs:
        _wait_for(job, slurm)
    for p in sweep.points:
        log = (sweep.logs_dir / f"point_{p.index}.log").read_text()
        assert len(ATTEMPT.findall(log)) == 1  # run once: the other task found it busy or done
        _assert_intact(sweep, p, steps=8)
        outcomes = [(sweep.logs_dir / f"slurm_{job}_{p.index}.out").read_text() for job in jobs]
        assert sum(" done after " in o for o in outcomes) == 1, outcomes
        assert sum(" busy" in o or " skipped" in o for o in outcomes) == 1, outcomes


def _fill(folder: Path, leave: int) -> Path:
    """Fill the file system of `folder` but `leave` bytes."""
    filler = folder / "filler"
    for mode, chunk in (("wb", b"\0" * (1 << 20)), ("ab", b"\0" * 4096)):  # MB, then pages
        with open(filler, mode, buffering=0) as fh:
            try:
                while True:
                    fh.write(chunk)
            except OSError:  # the disk is full: what this helper is for
                pass
    os.truncate(filler, max(0, filler.stat().st_size - leave))
    return filler


def test_a_full_disk_fails_the_point_with_the_cause_and_keeps_the_others(
        slurm, tmp_path, repo_root):
    image, mount = tmp_path / "disk.img", tmp_path / "disk"
    mount.mkdir()
    made = subprocess.run(f"truncate -s 20M {image} && mkfs.ext4 -q -F {image} && "
                          f"mount -o loop {image} {mount}", shell=True, capture_output=True,
                          text=True, timeout=60)
    if made.returncode != 0:
        _skip(f"no loop-mounted file system: {made.stderr.strip().splitlines()[-1:]}")
    try:
        path, out, sweep = _solid_sweep(tmp_path, repo_root, speeds=(0.5, 0.4), steps=4,
                                        out=mount)
        first, second = sweep.points
        _wait_for(_submit(path, out, slurm, "--only", "0"), slurm)
        _assert_intact(sweep, first, steps=4)
        summary = (sweep.run_dir(first) / "summary.json").read_bytes()
        filler = _fill(mount, leave=64_000)  # less than one checkpoint of a point
        _wait_for(_submit(path, out, slurm, "--only", "1"), slurm)
        states = _status(path, out, slurm)
        assert states[0].startswith("done")
        assert states[1].startswith("failed") and "No space left on device" in states[1], states
        print(f"point 1 on the full disk: {states[1]}")
        _assert_intact(sweep, first, steps=4)
        assert (sweep.run_dir(first) / "summary.json").read_bytes() == summary
        filler.unlink()  # space again: the failed point is resumable
        _wait_for(_resume(path, out, slurm), slurm)
        _assert_intact(sweep, second, steps=4)
    finally:
        subprocess.run(["umount", str(mount)], capture_output=True, timeout=60)
