"""The analytical plane-strain wetting ridge on a Kelvin-Voigt layer (MODEL.md §5).

An incompressible Kelvin-Voigt layer of thickness h_s, bonded to a rigid base, with surface tension
γ_s, is loaded by a normal traction T(ξ) that moves at speed v (ξ = x − vt). In scaled units (length
ℓ = γ_s/G0, speed v_ℓ = γ_s/η_s, stress G0) the steady surface displacement toward the fluid is

    Ĥ(Q)/ℓ² = (γ/γ_s) T̂ₙ(Q) / [Q² + 2Q(1 − iVQ)/K(Q/α_s)],     Q = qℓ > 0, V = v/v_ℓ,

with T̂ₙ = T̂/γ and the layer kernel K. The liquid is on ξ < 0 and the contact line moves toward
+ξ. Profiles and rotations are one-dimensional Fourier integrals over Q ∈ (0, ∞), computed with the
composite rule of `soft_wetting.analytic.quadrature`; every result comes with an error estimate.

Rotations (radians):
- `rotation`: the ridge-tip rotation φ = −H′(0) (small slope);
- `rotation_exact`: arctan(−H′(0));
- `interface_rotation`: φ_w = −∫T H′ dξ/γ, the traction-weighted wall slope, which is what the
  liquid interface a few ε away from the wall follows (MODEL §5.4).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
from scipy import integrate, optimize

from soft_wetting.analytic.cox_voinov import (
    COX_EQUAL_VISCOSITY_SLOPE,
    cox_function,
    cox_voinov_angle,
    cox_voinov_rotation,
)
from soft_wetting.analytic.quadrature import QuadratureSettings, RulePair, panel_breaks, rule_pair

__all__ = [
    "COX_EQUAL_VISCOSITY_SLOPE",
    "PAPER_ALPHA_S",
    "PAPER_EPS_OVER_ELL",
    "TRACTION_KINDS",
    "QuadratureSettings",
    "RidgeParameters",
    "RidgeResult",
    "RotationCurve",
    "SIParameters",
    "cox_function",
    "cox_voinov_angle",
    "cox_voinov_rotation",
    "delta_cutoff",
    "interface_rotation",
    "interface_rotation_result",
    "layer_kernel",
    "maximum_rotation",
    "profile",
    "profile_result",
    "profile_si",
    "pressure_step_rotation",
    "profiles",
    "ridge_transform",
    "rotation",
    "rotation_curve",
    "rotation_exact",
    "rotation_quad",
    "rotation_result",
    "rotation_si",
    "rotations_under_load",
    "traction",
    "traction_hat",
]

PAPER_ALPHA_S = 0.038
PAPER_EPS_OVER_ELL = 0.125
TRACTION_KINDS = ("phase_field", "gaussian", "delta")

# Below this argument K uses its Taylor series (the closed form loses digits to cancellation in
# sinh 2x − 2x); above it the exponential form, which cannot overflow.
_KERNEL_SERIES_LIMIT = 0.5
_KERNEL_SERIES_TERMS = 10
# Floor of the error estimates: a few ulps of the sum of |terms| (the rule pair cannot see the
# round-off it shares).
_ROUNDOFF = 8.0 * np.finfo(float).eps


# --------------------------------------------------------------------------------------------
# Kernel and tractions
# --------------------------------------------------------------------------------------------

def layer_kernel(x: np.ndarray | float) -> np.ndarray:
    """K(x) = (sinh 2x − 2x)/(cosh 2x + 2x² + 1), x = |q| h_s (MODEL §5.2), for any x ≥ 0.

    K → 1 for a thick layer (half space) and K ≈ (2/3)x³ for a thin film. Uses a series for
    x < 0.5 (relative error < 1e-15) and the form divided by e^{2x}/2 otherwise.
    """
    x = np.abs(np.asarray(x, dtype=float))
    out = np.empty_like(x)
    small = x < _KERNEL_SERIES_LIMIT
    xs = x[small]
    y2 = (2.0 * xs) ** 2
    # sinh y − y = y³ Σ_k y^{2k}/(2k+3)!,  cosh y + y²/2 + 1 = 2 + y² Σ ... written out directly.
    num = np.zeros_like(xs)
    term = np.ones_like(xs) / 6.0
    for k in range(_KERNEL_SERIES_TERMS):
        num += term
        term = term * y2 / ((2 * k + 4) * (2 * k + 5))
    num *= (2.0 * xs) ** 3
    den = np.cosh(2.0 * xs) + 2.0 * xs**2 + 1.0
    out[small] = num / den
    xl = x[~small]
    e2 = np.exp(-2.0 * xl)
    out[~small] = (1.0 - e2 * e2 - 4.0 * xl * e2) / (1.0 + e2 * e2 + (4.0 * xl**2 + 2.0) * e2)
    return out


def _s_over_sinh(s: np.ndarray) -> np.ndarray:
    """s/sinh(s) for s ≥ 0 without 0/0 or overflow."""
    out = np.empty_like(s)
    small = s < 1e-4
    out[small] = 1.0 - s[small] ** 2 / 6.0
    sl = s[~small]
    out[~small] = 2.0 * sl * np.exp(-sl) / (1.0 - np.exp(-2.0 * sl))
    return out


def _phase_field_hat_k(k: np.ndarray) -> np.ndarray:
    """T̂ₙ as a function of k = √2 ε q: π k (4 + k²)/(8 sinh(πk/2)) (MODEL §5.1)."""
    k = np.abs(np.asarray(k, dtype=float))
    return 0.25 * (4.0 + k * k) * _s_over_sinh(0.5 * np.pi * k)


def gaussian_width_matching(eps_over_ell: float) -> float:
    """Standard deviation of the Gaussian with the same second moment as the phase-field traction:
    σ = ε √((π² − 6)/6) ≈ 0.803 ε (from the Q² term of T̂ₙ)."""
    return eps_over_ell * math.sqrt((math.pi**2 - 6.0) / 6.0)


@lru_cache(maxsize=1)
def _log_equivalent_k_cut() -> float:
    """k_c with ∫₀^∞ [T̂ₙ(k) − Θ(k_c − k)] dk/k = 0, i.e. ln k_c = ∫₀^∞ [T̂ₙ(k) − Θ(1 − k)] dk/k."""
    def f(k: float) -> float:
        step = 1.0 if k <= 1.0 else 0.0
        return (float(_phase_field_hat_k(np.array([k]))[0]) - step) / k

    pieces = [(0.0, 1.0), (1.0, 5.0), (5.0, 60.0)]
    return math.exp(sum(integrate.quad(f, a, b, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
                        for a, b in pieces))


def delta_cutoff(eps_over_ell: float) -> float:
    """The default cut-off Q_c of the δ traction: T̂ₙ = 1 for Q ≤ Q_c and 0 above.

    Q_c = k_c/(√2 ε/ℓ) with k_c ≈ 1.95 chosen so that ∫[T̂ₙ − Θ(Q_c − Q)] dQ/Q = 0: the δ traction
    then has the same logarithmic (dissipation-singularity) weight as the phase-field traction of
    the same ε, and the two rotations agree at large V, where φ ∝ ∫ T̂ₙ dQ/Q.
    """
    return _log_equivalent_k_cut() / (math.sqrt(2.0) * eps_over_ell)


def traction_hat(Q: np.ndarray | float, eps_over_ell: float, kind: str = "phase_field",
                 width_over_ell: float | None = None, cutoff: float | None = None) -> np.ndarray:
    """Normalised Fourier transform T̂(q)/γ of the traction, as a function of Q = qℓ.

    kind="phase_field": π k(4+k²)/(8 sinh(πk/2)), k = √2 (ε/ℓ) Q (MODEL §5.1).
    kind="gaussian": exp(−(Q w)²/2) with standard deviation w = width_over_ell (default: the
        second-moment match 0.803 ε/ℓ).
    kind="delta": 1 for |Q| ≤ cutoff, 0 above (default cutoff: `delta_cutoff(eps_over_ell)`).
    All have T̂(0) = γ, i.e. ∫T dξ = γ.
    """
    Q = np.abs(np.asarray(Q, dtype=float))
    if kind == "phase_field":
        return _phase_field_hat_k(math.sqrt(2.0) * eps_over_ell * Q)
    if kind == "gaussian":
        w = gaussian_width_matching(eps_over_ell) if width_over_ell is None else width_over_ell
        return np.exp(-0.5 * (Q * w) ** 2)
    if kind == "delta":
        qc = delta_cutoff(eps_over_ell) if cutoff is None else cutoff
        return np.where(Q <= qc, 1.0, 0.0)
    raise ValueError(f"unknown traction kind {kind!r}; choose from {TRACTION_KINDS}")


def traction(xi: np.ndarray | float, eps_over_ell: float, gamma_ratio: float = 1.0) -> np.ndarray:
    """Phase-field traction T(ξ)/G0 of MODEL §5.1 with ξ in units of ℓ:
    (γ/γ_s)·3/(4√2 ε*)·sech⁴(ξ/(√2 ε*)), ε* = ε/ℓ. Its integral is γ/γ_s."""
    s = np.asarray(xi, dtype=float) / (math.sqrt(2.0) * eps_over_ell)
    sech = 1.0 / np.cosh(np.clip(s, -700.0, 700.0))
    return gamma_ratio * 3.0 / (4.0 * math.sqrt(2.0) * eps_over_ell) * sech**4


# --------------------------------------------------------------------------------------------
# The steady solution
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class RidgeParameters:
    """Dimensionless inputs of the ridge model.

    alpha_s = γ_s/(G0 h_s) = ℓ/h_s; eps_over_ell = ε G0/γ_s; gamma_ratio = γ/γ_s;
    kind, width_over_ell, cutoff: the traction (see `traction_hat`);
    thick_layer: K ≡ 1 (half space, α_s → 0).
    """

    alpha_s: float = PAPER_ALPHA_S
    eps_over_ell: float = PAPER_EPS_OVER_ELL
    gamma_ratio: float = 1.0
    kind: str = "phase_field"
    width_over_ell: float | None = None
    cutoff: float | None = None
    thick_layer: bool = False
    quadrature: QuadratureSettings = field(default_factory=QuadratureSettings)

    def __post_init__(self) -> None:
        if self.kind not in TRACTION_KINDS:
            raise ValueError(f"unknown traction kind {self.kind!r}; choose from {TRACTION_KINDS}")
        if not self.thick_layer and not self.alpha_s > 0.0:
            raise ValueError("alpha_s must be positive (or use thick_layer=True)")
        if not self.eps_over_ell > 0.0:
            raise ValueError("eps_over_ell must be positive")

    def hat(self, Q: np.ndarray) -> np.ndarray:
        return traction_hat(Q, self.eps_over_ell, self.kind, self.width_over_ell, self.cutoff)

    def q_max(self) -> float:
        """Upper end of the Q integrals: where T̂ₙ has dropped to the tail tolerance."""
        tol = self.quadrature.tail_tolerance
        if self.kind == "delta":
            return delta_cutoff(self.eps_over_ell) if self.cutoff is None else self.cutoff
        if self.kind == "gaussian":
            w = gaussian_width_matching(self.eps_over_ell) if self.width_over_ell is None \
                else self.width_over_ell
            return math.sqrt(2.0 * math.log(1.0 / tol)) / w
        def log_hat(k: float) -> float:
            half = 0.5 * math.pi * k
            return (math.log(0.25 * (4.0 + k * k) * 2.0 * half) - half
                    - math.log1p(-math.exp(-2.0 * half)))

        k = optimize.brentq(lambda k: log_hat(k) - math.log(tol), 1.0, 2000.0)
        return k / (math.sqrt(2.0) * self.eps_over_ell)

    def q_min(self, v_max: float) -> float:
        scale = min(1.0, 1.0 / (1.0 + 2.0 * v_max))
        if not self.thick_layer:
            scale = min(scale, self.alpha_s)
        return self.quadrature.q_min_factor * scale

    def extra_breaks(self) -> tuple[float, ...]:
        if self.kind == "delta":
            return (self.q_max(),)
        return ()


def _params(alpha_s: float, eps_over_ell: float, gamma_ratio: float, kind: str,
            width_over_ell: float | None, cutoff: float | None, thick_layer: bool,
            quadrature: QuadratureSettings | None) -> RidgeParameters:
    return RidgeParameters(alpha_s=alpha_s, eps_over_ell=eps_over_ell, gamma_ratio=gamma_ratio,
                           kind=kind, width_over_ell=width_over_ell, cutoff=cutoff,
                           thick_layer=thick_layer,
                           quadrature=quadrature if quadrature is not None
                           else QuadratureSettings())


def ridge_transform(Q: np.ndarray, V: np.ndarray | float, params: RidgeParameters) -> np.ndarray:
    """Ĥ(Q; V)/ℓ² of MODEL §5.3 for Q > 0 (broadcasts Q against V)."""
    Q = np.asarray(Q, dtype=float)
    V = np.asarray(V, dtype=float)
    return params.gamma_ratio * params.hat(Q) * _compliance(Q, V, params)


def _compliance(Q: np.ndarray, V: np.ndarray, params: RidgeParameters) -> np.ndarray:
    """1/[Q² + 2Q(1 − iVQ)/K(Q/α_s)]: the layer's surface response to a unit load of wavenumber
    Q moving at V (MODEL §5.3), whatever the load."""
    inv_k = 1.0 if params.thick_layer else 1.0 / layer_kernel(Q / params.alpha_s)
    return 1.0 / (Q * Q + 2.0 * Q * (1.0 - 1j * V * Q) * inv_k)


def rotations_under_load(V: float, load_hat, q_max: float, alpha_s: float = PAPER_ALPHA_S,
                         gamma_ratio: float = 1.0, *, thick_layer: bool = False,
                         quadrature: QuadratureSettings | None = None
                         ) -> tuple[RidgeResult, RidgeResult]:
    """(−H′(0), φ_w) [rad] of the steady ridge under any load moving at V, with error estimates.

    ``load_hat(Q)`` is the load's transform ∫T e^{−iQξ} dξ normalised to 1 at Q = 0 (complex when
    the load is not symmetric about ξ = 0); the integrals stop at ``q_max``. For the phase-field
    T this is `rotation` and `interface_rotation`; a measured load (a coupled run's wall force,
    `soft_wetting.analysis.wall_load.model_under_load`) tells what the model predicts for the
    load the simulation actually has. With T̂ complex, −H′(0) = (1/π)∫Q Im Ĥ dQ still, and
    φ_w = −∫T H′/∫T = (1/π)∫Q Im(Ĥ T̂*) dQ.
    """
    params = _params(alpha_s, PAPER_EPS_OVER_ELL, gamma_ratio, "phase_field", None, None,
                     thick_layer, quadrature)
    _check_speeds(np.atleast_1d(V))
    q = params.quadrature
    rules = rule_pair(panel_breaks(params.q_min(V), q_max, q.panels_per_decade),
                      q.points_per_panel)

    def integrate_on(nodes: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
        load = np.asarray(load_hat(nodes), dtype=complex)
        h = gamma_ratio * load * _compliance(nodes, np.asarray(V, dtype=float), params)
        return (float(nodes * h.imag @ weights) / math.pi,
                float(nodes * (h * np.conj(load)).imag @ weights) / math.pi)

    fine = integrate_on(rules.fine_nodes, rules.fine_weights)
    coarse = integrate_on(rules.coarse_nodes, rules.coarse_weights)
    return tuple(RidgeResult(np.array(f), np.array(abs(f - c)), rules.evaluations)
                 for f, c in zip(fine, coarse, strict=True))


def _check_speeds(V: np.ndarray) -> None:
    if np.any(~np.isfinite(V)) or np.any(V < 0.0):
        raise ValueError("speeds V must be finite and ≥ 0 (the contact line moves toward +ξ)")


@dataclass(frozen=True, slots=True)
class RidgeResult:
    """A quadrature result: the value, an estimate of its absolute error, and the cost.

    `error` is |fine − coarse| of the embedded rule pair, plus a bound on the truncated tail, plus a
    round-off floor of 8 ulp × Σ w|f|; the first term is the coarse rule's error and so a generous
    bound on the returned (fine) value's error.
    """

    value: np.ndarray
    error: np.ndarray
    evaluations: int


def _rules(params: RidgeParameters, v_max: float, max_width: float = np.inf) -> RulePair:
    q = params.quadrature
    breaks = panel_breaks(params.q_min(v_max), params.q_max(), q.panels_per_decade,
                          params.extra_breaks(), max_width)
    return rule_pair(breaks, q.points_per_panel)


def _rotation_tail_bound(params: RidgeParameters) -> float:
    """Bound of the neglected ∫_{Q_max}^∞ Q|Ĥ| dQ/π ≤ (γ/γ_s) T̂ₙ(Q_max)·L/(π Q_max), with the decay
    length L of T̂ₙ (|D| ≥ Q² and T̂ₙ decays at least exponentially beyond Q_max)."""
    if params.kind == "delta":
        return 0.0
    qmax = params.q_max()
    decay = 2.0 / (math.pi * math.sqrt(2.0) * params.eps_over_ell)
    if params.kind == "gaussian":
        w = gaussian_width_matching(params.eps_over_ell) if params.width_over_ell is None \
            else params.width_over_ell
        decay = 1.0 / (qmax * w * w)
    return params.gamma_ratio * params.quadrature.tail_tolerance * decay / (math.pi * qmax)


def _rotation_integral(V: np.ndarray, params: RidgeParameters, weighted: bool) -> RidgeResult:
    V = np.atleast_1d(np.asarray(V, dtype=float))
    _check_speeds(V)
    rules = _rules(params, float(V.max(initial=0.0)))

    def integrate_on(nodes: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h = ridge_transform(nodes[None, :], V[:, None], params)
        f = nodes[None, :] * h.imag
        if weighted:
            f = f * params.hat(nodes)[None, :]
        return f @ weights / math.pi, np.abs(f) @ weights / math.pi

    fine, magnitude = integrate_on(rules.fine_nodes, rules.fine_weights)
    coarse, _ = integrate_on(rules.coarse_nodes, rules.coarse_weights)
    err = np.abs(fine - coarse) + _rotation_tail_bound(params) + _ROUNDOFF * magnitude
    return RidgeResult(fine, err, rules.evaluations * V.size)


def _shape_like(value: np.ndarray, V: np.ndarray | float) -> np.ndarray | float:
    return float(value[0]) if np.ndim(V) == 0 else value.reshape(np.shape(V))


def rotation_result(V: np.ndarray | float, alpha_s: float = PAPER_ALPHA_S,
                    eps_over_ell: float = PAPER_EPS_OVER_ELL, gamma_ratio: float = 1.0, *,
                    kind: str = "phase_field", width_over_ell: float | None = None,
                    cutoff: float | None = None, thick_layer: bool = False,
                    quadrature: QuadratureSettings | None = None) -> RidgeResult:
    """φ = −H′(0) = (1/π)∫₀^∞ Q Im Ĥ dQ [rad] for each V, with its error estimate (1-D arrays)."""
    p = _params(alpha_s, eps_over_ell, gamma_ratio, kind, width_over_ell, cutoff, thick_layer,
                quadrature)
    return _rotation_integral(np.asarray(V, dtype=float), p, weighted=False)


def rotation(V: np.ndarray | float, alpha_s: float = PAPER_ALPHA_S,
             eps_over_ell: float = PAPER_EPS_OVER_ELL, gamma_ratio: float = 1.0, *,
             kind: str = "phase_field", width_over_ell: float | None = None,
             cutoff: float | None = None, thick_layer: bool = False,
             quadrature: QuadratureSettings | None = None) -> np.ndarray | float:
    """Ridge-tip rotation φ = −H′(0) in radians (small-slope), MODEL §5.4; shape of V."""
    r = rotation_result(V, alpha_s, eps_over_ell, gamma_ratio, kind=kind,
                        width_over_ell=width_over_ell, cutoff=cutoff, thick_layer=thick_layer,
                        quadrature=quadrature)
    return _shape_like(r.value, V)


def rotation_exact(V: np.ndarray | float, alpha_s: float = PAPER_ALPHA_S,
                   eps_over_ell: float = PAPER_EPS_OVER_ELL, gamma_ratio: float = 1.0,
                   **kwargs) -> np.ndarray | float:
    """The exact tip angle arctan(−H′(0)) in radians (the slope is still from the linear model)."""
    phi = rotation(V, alpha_s, eps_over_ell, gamma_ratio, **kwargs)
    return float(np.arctan(phi)) if np.ndim(V) == 0 else np.arctan(phi)


def interface_rotation_result(V: np.ndarray | float, alpha_s: float = PAPER_ALPHA_S,
                              eps_over_ell: float = PAPER_EPS_OVER_ELL, gamma_ratio: float = 1.0,
                              *, kind: str = "phase_field", width_over_ell: float | None = None,
                              cutoff: float | None = None, thick_layer: bool = False,
                              quadrature: QuadratureSettings | None = None) -> RidgeResult:
    """φ_w = −∫T H′ dξ/γ = (1/π)∫₀^∞ Q T̂ₙ Im Ĥ dQ [rad] with its error estimate."""
    p = _params(alpha_s, eps_over_ell, gamma_ratio, kind, width_over_ell, cutoff, thick_layer,
                quadrature)
    return _rotation_integral(np.asarray(V, dtype=float), p, weighted=True)


def interface_rotation(V: np.ndarray | float, alpha_s: float = PAPER_ALPHA_S,
                       eps_over_ell: float = PAPER_EPS_OVER_ELL, gamma_ratio: float = 1.0,
                       **kwargs) -> np.ndarray | float:
    """Interface rotation φ_w in radians: the traction-weighted wall slope (MODEL §5.4). This is
    what the simulation's isoline and force angles compare with."""
    r = interface_rotation_result(V, alpha_s, eps_over_ell, gamma_ratio, **kwargs)
    return _shape_like(r.value, V)


