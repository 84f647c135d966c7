"""Pure UFL forms of the incompressible Kelvin–Voigt layer with surface tension (MODEL §3.2, §4).

Scaled units: length ℓ = γ_s/G0, time τ = η_s/G0, stress G0. The constitutive law is

    σ = −p I + 2 ε(d) + 2 η ε(ḋ),      div d = 0,

with η = 1 for Kelvin–Voigt and η = 0 for the elastic case (same forms). Everything is assembled on
the fixed *reference* mesh (MODEL §3.3). Two geometries share the code through `Kinematics`:

* ``planar``: plane strain in (x, y). Its free surface is either the top y = h_s of a flat layer
  with the fluid above it (orientation ``"layer"``, the default: s = x, H = d_y), or the wall
  x = R of a channel with the fluid at x < R (orientation ``"wall"``, as in the tube);
* ``axisymmetric``: (r, z) with x[0] = r, x[1] = z, weight r, hoop strain d_r/r, the free surface
  is the inner radius r = R, the fluid inside it, s = z and H = −d_r (orientation ``"wall"``).

Solid surface tension γ_s (scaled: γ* = γ_s/(G0 ℓ), 1 unless γ_s = 0) enters as the variation of
γ_s·|Γ| about the reference surface Γ₀: a load ``surface_tension_load`` (the first variation,
γ*∫div_Γ ψ, the Laplace pressure of a curved Γ₀) and a stiffness ``surface_tension_stiffness``
(the second variation). The stiffness is evaluated at the *new* displacement d^{n+1} = d^n + Δt ḋ,
which is the Bänsch/Dziuk semi-implicit treatment (MODEL §4) in the linear setting: the capillary
operator is implicit, so it imposes no step limit. Two variants:

* ``"linearised"`` (default): the exact Hessian of the reference area, for a flat line
  γ*∫(n·∂_s d)(n·∂_s ψ) ds, plus the hoop cross terms γ*∫[d_r t·∂_sψ + ψ_r t·∂_s d] ds in the tube.
  This is the operator of the analytical model (σ_nn = T + γ_s H″) and reproduces it exactly.
* ``"dziuk"``: MODEL §4's γ*∫[∂_s d·∂_s ψ + d_r ψ_r/r²] r ds, which also stiffens tangential
  surface stretching (a discretisation artefact of the moving-mesh scheme, O(d_t) here).
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl

GEOMETRY_KINDS = ("planar", "axisymmetric")
ORIENTATIONS = ("layer", "wall")  # free surface y = h_s facing +y, or x[0] = R facing -x[0]
SURFACE_TENSION_FORMS = ("linearised", "dziuk")
TRACTION_KINDS = ("phase_field", "gaussian", "uniform", "none")


@dataclass(frozen=True)
class Kinematics:
    """Differential operators of one geometry on the reference mesh (planar or axisymmetric)."""

    kind: str
    x: ufl.SpatialCoordinate
    orientation: str | None = None  # None: "wall" in the tube, "layer" in plane strain

    def __post_init__(self) -> None:
        object.__setattr__(self, "orientation", surface_orientation(self.kind, self.orientation))

    @property
    def axisymmetric(self) -> bool:
        return self.kind == "axisymmetric"

    @property
    def weight(self):
        """The volume/surface weight: r in the tube (2π dropped), 1 in plane strain."""
        return self.x[0] if self.axisymmetric else 1

    @property
    def wall_index(self) -> int:
        """Component of the coordinate along the wall (x of a flat layer, z or y along a wall)."""
        return 1 if self.orientation == "wall" else 0

    @property
    def wall_coordinate(self):
        return self.x[self.wall_index]

    @property
    def toward_fluid(self) -> ufl.core.expr.Expr:
        """Unit vector from the solid into the fluid on the free surface (−e_r / −e_x or +e_y)."""
        return ufl.as_vector((-1.0, 0.0)) if self.orientation == "wall" else ufl.as_vector(
            (0.0, 1.0))

    def grad(self, u):
        """Full 3×3 gradient in the tube (order r, z, θ), plain 2×2 gradient in plane strain."""
        if not self.axisymmetric:
            return ufl.grad(u)
        g = ufl.grad(u)
        return ufl.as_tensor([[g[0, 0], g[0, 1], 0], [g[1, 0], g[1, 1], 0],
                              [0, 0, u[0] / self.x[0]]])

    def eps(self, u):
        g = self.grad(u)
        return ufl.sym(g)

    def div(self, u):
        return ufl.tr(self.grad(u))

    def wall_derivative(self, u):
        """∂u/∂s along the wall direction (the frame translation direction)."""
        return ufl.grad(u)[:, self.wall_index]


def surface_orientation(kind: str, orientation: str | None) -> str:
    """The orientation of the free surface: checked, with the default of each geometry."""
    if kind not in GEOMETRY_KINDS:
        raise ValueError(f"geometry kind {kind!r} not in {GEOMETRY_KINDS}")
    if orientation is None:
        return "wall" if kind == "axisymmetric" else "layer"
    if orientation not in ORIENTATIONS:
        raise ValueError(f"surface orientation {orientation!r} not in {ORIENTATIONS}")
    if kind == "axisymmetric" and orientation != "wall":
        raise ValueError("the axisymmetric layer is the tube wall: orientation must be 'wall'")
    return orientation


def _tangent(n):
    return ufl.as_vector((-n[1], n[0]))


def surface_tension_stiffness(kin: Kinematics, d, psi, n, gamma, ds, form: str = "linearised"):
    """Second variation of γ*|Γ| about the reference surface, bilinear in (d, ψ)."""
    if form not in SURFACE_TENSION_FORMS:
        raise ValueError(f"surface tension form {form!r} not in {SURFACE_TENSION_FORMS}")
    t = _tangent(n)
    dsd = ufl.grad(d) * t
    dspsi = ufl.grad(psi) * t
    if form == "dziuk":
        integrand = ufl.inner(dsd, dspsi)
        if kin.axisymmetric:
            integrand += d[0] * psi[0] / kin.x[0] ** 2
        return gamma * integrand * kin.weight * ds
    integrand = ufl.dot(dsd, n) * ufl.dot(dspsi, n)
    if kin.axisymmetric:
        integrand += (d[0] * ufl.dot(dspsi, t) + psi[0] * ufl.dot(dsd, t)) / kin.x[0]
    return gamma * integrand * kin.weight * ds


def surface_tension_load(kin: Kinematics, psi, n, gamma, ds):
    """First variation γ*∫div_Γ ψ on Γ₀ (moved to the right-hand side with a minus sign)."""
    t = _tangent(n)
    div_gamma = ufl.dot(ufl.grad(psi) * t, t)
    if kin.axisymmetric:
        div_gamma += psi[0] / kin.x[0]
    return -gamma * div_gamma * kin.weight * ds


def traction_profile(kind: str, xi, *, eps_over_ell: float = 0.125, gamma_ratio: float = 1.0,
                     width: float = 0.125, pressure: float = 0.0):
    """Normal traction (toward the fluid, in units of G0) as a UFL function of ξ = s − s_c(t).

    ``phase_field``: (γ/γ_s) 3/(4√2 ε) sech⁴(ξ/(√2 ε)) (MODEL §5.1, ∫T dξ = γ/γ_s);
    ``gaussian``: the same total force, exp(−ξ²/2w²)/(√(2π) w); ``uniform``: a constant
    ``pressure`` (positive pulls toward the fluid); ``none``: 0.
    """
    if kind == "phase_field":
        a = xi / (2.0**0.5 * eps_over_ell)
        sech2 = 4.0 / (ufl.exp(a) + ufl.exp(-a)) ** 2
        return gamma_ratio * 3.0 / (4.0 * 2.0**0.5 * eps_over_ell) * sech2**2
    if kind == "gaussian":
        return gamma_ratio * ufl.exp(-(xi**2) / (2.0 * width**2)) / ((2.0 * 3.141592653589793)
                                                                     ** 0.5 * width)
    if kind == "uniform":
        return pressure + 0.0 * xi
    if kind == "none":
        return 0.0 * xi
    raise ValueError(f"traction kind {kind!r} not in {TRACTION_KINDS}")


def elastic_viscous_stress_form(kin: Kinematics, elastic, rate, psi, eta, dx):
    """∫[2ε(elastic) + 2η ε(rate)]:ε(ψ) w dx."""
    return (2.0 * ufl.inner(kin.eps(elastic), kin.eps(psi))
            + 2.0 * eta * ufl.inner(kin.eps(rate), kin.eps(psi))) * kin.weight * dx


def time_step_forms(kin: Kinematics, trial, test, history_rate, load_vector, eta, rate_coeff,
                    gamma, n, dx, ds_surface, surface_form: str = "linearised",
                    reference_tension: bool = True):
    """Bilinear and linear forms of one implicit step for the unknowns (d^{n+1}, p^{n+1}).

    The rate is ḋ ≈ rate_coeff·d^{n+1} + history_rate (backward Euler: rate_coeff = 1/Δt,
    history_rate = −d^n/Δt; BDF2 adds the d^{n−1} term). ``load_vector`` is the prescribed traction
    vector on the free surface (a UFL vector). The left-hand side depends on Δt only through the
    Constant ``rate_coeff``, so it is reassembled only when the step changes.
    """
    d, p = trial
    psi, q = test
    a = (2.0 * (1.0 + eta * rate_coeff) * ufl.inner(kin.eps(d), kin.eps(psi)) * kin.weight * dx
         - p * kin.div(psi) * kin.weight * dx - q * kin.div(d) * kin.weight * dx
         + surface_tension_stiffness(kin, d, psi, n, gamma, ds_surface, surface_form))
    L = (-2.0 * eta * ufl.inner(kin.eps(history_rate), kin.eps(psi)) * kin.weight * dx
         + ufl.dot(load_vector, psi) * kin.weight * ds_surface)
    if reference_tension:
        L += surface_tension_load(kin, psi, n, gamma, ds_surface)
    return a, L


def comoving_forms(kin: Kinematics, trial, test, speed, load_vector, eta, gamma, n, dx,
                   ds_surface, h, surface_form: str = "linearised", reference_tension: bool = True,
                   supg: bool = True):
    """Steady ridge under a traction moving at constant speed V, in the translating reference frame.

    Unknowns (D, W, p): the displacement D(ξ, ·), the material velocity W = ḋ and the pressure, on
    a reference layer that translates with the load, so that the material moves through it at
    −V e_s and ḋ = ∂_t d − V ∂_s d = −V ∂_s D in the steady state (exact; MODEL §4 "Frame choice").

    * Momentum (tested with the W-slot test function, so that Dirichlet data on W replace momentum
      rows): ∫[2ε(D) + 2η ε(W)]:ε(ψ) − p div ψ + γ_s stiffness(D, ψ) = ∫T·ψ.
    * Transport (tested with the D-slot test function χ, so that the inflow condition D = 0 replaces
      transport rows): (−V ∂_s D − W) = 0, with streamline-upwind Petrov–Galerkin weighting
      χ + δ(−V ∂_s χ), δ = h/(4|V|) (h/2 per P2 node spacing, the classical SUPG choice for
      advection-dominated transport). ε(∂_s D) never appears: with C⁰ elements the second
      derivatives are broken and that form would be inconsistent; here only first derivatives of D
      enter, and the SUPG term multiplies the strong residual, which vanishes for the exact
      solution, so it is consistent at any h. It removes the odd–even oscillations that plain
      Galerkin produces for a pure first-order transport equation with an inflow condition.
    * Incompressibility: −∫ q div D = 0 (then div W = −V ∂_s div D = 0 too).

    For V = 0 the transport rows give W = 0 and the problem is the static elastic ridge.
    """
    D, W, p = trial
    chi, psi, q = test
    momentum = (elastic_viscous_stress_form(kin, D, W, psi, eta, dx)
                - p * kin.div(psi) * kin.weight * dx
                + surface_tension_stiffness(kin, D, psi, n, gamma, ds_surface, surface_form))
    residual = -speed * kin.wall_derivative(D) - W
    weight_fn = chi
    if supg:
        delta = h / (4.0 * abs(float(speed))) if float(speed) != 0.0 else 0.0
        weight_fn = chi + delta * (-speed) * kin.wall_derivative(chi)
    transport = ufl.dot(residual, weight_fn) * kin.weight * dx
    continuity = -q * kin.div(D) * kin.weight * dx
    a = momentum + transport + continuity
    L = ufl.dot(load_vector, psi) * kin.weight * ds_surface
    if reference_tension:
        L += surface_tension_load(kin, psi, n, gamma, ds_surface)
    return a, L
