"""Demos run as a user runs them (a subprocess), at tiny size."""

import json
import subprocess
import sys

import pytest


@pytest.mark.serial
def test_soft_wetting_demo_runs_and_reports(tmp_path, repo_root):
    done = subprocess.run([sys.executable, str(repo_root / "demos" / "meniscus_on_soft_tube.py"),
                           "--end", "0.04", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout[done.stdout.index("{"):])
    # V̄ = 0.3, α_s = 0.2, ε/ℓ = 0.125: the plane-strain model's φ_w (MODEL §5.4 method)
    assert report["analytic φ_w [deg]"] == pytest.approx(7.82, abs=0.01)
    assert any(f.endswith("rotation_and_contact_line.png") for f in report["figures"])
    summary = subprocess.run([sys.executable, str(repo_root / "demos" / "summarize.py"),
                              str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert summary.returncode == 0 and "isoline rotation" in summary.stdout
