"""CI cannot hang and cannot hide a broken set-up.

- The project's pytest configuration (its per-test timeout method) frees a rank that is blocked
  inside an MPI call: a 2-rank run in which one rank waits in a barrier for a rank that never comes
  ends with a timeout failure within seconds instead of hanging until CI's own limit.
- `make setup` fails when `pip install` fails (it used to pipe pip through grep and `|| true`).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

BLOCKING_TEST = textwrap.dedent("""
    import time
    import soft_wetting._petsc  # noqa: F401
    from mpi4py import MPI


    def test_one_rank_blocks_in_mpi():
        comm = MPI.COMM_WORLD
        if comm.rank == 0:
            comm.barrier()  # waits for rank 1, which never comes
        else:
            time.sleep(600)
""")


def _blocked_run(tmp_path: Path, repo_root: Path, *extra: str) -> tuple[int | None, float, str]:
    (tmp_path / "test_block.py").write_text(BLOCKING_TEST)
    mpiexec = str(Path(sys.executable).with_name("mpiexec"))
    cmd = [mpiexec, "-n", "2", sys.executable, "-m", "mpi4py", "-m", "pytest",
           "-c", str(repo_root / "pyproject.toml"), "--rootdir", str(tmp_path),
           "-p", "no:cacheprovider", "-o", "timeout=4", *extra, "test_block.py"]
    started = time.perf_counter()
    try:
        done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=90)
        return done.returncode, time.perf_counter() - started, done.stdout + done.stderr
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"").decode() if isinstance(exc.stdout, bytes) else exc.stdout or ""
        return None, time.perf_counter() - started, out


@pytest.mark.serial
def test_the_timeout_frees_a_rank_blocked_in_mpi(tmp_path, repo_root):
    status, seconds, out = _blocked_run(tmp_path, repo_root)
    assert status is not None, "the 2-rank run hung: the per-test timeout did not free the rank"
    assert status != 0
    assert "Timeout" in out
    assert seconds < 60, f"took {seconds:.0f} s"


@pytest.mark.serial
def test_the_signal_method_would_hang(tmp_path, repo_root):
    """The control: with pytest-timeout's default method the blocked rank is never freed."""
    (tmp_path / "test_block.py").write_text(BLOCKING_TEST)
    mpiexec = str(Path(sys.executable).with_name("mpiexec"))
    cmd = [mpiexec, "-n", "2", sys.executable, "-m", "mpi4py", "-m", "pytest",
           "-c", str(repo_root / "pyproject.toml"), "--rootdir", str(tmp_path),
           "-p", "no:cacheprovider", "-o", "timeout=2", "-o", "timeout_method=signal",
           "test_block.py"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        with pytest.raises(subprocess.TimeoutExpired):
            proc.wait(timeout=20)
    finally:
        os.killpg(proc.pid, 9)
        proc.wait()


def _fake_venv(tmp_path: Path, pip_install_status: int) -> Path:
    """A venv whose python answers `-m pip install -e …` with the given status, all else 0."""
    venv = tmp_path / "venv"
    (venv / "bin").mkdir(parents=True)
    python = venv / "bin" / "python"
    python.write_text(textwrap.dedent(f"""\
        #!/usr/bin/env bash
        if [ "$1 $2 $3" = "-m pip install" ] && [[ " $* " == *" -e "* ]]; then
            echo "ERROR: Could not find a version that satisfies the requirement x" >&2
            exit {pip_install_status}
        fi
        exit 0
        """))
    python.chmod(0o755)
    return venv


@pytest.mark.serial
@pytest.mark.parametrize("pip_status", [1, 0])
def test_make_setup_fails_when_pip_install_fails(tmp_path, repo_root, pip_status):
    venv = _fake_venv(tmp_path, pip_status)
    done = subprocess.run(["make", "--no-print-directory", "-C", str(repo_root), "setup",
                           f"VENV={venv}"], capture_output=True, text=True, timeout=60)
    stamp = venv / ".installed"
    if pip_status:
        assert done.returncode != 0, done.stdout + done.stderr
        assert "pip install failed" in done.stderr
        assert "Could not find a version" in done.stderr  # pip's own words reach the user
        assert not stamp.exists()
    else:
        assert done.returncode == 0, done.stdout + done.stderr
        assert stamp.exists()