def rotation_quad(V: float, alpha_s: float = PAPER_ALPHA_S,
                  eps_over_ell: float = PAPER_EPS_OVER_ELL, gamma_ratio: float = 1.0, *,
                  weighted: bool = False, kind: str = "phase_field",
                  thick_layer: bool = False) -> tuple[float, float]:
    """Independent cross-check with adaptive `scipy.integrate.quad` on the log panels.

    Returns (φ, abserr) for φ = −H′(0) (weighted=False) or φ_w (weighted=True). Slow; for tests.
    """
    p = _params(alpha_s, eps_over_ell, gamma_ratio, kind, None, None, thick_layer, None)
    breaks = panel_breaks(p.q_min(V), p.q_max(), 2, p.extra_breaks())

    def f(q: float) -> float:
        qa = np.array([q])
        val = q * ridge_transform(qa, V, p).imag[0]
        return float(val * p.hat(qa)[0]) if weighted else float(val)

    total, err = 0.0, 0.0
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        v, e = integrate.quad(f, a, b, epsabs=1e-15, epsrel=1e-12, limit=200)
        total += v
        err += e
    return total / math.pi, err / math.pi


# --------------------------------------------------------------------------------------------
# Curves and maxima
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class RotationCurve:
    """φ(V) on a grid of speeds: tip rotation, exact tip angle, interface rotation (radians)."""

    V: np.ndarray
    phi: np.ndarray
    phi_exact: np.ndarray
    phi_w: np.ndarray
    phi_error: np.ndarray
    phi_w_error: np.ndarray
    evaluations: int


