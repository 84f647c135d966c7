"""Hard cases for the solid (issue 4): very soft, thin, nearly elastic, fast, far too large Δt.

Each must give finite, bounded numbers, and where the analytical plane-strain model applies, the
right ones; a bad input must raise a `SolverError` naming the cause. Coarse meshes (0.1ℓ at the
load): the tolerances below are argued from the errors measured at this resolution.
"""

import math

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest

from soft_wetting.analytic import ridge
from soft_wetting.errors import SolverError
from soft_wetting.solid.comoving import ComovingRidge
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh

EPS = 0.125


def layer(comm, thickness, length, fine=(-1.0, 1.0), h=0.1):
    centre = 0.5 * length
    spec = LayerMeshSpec(thickness=thickness, length=length, fine_from=centre + fine[0],
                         fine_to=centre + fine[1], h_fine=h, h_coarse=4.0,
                         depth_fine=min(1.0, thickness), growth=1.2)
    return (*build_layer_mesh(spec, comm), centre)


def _finite_max(comm, array):
    assert comm.allreduce(bool(np.all(np.isfinite(array))), op=lambda a, b: a and b)
    return comm.allreduce(float(np.max(np.abs(array), initial=0.0)), op=max)


@pytest.mark.parametrize("thickness", [1.0, 2.0])
def test_very_soft_and_thin_layers(comm, thickness):
    """α_s = 1 (h_s = ℓ) and h_s = 2ℓ at V = 1: co-moving φ and H(0) against the analytical model
    at that α_s (thin-layer kernel). Measured (docs/solid.md, "Tolerances"): φ −1.4 %/−1.2 %,
    H(0) −0.12 %/−0.06 % at 0.1ℓ; tolerance 3 % for φ (the coarse-mesh φ error seen for the thick
    layer too) and 0.3 % for H(0), ≈ 2–2.5× those."""
    msh, tags, centre = layer(comm, thickness, 40.0)
    alpha_s = 1.0 / thickness
    obs = ComovingRidge(msh, tags, SolidParameters(), LoadSpec(start=centre, speed=1.0)).solve()
    assert obs.phi_rad == pytest.approx(ridge.rotation(1.0, alpha_s, EPS, 1.0), rel=0.03)
    assert obs.height_at_centre == pytest.approx(
        ridge.profile([0.0], 1.0, alpha_s, EPS, 1.0)[0], rel=0.003)
    lab = KelvinVoigtLayer(msh, tags, SolidParameters(), LoadSpec(start=centre, speed=1.0),
                           scheme="bdf2")
    for _ in range(5):
        lab.step(0.05)
    assert _finite_max(comm, lab.d_n.x.array) < 1.0
    lab.destroy()


def test_elastic_limit(comm):
    """η_s → 0 (1e-8 in units of G0 τ): the moving ridge is the static elastic one (φ → 0), and
    one lab-frame step equals the elastic solve (the viscous term is 1e-8/Δt of the elastic)."""
    hs = 1.0 / 0.038
    msh, tags, centre = layer(comm, hs, 4 * hs)
    nearly = SolidParameters(viscosity=1e-8)
    obs = ComovingRidge(msh, tags, nearly, LoadSpec(start=centre, speed=1.0)).solve()
    # Static H(0) on this short (4 h_s) layer is 0.5425 (vs 0.5421 for the infinite layer).
    assert obs.height_at_centre == pytest.approx(0.54213, rel=0.01)
    assert abs(math.degrees(obs.phi_rad)) < 0.1  # 15° for Kelvin–Voigt at V = 1
    load = LoadSpec(start=centre, speed=1.0)
    lab = KelvinVoigtLayer(msh, tags, nearly, load, scheme="bdf2")
    elastic = KelvinVoigtLayer(msh, tags, SolidParameters(viscosity=0.0), load)
    lab.step(0.1)
    elastic.step(0.1)
    diff = _finite_max(comm, lab.d_n.x.array - elastic.d_n.x.array)
    assert diff < 1e-6 * _finite_max(comm, elastic.d_n.x.array)
    lab.destroy()
    elastic.destroy()


def test_fast_load(comm):
    """V = 30: φ = 1.53° (MODEL §5.4); the wake relaxes over Vτ = 30ℓ behind the load, so the
    layer is 8 h_s long. Measured −0.44 % for φ and −0.47 % for H(0) at 0.1ℓ (docs/solid.md,
    "Tolerances"); tolerances 1.2 % for both, ≈ 2.5×."""
    hs = 1.0 / 0.038
    msh, tags, centre = layer(comm, hs, 8 * hs)
    obs = ComovingRidge(msh, tags, SolidParameters(), LoadSpec(start=centre, speed=30.0)).solve()
    assert math.degrees(obs.phi_rad) == pytest.approx(1.53, rel=0.012)
    assert obs.height_at_centre == pytest.approx(
        ridge.profile([0.0], 30.0, 0.038, EPS, 1.0)[0], rel=0.012)
    assert obs.ridge_lag < -1.0  # the ridge trails far behind a fast load


@pytest.mark.parametrize("scheme", ["backward_euler", "bdf2"])
def test_time_step_far_too_large(comm, scheme):
    """V = 2 on 0.1ℓ cells suggests Δt ≲ h/V = 0.05 τ; take Δt = 5 τ (100×): the load jumps 10ℓ
    per step. The implicit scheme (γ_s implicit too) stays finite and bounded by the static
    elastic ridge (0.542ℓ, +5 % for the short layer and P2 overshoot); it cannot resolve the motion
    (φ is not checked)."""
    hs = 1.0 / 0.038
    msh, tags, centre = layer(comm, hs, 4 * hs, fine=(-16.0, 16.0))
    lab = KelvinVoigtLayer(msh, tags, SolidParameters(), LoadSpec(start=centre - 15, speed=2.0),
                           scheme=scheme)
    for _ in range(3):
        lab.step(5.0)
        assert _finite_max(comm, lab.d_n.x.array) < 0.57
        assert 0.2 < lab.observables().height_at_centre < 0.57
    lab.destroy()


def test_bad_input_names_the_cause(comm):
    hs = 1.0 / 0.038
    msh, tags, centre = layer(comm, hs, 4 * hs, h=0.5)
    model = KelvinVoigtLayer(msh, tags, SolidParameters(), None)
    with pytest.raises(SolverError, match="time step"):
        model.set_time_step(float("nan"))
    with pytest.raises(SolverError, match="time step"):
        model.set_time_step(0.0)
    model.set_time_step(0.1)
    bad = np.zeros(model.interface_dofs().size)
    if comm.rank == 0 and bad.size:
        bad[0] = np.nan
    model.read(bad)
    with pytest.raises(SolverError, match="NaN"):
        model.solve()
    model.destroy()
