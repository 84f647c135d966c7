"""A scene run in a child process (under mpiexec when it has several ranks).

The sweep runner starts its points this way, and the benchmarks that compare whole runs (fresh
against reused factors, 1 against 2 ranks) start theirs this way too, so that a measured run is
the command a user types.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from soft_wetting.errors import SceneError

# what a timing run writes besides metrics.csv and summary.json: nothing (fields, checkpoints and
# figures would be part of the measured time)
QUIET_OUTPUT = ("output.fields_every=0", "output.checkpoint_every=0", "output.figures=false")


def mpiexec() -> str:
    """The mpiexec beside the Python interpreter (the venv's), else the one on PATH."""
    beside = Path(sys.executable).parent / "mpiexec"
    if beside.exists():
        return str(beside)
    found = shutil.which("mpiexec")
    if found is None:
        raise SceneError("run.ranks > 1 needs mpiexec (not beside the Python interpreter nor on "
                         "PATH); or set run.launcher = 'srun' under Slurm")
    return found


def run_command(scene: Path, sets: list[str], out: Path, ranks: int = 1) -> list[str]:
    """``[mpiexec -n RANKS] python -m soft_wetting run SCENE --set ... --out OUT``."""
    cmd = [sys.executable, "-m", "soft_wetting", "run", str(scene)]
    for s in sets:
        cmd += ["--set", s]
    cmd += ["--out", str(out)]
    return [mpiexec(), "-n", str(ranks), *cmd] if ranks > 1 else cmd


def timed_run(scene: Path, sets: list[str], out: Path, run_id: str, ranks: int) -> Path:
    """Run SCENE with ``sets`` into ``out/run_id``, writing no fields, checkpoints or figures; its
    run directory. A failed run raises RuntimeError with the tail of its standard error."""
    cmd = run_command(scene, [*sets, f'output.run_id="{run_id}"', *QUIET_OUTPUT], out, ranks)
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed (exit {done.returncode}):\n"
                           f"{done.stderr[-3000:]}")
    return out / run_id
