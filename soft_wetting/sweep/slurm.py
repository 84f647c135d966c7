"""The Slurm side of a sweep: the job-array script and its submission.

Array task i runs `python -m soft_wetting.sweep task SWEEP --index $SLURM_ARRAY_TASK_ID`, which is
the same code path as a local `sweep run` of that point (skip when done, `--restart` from a
checkpoint). Every path in the script is absolute, so the job can start from any folder.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

from soft_wetting.errors import SoftWettingError
from soft_wetting.io.rundir import atomic_write_text
from soft_wetting.sweep.spec import Sweep

SBATCH_TIMEOUT_S = 60


class SlurmError(SoftWettingError):
    """sbatch is missing, timed out or refused the job."""


def array_ranges(indices: list[int]) -> str:
    """[0, 1, 2, 5, 7, 8] → '0-2,5,7-8' (Slurm's --array syntax)."""
    parts: list[str] = []
    ordered = sorted(set(indices))
    i = 0
    while i < len(ordered):
        j = i
        while j + 1 < len(ordered) and ordered[j + 1] == ordered[j] + 1:
            j += 1
        parts.append(str(ordered[i]) if i == j else f"{ordered[i]}-{ordered[j]}")
        i = j + 1
    return ",".join(parts)


def task_command(sweep: Sweep, python: str | None = None) -> list[str]:
    """What one array task runs (the index comes from $SLURM_ARRAY_TASK_ID)."""
    cmd = [python or sys.executable, "-m", "soft_wetting.sweep", "task", str(sweep.path),
           "--directory", str(sweep.root.parent)]
    for item in sweep.overrides:
        cmd += ["--set", item]
    return cmd


def array_script(sweep: Sweep, indices: list[int] | None = None, python: str | None = None,
                 workdir: str | Path | None = None) -> str:
    """The sbatch script for the points `indices` (default: all)."""
    indices = list(range(len(sweep.points))) if indices is None else indices
    opts = sweep.slurm
    array = array_ranges(indices)
    if opts.max_concurrent is not None:
        array += f"%{opts.max_concurrent}"
    ntasks = opts.ntasks if opts.ntasks is not None else sweep.run.ranks
    lines = [
        "#!/bin/bash",
        f"#SBATCH --job-name={sweep.name}",
        f"#SBATCH --array={array}",
        f"#SBATCH --output={sweep.logs_dir}/slurm_%A_%a.out",
        f"#SBATCH --chdir={Path(workdir or os.getcwd()).resolve()}",
        f"#SBATCH --ntasks={ntasks}",
    ]
    for key, flag in (("cpus_per_task", "cpus-per-task"), ("partition", "partition"),
                      ("time", "time"), ("mem", "mem"), ("account", "account"), ("qos", "qos")):
        value = getattr(opts, key)
        if value is not None:
            lines.append(f"#SBATCH --{flag}={value}")
    lines += list(opts.extra)
    lines += [
        f"# soft-wetting sweep '{sweep.name}': {len(sweep.points)} points from {sweep.path}",
        f"# written {time.strftime('%Y-%m-%d %H:%M:%S')}; point i's run directory is listed in "
        f"{sweep.manifest_path}",
        "set -eo pipefail",
        *opts.setup,
        'echo "sweep task ${SLURM_ARRAY_TASK_ID} (job ${SLURM_ARRAY_JOB_ID}) on $(hostname)"',
        "exec " + shlex.join(task_command(sweep, python))
        + ' --index "${SLURM_ARRAY_TASK_ID}"',
    ]
    return "\n".join(lines) + "\n"


def write_script(sweep: Sweep, indices: list[int] | None = None) -> Path:
    path = sweep.root / "slurm_array.sh"
    atomic_write_text(path, array_script(sweep, indices))
    path.chmod(0o755)
    sweep.logs_dir.mkdir(parents=True, exist_ok=True)
    return path


def submit(script: Path, timeout: float = SBATCH_TIMEOUT_S, options: tuple[str, ...] = ()) -> str:
    """`sbatch --parsable [OPTIONS] SCRIPT`; returns the job id. Options on the command line
    replace the script's #SBATCH lines (`sweep submit` gives each group of points its
    `--array` and `--time`)."""
    try:
        done = subprocess.run(["sbatch", "--parsable", *options, str(script)], capture_output=True,
                              text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except FileNotFoundError:
        raise SlurmError("sbatch is not on PATH: run on a Slurm login node, or start the local "
                         "test cluster with scripts/local_slurm.sh start") from None
    except subprocess.TimeoutExpired:
        raise SlurmError(f"sbatch did not answer within {timeout:g} s (is slurmctld up? "
                         "SLURM_CONF set?)") from None
    if done.returncode != 0:
        raise SlurmError(f"sbatch refused {script}: {done.stderr.strip() or done.stdout.strip()}")
    match = re.match(r"\s*(\d+)", done.stdout)
    if not match:
        raise SlurmError(f"sbatch printed no job id: {done.stdout.strip()!r}")
    return match.group(1)
