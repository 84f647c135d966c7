"""The finite-strain wall in the coupled run (lab frame): built, stepped, close to the linear wall.

A smoke test on the tiny tube (two steps): the physics comparison of the coupled runs with both
walls is `slow` work elsewhere (issue 16). Runs serially and on 2 ranks.
"""

from __future__ import annotations

import pytest

from soft_wetting.config import load_scene
from soft_wetting.run import run_scene
from soft_wetting.testing.cases import TINY


def test_coupled_run_with_the_finite_wall(comm, mpi_tmp_path):
    from soft_wetting.coupling.scene import build_parts
    from soft_wetting.solid.finite_strain import FiniteStrainLayer

    base = [*TINY, "forcing.speed_ratio=0.3", "time.end_time_over_tau=0.1"]
    parts = build_parts(load_scene(overrides=[*base, "solid.kinematics=finite"]), comm)
    assert isinstance(parts.solid, FiniteStrainLayer)
    assert parts.solid.params.load_direction == "vector"  # the whole force on the current wall
    parts.solid.destroy()
    finals = {}
    for kinematics in ("linear", "finite"):
        scene = load_scene(overrides=[*base, f"solid.kinematics={kinematics}",
                                      f'name="k_{kinematics}"'])
        summary = run_scene(scene, out=mpi_tmp_path)
        assert summary["status"] == "end_time" and summary["steps"] == 2
        finals[kinematics] = summary["final"]
    lin, fin = finals["linear"], finals["finite"]
    # A ridge 0.04ℓ high after 0.1τ: slopes ≪ 1, so the two walls agree to a few per cent
    # (measured 0.9 % in the ridge height, 1.7 % in φ_iso); 10 % leaves room, equality fails.
    assert fin["ridge_height_over_ell"] != lin["ridge_height_over_ell"]
    assert fin["ridge_height_over_ell"] == pytest.approx(lin["ridge_height_over_ell"], rel=0.1)
    assert fin["phi_iso_deg"] == pytest.approx(lin["phi_iso_deg"], rel=0.1)
