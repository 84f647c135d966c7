"""The a-priori dof count of `soft_wetting.plan_cost` against the meshes gmsh builds."""

from __future__ import annotations

from pathlib import Path

import soft_wetting._petsc  # noqa: F401

# isort: split

import pytest
from mpi4py import MPI

from soft_wetting.config import load_scene
from soft_wetting.mesh import build_for_scene
from soft_wetting.plan_cost import estimate

DEMO = Path(__file__).resolve().parents[2] / "demos" / "scenes" / "demo.toml"
GRADED = ["mesh.contact_line_size_over_ell=0.08", "mesh.interface_size_over_ell=0.08",
          "mesh.interface_far_size_over_ell=0.12", "mesh.wall_grading=0.15",
          "mesh.refine_travel_over_ell=1"]
CASES = {
    "demo": [],
    "demo_graded": GRADED,
    "planar_rigid_wide": [*GRADED, "geometry.radius=3.8e-4", "geometry.kind=planar",
                          "solid.model=rigid"],
    # the same mesh as the demo's; the translating solid also carries ḋ (two P2 vectors)
    "demo_translating": ["frame.kind=translating"],
}


def _dofs(part, solid_vectors: int = 1) -> tuple[int, int]:
    """(fluid-space dofs 5V + 2E, solid-space dofs (2n + 1)V + 2nE for n P2 vectors)."""
    topology = part.mesh.topology
    topology.create_entities(1)
    v, e = (topology.index_map(d).size_global for d in (0, 1))
    n = solid_vectors
    return 5 * v + 2 * e, (2 * n + 1) * v + 2 * n * e


@pytest.mark.parametrize("case", CASES)
def test_a_priori_dofs_match_the_mesh(case):
    scene = load_scene(DEMO, CASES[case])
    est = estimate(scene)
    result = build_for_scene(scene, MPI.COMM_WORLD)
    fluid_dofs = _dofs(result.parts["fluid"])[0]
    # measured on these: −9 % (the demo's solid) to −2 %; up to 1.2 M dofs within −9 % to +3 %
    # (docs/paper_scene.md). 20 % is about twice the worst
    assert est.fluid_dofs == pytest.approx(fluid_dofs, rel=0.2)
    if "solid" in result.parts:
        vectors = 2 if scene.frame.kind == "translating" else 1
        assert est.solid_vectors == vectors
        assert est.solid_dofs == pytest.approx(_dofs(result.parts["solid"], vectors)[1], rel=0.2)
    else:
        assert est.solid is None


def test_the_new_keys_leave_the_demo_mesh_unchanged():
    """demo.toml does not opt in to the grading: its mesh is the one it had before (2854 cells)."""
    result = build_for_scene(load_scene(DEMO), MPI.COMM_WORLD)
    assert result.report()["tube"]["cells"] == 2854
