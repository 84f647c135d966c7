"""Solid rungs 3–4 (VALIDATION.md): the ridge under the phase-field traction, static and moving.

References are MODEL §5.4/§5.5 (independent FFT numbers, α_s = 0.038, ε/ℓ = 0.125, γ = γ_s) and, for
speeds the table does not list, `soft_wetting.analytic.ridge`. Meshes: the graded layer mesh of
`soft_wetting.solid.layer_mesh`, 0.05ℓ (the standard mesh) at the load, layer 8 h_s long.
Runs serially and on 2 ranks (MUMPS is direct: both give the same numbers to round-off).
"""

import soft_wetting._petsc  # noqa: F401

import numpy as np
import pytest
from model_tables import PROFILE_TABLE, PROFILE_XI, TIP_TABLE

from soft_wetting.analytic import ridge
from soft_wetting.solid.comoving import ComovingRidge
from soft_wetting.solid.kelvin_voigt import KelvinVoigtLayer, LoadSpec, SolidParameters
from soft_wetting.solid.layer_mesh import LayerMeshSpec, build_layer_mesh
from soft_wetting.solid.observables import value_at

ALPHA_S = 0.038
H_S = 1.0 / ALPHA_S
LENGTH = 8.0 * H_S
CENTRE = 0.5 * LENGTH
XI = np.array(PROFILE_XI)
TABLE = PROFILE_TABLE  # MODEL §5.5, H/ℓ at XI
PHI_DEG = {v: float(TIP_TABLE[v]) for v in (0.1, 0.3, 0.86, 2.0, 5.0)}  # MODEL §5.4, −H′(0)


def layer(comm, kind="planar", h=0.05, radius=H_S):
    spec = LayerMeshSpec(kind=kind, thickness=H_S, length=LENGTH, radius=radius,
                         fine_from=CENTRE - 1.0, fine_to=CENTRE + 1.0, h_fine=h, h_coarse=4.0,
                         depth_fine=1.0, growth=1.2)
    return build_layer_mesh(spec, comm)


def profile_at(model, d, xi):
    s, H = model.surface.s, model.surface.values(d)
    return np.array([value_at(s, H, CENTRE + x) for x in xi])


@pytest.mark.parametrize("kind, radius", [("planar", H_S), ("axisymmetric", 10 * H_S)])
def test_static_ridge_matches_model_table(comm, kind, radius):
    """Elastic layer (the V = 0 steady state) under T(x): H within 1.5 % of MODEL §5.5 (V = 0).

    Measured at this mesh (docs/solid.md, "Tolerances"): 0.09 % at ξ = 0 and 0.4 % at ξ = ±5
    (planar; the clamped ends 4 h_s away pull the tails down), 0.13 %/0.57 % in the tube with
    R = 10 h_s, where the curvature of the wall is an O(h_s/R) correction the planar model does not
    have. Tolerances ≈ 3× the larger of the two: profile 1.5 %, H(0) 0.4 %; the symmetric load's
    tip slope is a mesh asymmetry of 9e-4°, asserted < 3e-3°.
    """
    msh, tags = layer(comm, kind, radius=radius)
    model = KelvinVoigtLayer(msh, tags, SolidParameters(kind=kind, viscosity=0.0),
                             LoadSpec(kind="phase_field", start=CENTRE))
    model.step(1.0)
    H = profile_at(model, model.d_n, XI)
    np.testing.assert_allclose(H, TABLE[0.0], rtol=0.015)
    obs = model.observables()
    assert abs(obs.height_at_centre - 0.54213) < 0.004 * 0.54213
    assert abs(obs.ridge_lag) < 0.05  # symmetric load: the top sits on the load (one cell)
    assert abs(np.degrees(obs.phi_rad)) < 3e-3
    model.destroy()