def rotation_curve(V: Sequence[float] | np.ndarray, params: RidgeParameters | None = None
                   ) -> RotationCurve:
    """All three rotations on the speeds V, sharing one set of transform evaluations' rules."""
    p = params if params is not None else RidgeParameters()
    V = np.atleast_1d(np.asarray(V, dtype=float))
    tip = _rotation_integral(V, p, weighted=False)
    wall = _rotation_integral(V, p, weighted=True)
    return RotationCurve(V, tip.value, np.arctan(tip.value), wall.value, tip.error, wall.error,
                         tip.evaluations + wall.evaluations)


def maximum_rotation(params: RidgeParameters | None = None, which: str = "tip",
                     v_bounds: tuple[float, float] = (1e-2, 1e2)) -> tuple[float, float]:
    """(V_max, φ_max [rad]) of the tip rotation (which="tip") or of φ_w (which="interface").

    A 48-point log grid brackets the maximum, then Brent's method on log V refines it to 1e-6.
    """
    p = params if params is not None else RidgeParameters()
    if which not in ("tip", "interface"):
        raise ValueError("which must be 'tip' or 'interface'")
    weighted = which == "interface"
    grid = np.geomspace(*v_bounds, 48)
    vals = _rotation_integral(grid, p, weighted).value
    i = int(np.argmax(vals))
    if i in (0, grid.size - 1):
        raise ValueError(f"the maximum lies at the edge of v_bounds={v_bounds}")

    def neg(logv: float) -> float:
        return -float(_rotation_integral(np.array([math.exp(logv)]), p, weighted).value[0])

    res = optimize.minimize_scalar(neg, bracket=(math.log(grid[i - 1]), math.log(grid[i]),
                                                 math.log(grid[i + 1])),
                                   method="brent", options={"xtol": 1e-6})
    return math.exp(res.x), -float(res.fun)


