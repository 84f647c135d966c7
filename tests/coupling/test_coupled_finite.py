"""The finite-strain wall in the coupled run, lab and translating frame: built, stepped, close to
the linear wall.

A smoke test on the tiny tube (two steps): the physics comparison of the coupled runs with both
walls is `slow` work elsewhere (issue 16; docs/solid.md). Runs serially and on 2 ranks.
"""

from __future__ import annotations

import pytest

from soft_wetting.config import load_scene
from soft_wetting.run import run_scene
from soft_wetting.testing.cases import TINY


@pytest.mark.parametrize("frame", ["lab", "translating"])
def test_coupled_run_with_the_finite_wall(comm, mpi_tmp_path, frame):
    from soft_wetting.coupling.scene import build_parts
    from soft_wetting.solid.finite_strain import FiniteStrainLayer
    from soft_wetting.solid.finite_translating import FiniteTranslatingLayer

    base = [*TINY, "forcing.speed_ratio=0.3", "time.end_time_over_tau=0.1", f"frame.kind={frame}"]
    parts = build_parts(load_scene(overrides=[*base, "solid.kinematics=finite"]), comm)
    layer = FiniteStrainLayer if frame == "lab" else FiniteTranslatingLayer
    assert isinstance(parts.solid, layer)
    assert parts.solid.params.load_direction == "vector"  # the whole force on the current wall
    parts.solid.destroy()
    finals = {}
    for kinematics in ("linear", "finite"):
        scene = load_scene(overrides=[*base, f"solid.kinematics={kinematics}",
                                      f'name="k_{frame}_{kinematics}"'])
        summary = run_scene(scene, out=mpi_tmp_path)
        assert summary["status"] == "end_time" and summary["steps"] == 2
        finals[kinematics] = summary["final"]
    lin, fin = finals["linear"], finals["finite"]
    if comm.rank == 0:
        ridge = fin["ridge_height_over_ell"] / lin["ridge_height_over_ell"] - 1
        phi = fin["phi_iso_deg"] / lin["phi_iso_deg"] - 1
        print(f"\n{frame}: ridge {ridge:+.2%}, φ_iso {phi:+.2%}")
    # A ridge 0.04ℓ high after 0.1τ: slopes ≪ 1, so the two walls agree to a few per cent
    # (measured: lab +0.9 % in the ridge height, +1.7 % in φ_iso; translating +0.9 %, +1.5 %);
    # 10 % leaves room, equality fails.
    assert fin["ridge_height_over_ell"] != lin["ridge_height_over_ell"]
    assert fin["ridge_height_over_ell"] == pytest.approx(lin["ridge_height_over_ell"], rel=0.1)
    assert fin["phi_iso_deg"] == pytest.approx(lin["phi_iso_deg"], rel=0.1)
