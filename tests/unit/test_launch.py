"""A scene run in a child process: the command it types, and a failure that names its cause."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from soft_wetting.io.launch import run_command, timed_run


def test_one_rank_runs_without_mpiexec_and_two_under_it(tmp_path):
    one = run_command(Path("scene.toml"), ["time.end_time_over_tau=1"], tmp_path)
    assert one[:4] == [sys.executable, "-m", "soft_wetting", "run"]
    assert one[4:] == ["scene.toml", "--set", "time.end_time_over_tau=1", "--out", str(tmp_path)]
    two = run_command(Path("scene.toml"), [], tmp_path, ranks=2)
    assert Path(two[0]).name == "mpiexec" and two[1:3] == ["-n", "2"]
    assert two[3:] == run_command(Path("scene.toml"), [], tmp_path)


def test_a_failed_run_raises_with_its_standard_error(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text('[geometry]\nradius = -1.0\n')
    with pytest.raises(RuntimeError, match="radius"):
        timed_run(scene, [], tmp_path / "runs", "bad", ranks=1)
