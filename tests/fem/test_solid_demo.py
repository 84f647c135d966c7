"""The solid demo runs end to end at its quick size (coarse mesh, three speeds), with its figure."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.serial
def test_solid_moving_ridge_demo_quick(tmp_path):
    result = subprocess.run([sys.executable, str(ROOT / "demos" / "solid_moving_ridge.py"),
                             "--quick", "--out", str(tmp_path)], cwd=ROOT, capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert (tmp_path / "solid_moving_ridge.png").stat().st_size > 10_000
    # The quick run prints φ at V = 1: 0.2ℓ cells give ≈ 2 % error (benchmark), so within 5 %.
    line = next(s for s in result.stdout.splitlines() if s.startswith("V =     1:"))
    phi, exact = (float(part.split("°")[0]) for part in line.split("φ = ")[1].split("analytical"))
    assert phi == pytest.approx(exact, rel=0.05)
