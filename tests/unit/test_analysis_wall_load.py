"""soft_wetting.analysis.wall_load and .material_frame on synthetic loads and walls of known answer.

No dolfinx: the functions take arrays. The reference answers are closed forms (Gaussian moments,
the sech⁴ traction's second moment, linear walls), so each tolerance is round-off plus the
stated discretisation error of the synthetic sampling.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from soft_wetting.analysis.material_frame import material_point
from soft_wetting.analysis.wall_load import (
    force_weighted_slope,
    ideal_rms_width,
    load_moments,
    meniscus_pressure,
    model_under_load,
    p2_traction,
    p2_transform,
    wall_load_rotations,
)
from soft_wetting.analytic import ridge

EPS = 0.125  # ℓ, the tiny tube's ε


def test_gaussian_load_has_its_centroid_and_rms_width():
    # A Gaussian of centre c and width σ sampled every σ/20 over ±10σ: the discrete moments of a
    # smooth, fast-decaying function on a uniform grid are exact to round-off (Euler–Maclaurin
    # corrections vanish with all derivatives at the ends, here below e^{-50}).
    centre, sigma = 0.03, 0.9 * EPS
    xi = centre + np.arange(-200, 201) * sigma / 20
    f_n = np.exp(-0.5 * ((xi - centre) / sigma) ** 2)
    moments = load_moments(xi, f_n, EPS, window_over_eps=6.0)
    assert moments["load_centroid_minus_s_cl_over_ell"] == pytest.approx(centre, abs=1e-14)
    assert moments["load_rms_width_over_eps"] == pytest.approx(0.9, rel=1e-12)


def test_ideal_width_is_the_sech4_second_moment():
    # T ∝ sech⁴(ξ/(√2ε)): ∫u² sech⁴u du / ∫sech⁴u du = (π² − 6)/12, so rms = ε √((π² − 6)/6).
    # Over ±20ε the tails beyond carry ~u²e^{-4u} ≈ 1e-22 and the trapezoid rule on 4001 points
    # is spectrally accurate for this smooth, decayed integrand: round-off remains (measured
    # 2e-16). Over ±6ε the missing tails (±4.24 in u) carry 1.6e-5 of the second moment and
    # 2.6e-7 of the integral (by quadrature), so the width is narrower by half the difference,
    # 7.9e-6 (measured the same): bounded here at 2×.
    exact = math.sqrt((math.pi**2 - 6.0) / 6.0)
    assert ideal_rms_width(EPS, 20.0) / EPS == pytest.approx(exact, rel=1e-12)
    assert -1.6e-5 < ideal_rms_width(EPS, 6.0) / EPS / exact - 1.0 < -3.9e-6
    # a tighter window cuts the tails: narrower than the full profile
    assert ideal_rms_width(EPS, 1.0) / EPS < 0.9 * exact


def p2_nodal_forces(edges: np.ndarray, load, points: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """F_i = ∫ load φ_i over 1-D P2 elements on ``edges`` (Gauss–Legendre per element)."""
    nodes = np.empty(2 * edges.size - 1)
    nodes[0::2], nodes[1::2] = edges, 0.5 * (edges[:-1] + edges[1:])
    forces = np.zeros_like(nodes)
    x_ref, w_ref = np.polynomial.legendre.leggauss(points)
    for k in range(edges.size - 1):
        a, b = edges[k], edges[k + 1]
        x = 0.5 * (a + b) + 0.5 * (b - a) * x_ref
        w = 0.5 * (b - a) * w_ref
        u = (x - a) / (b - a)
        shapes = ((1 - u) * (1 - 2 * u), 4 * u * (1 - u), u * (2 * u - 1))
        for j, phi in enumerate(shapes):
            forces[2 * k + j] += np.sum(w * load(x) * phi)
    return nodes, forces


def test_p2_nodal_forces_of_the_ideal_traction_have_its_width():
    # The docstring's reason to trust the nodal moments: Σφ_i s_i^k = s^k (k ≤ 2) for P2, so the
    # nodal forces of T on an uneven mesh carry T's centroid and rms width over the same ±6ε.
    # The only error is the 12-point quadrature of sech⁴ on cells of up to 1.13ε: measured
    # 3.7e-11 on the width, bounded at 3×.
    rng = np.random.default_rng(0)
    edges = np.sort(np.concatenate([[-6 * EPS, 6 * EPS],
                                    rng.uniform(-6 * EPS, 6 * EPS, size=40)]))
    nodes, forces = p2_nodal_forces(edges, lambda x: ridge.traction(x, EPS))
    moments = load_moments(nodes, forces, EPS, window_over_eps=6.0)
    assert moments["load_centroid_minus_s_cl_over_ell"] == pytest.approx(0.0, abs=1e-9 * EPS)
    assert moments["load_rms_width_over_eps"] == pytest.approx(
        moments["load_rms_width_ideal_over_eps"], rel=1e-10)


def test_force_weighted_slope_of_a_known_wall():
    # H = a + b s + c s² under a load symmetric about s = 0: the curvature term Σ F 2cs cancels
    # (the samples are symmetric to round-off), so φ_w = −b; a uniform stretch k divides it.
    s = np.linspace(-6 * EPS, 6 * EPS, 121)
    load = ridge.traction(s, EPS)
    b, c = -0.02, 0.3
    slopes = b + 2 * c * s
    assert force_weighted_slope(load, slopes) == pytest.approx(-b, rel=1e-12)
    assert force_weighted_slope(load, slopes, 1.25) == pytest.approx(-b / 1.25, rel=1e-12)
    # a load shifted to s₀ > 0 sees the slope there: −(b + 2c s₀) for a Gaussian of centre s₀,
    # up to its one-sided cut at 5.2σ (measured 7.7e-7, bounded at 2.5×)
    s0 = 0.1
    shifted = np.exp(-0.5 * ((s - s0) / EPS) ** 2)
    assert force_weighted_slope(shifted, slopes) == pytest.approx(-(b + 2 * c * s0), rel=2e-6)


def test_rotations_report_the_force_angle_and_the_total():
    s = np.linspace(-6 * EPS, 6 * EPS, 61)
    f_n = ridge.traction(s, EPS)
    angle = math.radians(0.7)
    out = wall_load_rotations(s, f_n, math.tan(angle) * f_n, np.full_like(s, -0.01),
                              np.ones_like(s), EPS, 6.0)
    assert out["phi_force_nodal_deg"] == pytest.approx(0.7, rel=1e-12)
    assert out["phi_w_sim_deg"] == pytest.approx(math.degrees(0.01), rel=1e-12)
    assert out["phi_w_sim_current_frame_deg"] == out["phi_w_sim_deg"]
    assert out["capillary_force_normal_sum"] == pytest.approx(float(np.sum(f_n)), rel=1e-15)


def test_material_point_inverts_a_linear_wall_shift():
    # d_z(s) = d0 + k s: s_cl + d0 + k s_cl = z_cl, s_cl = (z_cl − d0)/(1 + k); the fixed point
    # contracts by |k| = 0.05 per iteration, so 20 iterations leave 0.05^20: round-off.
    s = np.linspace(0.0, 12.0, 97)
    d0, k, z_cl = 0.03, 0.05, 6.2
    assert material_point(z_cl, s, d0 + k * s) == pytest.approx((z_cl - d0) / (1 + k),
                                                                abs=1e-13)
    assert material_point(z_cl, s, np.zeros_like(s)) == z_cl


def _p2_nodal_forces(s: np.ndarray, load) -> np.ndarray:
    """∫ load φ_i on the P2 edges of the nodes s, 20-point Gauss per edge (independent of the
    mass matrix the reconstruction uses)."""
    x, w = np.polynomial.legendre.leggauss(20)
    shapes = np.stack([0.5 * x * (x - 1.0), 1.0 - x * x, 0.5 * x * (x + 1.0)])
    f = np.zeros_like(s)
    for k in range(0, s.size - 2, 2):
        half = 0.5 * (s[k + 2] - s[k])
        f[k:k + 3] += shapes @ (load(0.5 * (s[k] + s[k + 2]) + half * x) * w * half)
    return f


def _p2_nodes(h: float, half_width: float, offset: float) -> np.ndarray:
    n = int(round(half_width / h))
    edges = np.linspace(-n * h, n * h, 2 * n + 1) + offset
    edges[1:-1] += 0.2 * h * np.sin(np.arange(1, 2 * n))  # uneven edges
    s = np.empty(4 * n + 1)
    s[0::2], s[1::2] = edges, 0.5 * (edges[:-1] + edges[1:])
    return s


def test_p2_traction_recovers_a_p2_load_and_its_transform():
    # A quadratic on every edge is its own L2 projection: recovered to round-off from its nodal
    # forces; its transform against the closed form ∫(a + bs + cs²)e^{−iQs} on [−1, 1].
    s = _p2_nodes(0.1, 1.0, 0.0)
    load = lambda x: 1.0 + 0.5 * x - 2.0 * x * x  # noqa: E731
    t = p2_traction(s, _p2_nodal_forces(s, load))
    np.testing.assert_allclose(t, load(s), atol=1e-12)
    Q = np.array([0.0, 0.7, 5.0, 40.0])
    x, w = np.polynomial.legendre.leggauss(200)
    exact = np.array([np.sum(w * load(x) * np.exp(-1j * q * x)) for q in Q])
    np.testing.assert_allclose(p2_transform(s, t, Q), exact, atol=1e-12)
    with pytest.raises(ValueError, match="odd count"):
        p2_traction(s[:-1], np.ones(s.size - 1))


def test_model_under_the_ideal_loads_nodal_forces_is_the_model():
    # The phase-field T's nodal forces on a coupled run's wall cells (0.05ℓ edges, uneven, not
    # centred on the contact line), rebuilt and handed to the model: measured −0.02 % (tip) and
    # 1e-6 (φ_w) from the model's own numbers at V = 0.1; bounded at 3× and 10×. At 0.1ℓ the tip
    # is −0.24 % off (the tip sees the load's finest scale).
    V, a = 0.1, ridge.PAPER_ALPHA_S
    s = _p2_nodes(0.05, 6 * EPS, 0.013)
    out = model_under_load(s, _p2_nodal_forces(s, lambda x: ridge.traction(x, EPS)), V, a, 1.0,
                           ridge.RidgeParameters().q_max())
    assert out["phi_tip_model_sim_load_deg"] == pytest.approx(
        math.degrees(ridge.rotation(V)), rel=6e-4)
    assert out["phi_w_model_sim_load_deg"] == pytest.approx(
        math.degrees(ridge.interface_rotation(V)), rel=1e-5)


def test_meniscus_pressure_is_the_laplace_pressure():
    # γ sin φ/R (channel) and twice that (tube): docs/paper.md's 0.0054 G0 at R = 10ℓ, φ = 3.11°.
    assert meniscus_pressure("planar", 10.0, 1.0, math.radians(3.11)) == pytest.approx(
        0.005425, rel=1e-3)
    assert meniscus_pressure("axisymmetric", 10.0, 1.0, 0.1) == pytest.approx(
        2 * meniscus_pressure("planar", 10.0, 1.0, 0.1), rel=1e-15)
