"""Pure UFL forms of the geometrically nonlinear (finite-strain) Kelvin–Voigt wall.

Total Lagrangian: everything is integrated on the fixed reference mesh (coordinates X, weight R in
the tube), the unknowns are the displacement d and a pressure p, F = I + Grad d (3×3 in the tube,
F_θθ = 1 + d_r/R the hoop stretch), J = det F. Scaled units as in `forms` (G0 = 1, ℓ = 1, τ = 1).

* Elasticity: incompressible neo-Hookean, the energy ½(tr C − 3) − (1 + p) ln J per reference
  volume, whose first Piola stress is P_e = F − (1 + p) F^{-T}. It vanishes at F = I, p = 0, and
  linearises to 2ε(d) − p I, the stress of the linear layer; the constraint is ln J = 0 (J = 1),
  tested with −q, which linearises to −q div d. Hence the finite residual differs from the linear
  one only at second order in the load (tested: finite − linear ∝ load²).
* Kelvin–Voigt viscosity on the rate of deformation: σ_v = 2η D, D = sym(Ḟ F^{-1}), pulled back
  as P_v = J σ_v F^{-T} (the Piola transform of a Cauchy stress); Ḟ = Grad ḋ with ḋ the discrete
  rate of the time scheme. It linearises to 2η ε(ḋ).
* Solid surface tension on the current surface: the energy γ∫|da| of the deformed free surface,
  da = |F t₀| λ_θ W ds₀ (t₀ the reference unit tangent, λ_θ = 1 + d_r/R the hoop stretch in the
  tube, 1 in plane strain, W the weight). Its first variation (written out, so that manufactured
  data can evaluate it at an exact solution) is
  γ∫[(F t₀)·(Grad ψ t₀)/|F t₀| λ_θ + |F t₀| ψ_r/R] W ds₀; at d = 0 it is the linear layer's
  γ∫div_Γ ψ and its second variation the "linearised" stiffness of `forms`.
* Loads: a traction given per *current* area (the coupler's traction) is scaled by the surface
  Jacobian |F t₀| λ_θ; a prescribed traction of `forms.traction_profile` is a dead load per
  reference length along the fixed direction toward the fluid (the meniscus pulls with its total
  force γ in a fixed direction whatever the wall does: the vertical force of the Neumann
  construction); a nodal force (the coupler's reaction on the moved fluid mesh) is already the
  force on the current wall and is added as is by the layer.
"""

from __future__ import annotations

import ufl

from soft_wetting.solid.forms import Kinematics, _tangent

# Quadrature degree of the nonlinear forms (F^{-1}, ln J and |F t| are not polynomials; P2
# gradients are P1, and degree 4 integrates the linearised forms exactly; the manufactured test
# converges at the P2 orders with it).
QUADRATURE_DEGREE = 4


def deformation_gradient(kin: Kinematics, d):
    """F = I + Grad d (3×3 with the hoop stretch in the tube)."""
    g = kin.grad(d)
    return ufl.Identity(g.ufl_shape[0]) + g


def first_piola(kin: Kinematics, d, p, rate, eta):
    """P = F − (1 + p) F^{-T} + J·2η sym(Ḟ F^{-1}) F^{-T} (elastic + Kelvin–Voigt)."""
    F = deformation_gradient(kin, d)
    Finv = ufl.inv(F)
    P = F - (1.0 + p) * Finv.T
    if eta is not None:
        Fdot = kin.grad(rate)
        D = ufl.sym(Fdot * Finv)
        P = P + ufl.det(F) * 2.0 * eta * D * Finv.T
    return P


def surface_jacobian(kin: Kinematics, d, n):
    """Current over reference area of the free surface: |F t₀| λ_θ (λ_θ = 1 in plane strain)."""
    t = _tangent(n)
    stretched = t + ufl.grad(d) * t
    jac = ufl.sqrt(ufl.dot(stretched, stretched))
    if kin.axisymmetric:
        jac = jac * (1.0 + d[0] / kin.x[0])
    return jac


def surface_tension_residual(kin: Kinematics, d, psi, n, gamma, ds):
    """First variation of γ∫|da| on the current surface in the direction ψ."""
    t = _tangent(n)
    stretched = t + ufl.grad(d) * t
    length = ufl.sqrt(ufl.dot(stretched, stretched))
    hoop = (1.0 + d[0] / kin.x[0]) if kin.axisymmetric else 1.0
    integrand = ufl.dot(stretched, ufl.grad(psi) * t) / length * hoop
    if kin.axisymmetric:
        integrand += length * psi[0] / kin.x[0]
    return gamma * integrand * kin.weight * ds


def step_residual(kin: Kinematics, d, p, psi, q, rate, eta, gamma, n, dx, ds_surface,
                  dead_load, current_traction=None):
    """Residual of one implicit step in (d^{n+1}, p^{n+1}), zero at the solution.

    ``rate``: the discrete ḋ^{n+1} (a UFL vector linear in d); ``dead_load``: a traction vector
    per reference length; ``current_traction``: a traction vector per current length (or None).
    """
    R = (ufl.inner(first_piola(kin, d, p, rate, eta), kin.grad(psi)) * kin.weight * dx
         - q * ufl.ln(ufl.det(deformation_gradient(kin, d))) * kin.weight * dx
         + surface_tension_residual(kin, d, psi, n, gamma, ds_surface)
         - ufl.dot(dead_load, psi) * kin.weight * ds_surface)
    if current_traction is not None:
        R -= (ufl.dot(current_traction, psi) * surface_jacobian(kin, d, n) * kin.weight
              * ds_surface)
    return R