@pytest.mark.parametrize("V", [0.1, 0.3, 0.86, 2.0, 5.0])
def test_comoving_rotation_and_profile(comm, V):
    """Co-moving steady solve: φ within 1 % of MODEL §5.4, H(ξ) within 0.5 % of §5.5 / analytic.

    Measured at h = 0.05ℓ (docs/solid.md, "Tolerances"): φ errors −0.20 … −0.35 %, profile
    errors ≤ 0.2 % (−5 ≤ ξ ≤ 5, largest at V = 5); the tolerances are ≈ 3× and 2.5× those. The
    ridge lags behind the load (liquid side, ξ < 0) for V > 0.
    """
    msh, tags = layer(comm)
    model = ComovingRidge(msh, tags, SolidParameters(), LoadSpec(start=CENTRE, speed=V))
    obs = model.solve()
    assert np.degrees(obs.phi_rad) == pytest.approx(PHI_DEG[V], rel=0.01)
    reference = TABLE[V] if V in TABLE else ridge.profile(XI, V, ALPHA_S, 0.125, 1.0)
    np.testing.assert_allclose(profile_at(model, model.displacement, XI), reference, rtol=0.005)
    assert obs.ridge_lag < 0
    model.destroy()


def test_comoving_reproducible_across_ranks(comm):
    """The same numbers on 1 and 2 ranks: a coarse co-moving solve against its serial values.

    The serial run gave these digits; MUMPS is a direct solver, so a 2-rank run differs only by
    round-off in the assembly order (measured < 1e-12); 1e-9 leaves room for that and nothing
    else.
    """
    msh, tags = layer(comm, h=0.2)
    model = ComovingRidge(msh, tags, SolidParameters(), LoadSpec(start=CENTRE, speed=0.86))
    obs = model.solve()
    assert obs.height_at_centre == pytest.approx(SERIAL_H0_V086_H02, rel=1e-9)
    assert obs.phi_rad == pytest.approx(SERIAL_PHI_V086_H02, rel=1e-9)
    model.destroy()


SERIAL_H0_V086_H02 = 0.45387631255725364
SERIAL_PHI_V086_H02 = 0.25792164109109217


def test_comoving_axisymmetric_thick_tube(comm):
    """The tube with R = 10 h_s at V = 0.86 follows the planar model: measured at h = 0.1ℓ φ
    −1.1 % and H(0) −0.07 % (the planar layer has the same φ error at this h: the mesh, not the
    curvature); tolerances 3 % and 0.2 % (≈ 2.5× and 3×)."""
    msh, tags = layer(comm, "axisymmetric", h=0.1, radius=10 * H_S)
    model = ComovingRidge(msh, tags, SolidParameters(kind="axisymmetric"),
                          LoadSpec(start=CENTRE, speed=0.86))
    obs = model.solve()
    assert np.degrees(obs.phi_rad) == pytest.approx(PHI_DEG[0.86], rel=0.03)
    assert obs.height_at_centre == pytest.approx(ridge.profile([0.0], 0.86, ALPHA_S, 0.125,
                                                               1.0)[0], rel=0.002)
    model.destroy()


def test_comoving_ridge_under_a_load_as_narrow_as_the_coupled_runs(comm):
    """A coupled run's wall load at V̄ = 0.1 is 0.67ε wide (rms) against T's 0.80ε
    (docs/coupled.md, "What it is"); the wall resolves such a load: under a Gaussian of that
    width the co-moving solve at the standard 0.05ℓ is on the model under the same Gaussian.

    Measured: φ_w (the load-weighted slope of the P2 surface) +0.05 %, the stencil tip −0.22 %;
    the tolerances are 3× those.
    """
    from soft_wetting.solid.observables import slope_at

    V, width = 0.1, 0.67 * 0.803 * 0.125
    msh, tags = layer(comm)
    model = ComovingRidge(msh, tags, SolidParameters(),
                          LoadSpec(kind="gaussian", start=CENTRE, speed=V, width=width))
    obs = model.solve()
    s, H = model.surface.s, model.surface.values(model.displacement)
    x = np.linspace(-6 * width, 6 * width, 961)
    load = np.exp(-0.5 * (x / width) ** 2)
    slopes = np.array([slope_at(s, H, CENTRE + xx) for xx in x])
    phi_w = -np.trapezoid(load * slopes, x) / np.trapezoid(load, x)
    assert phi_w == pytest.approx(ridge.interface_rotation(V, kind="gaussian",
                                                          width_over_ell=width), rel=1.5e-3)
    assert obs.phi_rad == pytest.approx(ridge.rotation(V, kind="gaussian", width_over_ell=width),
                                        rel=7e-3)
    model.destroy()
