"""Physics of the coupled run on the tiny tube (VALIDATION coupler rungs 2–3, coupled rung 1 signs).

(a) a meniscus at rest on the soft wall makes the ridge of the solid module alone under the
    prescribed phase-field traction T(z − z_m), and no rotation;
(b) the force the solid receives is the fluid's wall force, to round-off;
(c) a meniscus pushed at V̄ = 0.3 brakes: positive rotations, ridge maximum behind the contact line.

Each runs the real modules (`CoupledSoftWetting`) on the tiny scene of `test_coupled_run.py`
(4ℓ × 12ℓ tube, 4ℓ wall, 0.125ℓ = ε at the meniscus), Δt = 0.1 τ, for about one τ, in the
axisymmetric tube and in the planar channel of the same size (plane strain, the analytical
model's geometry; the solid's free surface is then the channel wall x = R).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_wetting.analysis.material_frame import wall_profile
from soft_wetting.config import load_scene
from soft_wetting.testing.cases import TINY

DT = 0.1  # τ
RADIUS = 4.0  # ℓ, the tiny tube
MENISCUS_Z = 6.0  # ℓ: geometry.meniscus_position = 0.5 of L = 12ℓ


GEOMETRIES = ("axisymmetric", "planar")


def coupled(speed: float, comm, kind: str = "axisymmetric"):
    from soft_wetting.coupling.system import CoupledSoftWetting

    scene = load_scene(overrides=[*TINY, f"forcing.speed_ratio={speed!r}",
                                  f'geometry.kind="{kind}"',
                                  f"time.dt_over_tau={DT!r}", f"time.dt_max_over_tau={DT!r}"])
    return CoupledSoftWetting(scene, comm)


def line_force(kind: str) -> float:
    """γ times the weight of the wall line: ∫ r T dz = γR in the tube, ∫ T dy = γ planar."""
    return RADIUS if kind == "axisymmetric" else 1.0


def owned_sum(values: np.ndarray, comm) -> np.ndarray:
    """Σ over owned interface dofs of (r, z) force pairs, over all ranks."""
    local = np.reshape(values, (-1, 2)).sum(axis=0)
    return np.array(comm.allreduce(local))


def wall_shift_at(system) -> float:
    """Tangential wall displacement d_z at the contact line (interpolated on the P2 surface)."""
    s, _, d_t = wall_profile(system)
    return float(np.interp(system.observables()["z_cl"], s, d_t))


@pytest.fixture(scope="module", params=GEOMETRIES)
def resting(request):
    """Six steps of a meniscus at rest (V̄ = 0) beside the solid alone under T(z − z_m)."""
    from mpi4py import MPI

    from soft_wetting.fluid.observables import contact_points
    from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec

    comm = MPI.COMM_WORLD
    system = coupled(0.0, comm, request.param)
    solid = system.solid
    reference = KelvinVoigtLayer(solid.mesh, solid.facet_tags, solid.params,
                                 load=LoadSpec(kind="phase_field", start=MENISCUS_Z, speed=0.0,
                                               eps_over_ell=system.eps),
                                 scheme=system.scene.time.scheme, interface_load="force")
    t = 0.0
    history = []
    for _ in range(6):
        system.try_step(t, DT)
        # the force handed to the solid in the converged iteration, before anything advances
        handed = (owned_sum(system.fluid.write(), comm), owned_sum(solid.force_ext, comm))
        capillary = owned_sum(-system.fluid.wall_reaction(capillary_only=True), comm)
        r_cl = contact_points(system.fluid)[0][0]
        system.accept()
        reference.step(DT)
        t += DT
        history.append({"obs": system.observables(), "handed": handed, "capillary": capillary,
                        "capillary_expected": -(r_cl if request.param == "axisymmetric" else 1.0),
                        "H": solid.surface.values(solid.d_n).copy(),
                        "H_ref": reference.surface.values(reference.d_n).copy()})
    yield {"system": system, "history": history, "eps": system.eps,
           "line_force": line_force(request.param)}
    system.close()


def test_resting_meniscus_makes_the_static_ridge_of_the_solid_alone(resting):
    """VALIDATION coupler rung 3: the fluid's capillary wall force acts as T(z − z_m).

    The solid is linear, so its ridge error is the load error propagated by a bounded operator.
    Load error: the fluid developer measured the resting meniscus's wall traction to integrate
    to γ and to match T(x) within 2 % at 0.05ℓ. On this mesh (0.125ℓ = ε) the capillary normal
    force exceeds γ·w(r_cl) (w = r in the tube, 1 planar; the contact line sits at r_cl = R − H
    on the ridge) by 1.5 % on the flat wall and by 1.1 % (planar) to 1.8 % (tube) once the ridge
    has grown (measured; 1.2 % and 2.1–2.7 % before the wall traction used the wetting condition
    for ∂_n c): a discretisation error of the diffuse traction at h = ε; tolerance 3 %. The rest
    of the wall force is the viscous and pressure reaction of the fluid the growing ridge pushes
    aside (measured −0.6 % tube, −1.0 % planar, of γ·w); it stays below 2 %. The ridge follows
    its load: measured max|H − H_ref| = 1.4 % of the ridge height after the first step (the 2 %
    force error), ≤ 1 % afterwards; tolerance 3 % on every step of the transient.
    """
    for k, row in enumerate(resting["history"]):
        fluid_force = row["handed"][0]
        capillary = row["capillary"]
        assert capillary[0] == pytest.approx(row["capillary_expected"], rel=0.03), k  # toward -r
        assert abs(fluid_force[0] - capillary[0]) < 0.02 * resting["line_force"], k
        H, H_ref = row["H"], row["H_ref"]
        assert H.max() > 0.02  # a ridge has grown (0.04ℓ after one step)
        assert np.max(np.abs(H - H_ref)) <= 0.03 * H_ref.max(), k


def test_resting_meniscus_has_no_rotation(resting):
    """φ = 0 by symmetry about z_m; only the unstructured (asymmetric) mesh breaks it.

    Isoline and force angle, measured (1 and 2 ranks alike) 0.164° / 0.0067° in the tube and
    0.176° / 0.0108° in the channel: asserted below 0.45° and 0.03°, about 2.5× the larger. The
    mesh also shifts the resting contact line by δ = |z_cl − z_m| (measured 0.015ε tube, 0.025ε
    channel; asserted < 0.05ε), and the ridge follows it.
    Slopes near the ridge tip are hypersensitive to such a shift (MODEL §8): the transient tip
    here has |H″| ≈ 6/ℓ (measured from the slopes at z_cl and z_m, −0.37° and +0.32°, 0.0018ℓ
    apart), so the ridge-tip rotation at z_cl and the slope at z_m may each be off by up to
    |H″| δ; bound 1.5 |H″| δ + 0.1°.
    """
    from soft_wetting.solid.observables import slope_at

    system = resting["system"]
    obs = resting["history"][-1]["obs"]
    assert abs(obs["phi_iso_deg"]) < 0.45
    assert abs(obs["phi_force_deg"]) < 0.03
    offset = abs(obs["z_cl"] - MENISCUS_Z)
    assert offset < 0.05 * resting["eps"]  # the contact line stays put
    bound = math.degrees(1.5 * 6.0 * offset) + 0.1
    surface = system.solid.surface
    H = surface.values(system.solid.d_n)
    assert abs(math.degrees(slope_at(surface.s, H, MENISCUS_Z))) <= bound
    assert abs(obs["phi_ridge_tip_deg"]) <= bound


def test_transfer_conserves_the_total_force(resting):
    """Σ (nodal forces the solid receives) = Σ (fluid wall forces): the conforming transfer is a
    permutation, so equal up to summation-order round-off (1e-12 relative to γR)."""
    for fluid_force, solid_force in (row["handed"] for row in resting["history"]):
        np.testing.assert_allclose(solid_force, fluid_force, rtol=0.0,
                                   atol=1e-12 * resting["line_force"])
        assert abs(fluid_force[0]) > 0.5 * resting["line_force"]  # a real load, not zeros


@pytest.mark.parametrize("kind", GEOMETRIES)
def test_moving_meniscus_brakes(comm, kind):
    """V̄ = 0.3 from a flat wall: after the transient the liquid interface leans back and the
    ridge maximum trails the contact line (MODEL §5.3, §8 signs).

    Measured on this mesh at t = 0.8–1 τ: φ_iso ≈ 3–4°, φ_F ≈ 3–4°, ridge tip ≈ 7–9°, lag ≈
    −0.05ℓ. The bounds are signs with margins above the resting meniscus's mesh noise (0.5°):
    φ > 1°, and a lag below −ε/10 on each of the last three steps.
    """
    system = coupled(0.3, comm, kind)
    t, rows = 0.0, []
    for _ in range(10):
        system.try_step(t, DT)
        system.accept()
        t += DT
        rows.append({**system.observables(), "dz": wall_shift_at(system)})
    system.close()
    eps = system.eps
    for row in rows[-3:]:
        assert row["phi_iso_deg"] > 1.0
        assert row["phi_force_deg"] > 1.0
        assert row["phi_ridge_tip_deg"] > 1.0
        # the lag is measured from the wall material under the contact line: the wall itself
        # moved forward by d_z (measured 0.02–0.03ℓ) under it, which the observable accounts for
        assert row["ridge_lag_over_ell"] < -0.1 * eps
        assert row["dz"] > 0.0
        assert row["wall_dz_at_cl_over_ell"] == pytest.approx(row["dz"], abs=2e-3)
    # the contact line moves forward, but slower than the imposed mean speed (it is braked and
    # starts from rest): 0 < Δz_cl < V̄ t
    advance = rows[-1]["z_cl"] - MENISCUS_Z
    assert 0.0 < advance < 0.3 * t


@pytest.mark.parametrize("kind", GEOMETRIES)
def test_normal_load_does_not_drag_the_wall_along_itself(comm, kind):
    """`solid.interface_load`: the fluid pushes along the *current* wall normal, which near the
    ridge tip is tilted by H′ ≈ ±0.5 from the reference one. Taken whole ("vector"), that load
    has an along-wall part ±T·H′ which the linearised γ_s term does not balance (MODEL §3.3):
    it drags the wall along itself under the contact line. "normal" keeps the reference-normal
    part only, the linear model's load; the incompressible layer then moves along itself only
    through its finite thickness and the clamped ends.

    Measured at V̄ = 0.3 after 1 τ (this mesh): d_z(cl) = 0.010ℓ / 0.037ℓ (tube) and 0.009ℓ /
    0.037ℓ (channel), normal / vector, with ridge heights equal to 0.5 %. Asserted: normal moves
    the wall less than half as far, and the ridge heights agree to 2 % (the along-wall load
    hardly changes the normal displacement of an incompressible layer).
    """
    from soft_wetting.coupling.system import CoupledSoftWetting

    shift, height = {}, {}
    for mode in ("normal", "vector"):
        scene = load_scene(overrides=[*TINY, "forcing.speed_ratio=0.3", f'geometry.kind="{kind}"',
                                      f"time.dt_over_tau={DT!r}", f"time.dt_max_over_tau={DT!r}",
                                      f"solid.interface_load={mode}"])
        system = CoupledSoftWetting(scene, comm)
        t = 0.0
        for _ in range(10):
            system.try_step(t, DT)
            system.accept()
            t += DT
        shift[mode] = wall_shift_at(system)
        height[mode] = system.observables()["ridge_height_over_ell"]
        system.close()
    assert 0.0 < shift["normal"] < 0.5 * shift["vector"]
    assert height["normal"] == pytest.approx(height["vector"], rel=0.02)