# --------------------------------------------------------------------------------------------
# Profiles
# --------------------------------------------------------------------------------------------

def _profile_on(xi: np.ndarray, V: np.ndarray, params: RidgeParameters, nodes: np.ndarray,
                weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The profile sums and Σ w|Ĥ| (per speed, for the round-off floor)."""
    h = ridge_transform(nodes[None, :], V[:, None], params) * weights[None, :]
    phase = np.outer(nodes, xi)
    cos, sin = np.cos(phase), np.sin(phase)
    if params.thick_layer:
        cos -= 1.0
    return (h.real @ cos - h.imag @ sin) / math.pi, np.abs(h).sum(axis=1) / math.pi


def profile_result(xi: np.ndarray | Sequence[float], V: np.ndarray | Sequence[float] | float,
                   params: RidgeParameters | None = None) -> RidgeResult:
    """H(ξ)/ℓ for each speed (rows) and position (columns), with the error estimate per entry.

    With thick_layer=True the half-space displacement is defined only up to a constant
    (it diverges logarithmically), and H(ξ) − H(0) is returned.
    """
    p = params if params is not None else RidgeParameters()
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    V = np.atleast_1d(np.asarray(V, dtype=float))
    _check_speeds(V)
    span = float(np.max(np.abs(xi), initial=0.0))
    max_width = p.quadrature.phase_per_panel / span if span > 0.0 else np.inf
    rules = _rules(p, float(V.max(initial=0.0)), max_width)
    fine, magnitude = _profile_on(xi, V, p, rules.fine_nodes, rules.fine_weights)
    coarse, _ = _profile_on(xi, V, p, rules.coarse_nodes, rules.coarse_weights)
    tail = _rotation_tail_bound(p) * p.q_max()
    floor = _ROUNDOFF * (2.0 if p.thick_layer else 1.0) * magnitude[:, None]
    return RidgeResult(fine, np.abs(fine - coarse) + tail + floor, rules.evaluations * V.size)


def profiles(xi: np.ndarray | Sequence[float], speeds: Sequence[float] | np.ndarray,
             alpha_s: float = PAPER_ALPHA_S, eps_over_ell: float = PAPER_EPS_OVER_ELL,
             gamma_ratio: float = 1.0, **kwargs) -> np.ndarray:
    """H(ξ)/ℓ, shape (len(speeds), len(xi)); keyword arguments as in `RidgeParameters`."""
    if kwargs.get("quadrature", 0) is None:
        kwargs.pop("quadrature")
    p = replace(RidgeParameters(), alpha_s=alpha_s, eps_over_ell=eps_over_ell,
                gamma_ratio=gamma_ratio, **kwargs)
    return profile_result(xi, speeds, p).value


def profile(xi: np.ndarray | Sequence[float], V: float, alpha_s: float = PAPER_ALPHA_S,
            eps_over_ell: float = PAPER_EPS_OVER_ELL, gamma_ratio: float = 1.0,
            **kwargs) -> np.ndarray:
    """Steady surface displacement H(ξ)/ℓ toward the fluid at speed V (liquid on ξ < 0, contact
    line moving toward +ξ). Keyword arguments as in `RidgeParameters` (kind, thick_layer, …)."""
    if np.ndim(V) != 0:
        raise ValueError("profile takes one speed; use profiles() for several")
    return profiles(xi, [float(V)], alpha_s, eps_over_ell, gamma_ratio, **kwargs)[0]


def pressure_step_rotation(V: float, pressure_over_g0: float,
                           params: RidgeParameters | None = None, which: str = "tip") -> float:
    """The rotation (rad) that a pressure step at the contact line adds to the model's: the
    wetted side ξ < 0 pushed onto the wall by `pressure_over_g0` (Δp/G0) more than the other.

    The model loads the wall with the interface's pull alone. In a channel or tube the liquid
    behind a pushed meniscus is at the Laplace pressure above the fluid ahead, and that pressure
    presses the wetted wall down. The step is a superposition of line loads, so the slope it
    makes at ξ is Δp times the height G(ξ) that a unit line load makes there (reciprocity):
    −H′_step(0) = −(Δp/G0)·G(0)/ℓ for the tip, and −(Δp/G0)·∫Tₙ G dξ/ℓ for φ_w, where G is the
    model's ridge per unit γ (the step taken as smooth as the interface's traction). A positive
    Δp lowers the wall behind the contact line, so it reduces the rotation.
    """
    p = params if params is not None else RidgeParameters()
    if which not in ("tip", "interface"):
        raise ValueError("which must be 'tip' or 'interface'")
    _check_speeds(np.atleast_1d(float(V)))
    rules = _rules(p, float(V))
    Q, w = rules.fine_nodes, rules.fine_weights
    unit = ridge_transform(Q, V, p) / p.gamma_ratio
    if which == "interface":
        unit = unit * p.hat(Q)
    return -pressure_over_g0 * float(unit.real @ w) / math.pi


# --------------------------------------------------------------------------------------------
# SI convenience
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class SIParameters:
    """Physical inputs in SI: G0 [Pa], η_s [Pa s], γ and γ_s [N/m], h_s and ε [m]."""

    shear_modulus: float = 1.0e3
    solid_viscosity: float = 3.0
    surface_tension: float = 0.038
    solid_surface_tension: float = 0.038
    thickness: float = 1.0e-3
    interface_width: float = 4.75e-6

    @property
    def ell(self) -> float:
        """Elastocapillary length ℓ = γ_s/G0 [m]."""
        return self.solid_surface_tension / self.shear_modulus

    @property
    def velocity_scale(self) -> float:
        """v_ℓ = γ_s/η_s [m/s]."""
        return self.solid_surface_tension / self.solid_viscosity

    def ridge_parameters(self, **kwargs) -> RidgeParameters:
        return RidgeParameters(alpha_s=self.ell / self.thickness,
                               eps_over_ell=self.interface_width / self.ell,
                               gamma_ratio=self.surface_tension / self.solid_surface_tension,
                               **kwargs)


def rotation_si(v: np.ndarray | float, si: SIParameters | None = None,
                which: str = "tip") -> np.ndarray | float:
    """Rotation [rad] at contact-line speed v [m/s]: which = "tip" (−H′(0)), "exact"
    (arctan(−H′(0))) or "interface" (φ_w)."""
    si = si if si is not None else SIParameters()
    p = si.ridge_parameters()
    V = np.asarray(v, dtype=float) / si.velocity_scale
    if which == "interface":
        val = _rotation_integral(V, p, weighted=True).value
    elif which in ("tip", "exact"):
        val = _rotation_integral(V, p, weighted=False).value
        if which == "exact":
            val = np.arctan(val)
    else:
        raise ValueError("which must be 'tip', 'exact' or 'interface'")
    return _shape_like(val, v)


def profile_si(x: np.ndarray | Sequence[float], v: float, si: SIParameters | None = None
               ) -> np.ndarray:
    """Surface displacement H [m] toward the fluid at positions x [m] (co-moving, contact line at
    0, liquid on x < 0) for contact-line speed v [m/s]."""
    si = si if si is not None else SIParameters()
    xi = np.asarray(x, dtype=float) / si.ell
    return si.ell * profile_result(xi, [v / si.velocity_scale], si.ridge_parameters()).value[0]
