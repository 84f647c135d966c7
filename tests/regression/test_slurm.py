"""A real Slurm job array: start a one-node cluster (scripts/local_slurm.sh), submit tiny.toml
(command = "validate", so no solver runs), wait for every task, submit again and see every task
skip its done point; stop the cluster. Needs root (it may apt-get install slurm-wlm and munge)."""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from soft_wetting.sweep.spec import load_sweep
from soft_wetting.sweep.state import point_state

pytestmark = [pytest.mark.slow, pytest.mark.serial]

DEADLINE_S = 120  # per array: 3 tasks of ~3 s each on 2 cores, plus Slurm's scheduling ticks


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


@pytest.fixture
def slurm(tmp_path, repo_root):
    """A running one-node cluster; yields the environment that points sbatch/squeue at it."""
    if os.geteuid() != 0 and shutil.which("slurmctld") is None:
        pytest.skip("needs root to install and run slurm-wlm/munge")
    script = repo_root / "scripts" / "local_slurm.sh"
    env = {**os.environ, "SW_SLURM_DIR": str(tmp_path / "slurm"),
           "SW_SLURM_PORT": str(_free_port_pair())}
    try:
        started = subprocess.run(["bash", str(script), "start"], env=env, capture_output=True,
                                 text=True, timeout=600)
        assert started.returncode == 0, started.stderr
        conf = re.search(r"export SLURM_CONF=(\S+)", started.stdout).group(1)
        yield {**env, "SLURM_CONF": conf}
    finally:
        stopped = subprocess.run(["bash", str(script), "stop"], env=env, capture_output=True,
                                 text=True, timeout=60)
        assert stopped.returncode == 0, stopped.stderr


def _submit(tiny: Path, out: Path, env: dict) -> str:
    done = subprocess.run([sys.executable, "-m", "soft_wetting.sweep", "submit", str(tiny),
                           "--directory", str(out)], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    return re.search(r"submitted job (\d+)", done.stdout).group(1)


def _wait_for(job: str, env: dict) -> float:
    """Seconds until the job has left the queue (squeue shows none of its tasks)."""
    start = time.monotonic()
    while time.monotonic() - start < DEADLINE_S:
        queue = subprocess.run(["squeue", "-h", "-j", job, "-o", "%i %T"], env=env,
                               capture_output=True, text=True, timeout=20)
        if queue.returncode == 0 and not queue.stdout.strip():
            return time.monotonic() - start
        time.sleep(1.0)
    pytest.fail(f"job {job} still queued after {DEADLINE_S} s")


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
