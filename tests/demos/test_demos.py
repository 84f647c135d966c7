"""Demos run as a user runs them (a subprocess), at tiny size."""

import json
import subprocess
import sys

import pytest


@pytest.mark.serial
def test_soft_wetting_demo_runs_and_reports(tmp_path, repo_root):
    done = subprocess.run([sys.executable, str(repo_root / "demos" / "soft_wetting.py"),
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


@pytest.mark.serial
def test_a_demo_script_beside_demos_soft_wetting_py_gets_the_package(repo_root, tmp_path):
    """demos/soft_wetting.py would shadow the package for its siblings (Python puts the script's
    directory first on sys.path); it must hand over to the real package instead."""
    probe = repo_root / "demos" / "soft_wetting.py"
    code = (f"import sys; sys.path.insert(0, {str(probe.parent)!r}); "
            "import soft_wetting, soft_wetting.config; print(soft_wetting.__file__)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().endswith("__init__.py")
    assert "demos" not in done.stdout
