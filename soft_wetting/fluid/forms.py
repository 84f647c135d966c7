"""Pure-UFL forms of the two-phase fluid: Cahn-Hilliard (c, μ) with Stokes / Navier-Stokes (u, p).

Conventions of MODEL.md §3.1 in scaled units (length ℓ, time τ, stress G0): c ∈ [-1, 1] (+1 liquid,
-1 ambient), W(c) = (1 - c²)²/4, σ̃ = 3γ/(2√2), μ = σ̃ (W'(c)/ε - ε Δc), Korteweg stress
σ_K = σ̃ [(ε|∇c|²/2 + W/ε) I - ε ∇c⊗∇c] with ∇·σ_K = μ∇c.

Coordinates: x[0] = r (or x), x[1] = z (or y). Axisymmetric forms carry the weight r (the 2π is
dropped everywhere) and the hoop terms; planar forms carry neither. Nothing here touches PETSc, so
the forms can be inspected and tested without a solver.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import ufl

CAPILLARY_FORMS = ("potential", "korteweg")


@dataclass(frozen=True, slots=True)
class FluidCoefficients:
    """Scaled material numbers of the fluid (all in units of ℓ, τ, G0).

    Attributes:
        surface_tension: γ/γ_s (the tension unit is G0 ℓ = γ_s).
        width: ε/ℓ.
        mobility: M η_s/ℓ².
        viscosity_liquid, viscosity_ambient: η/η_s of the phases c = +1 and c = -1.
        density_liquid, density_ambient: ρ ℓ² G0/η_s² (only used with inertia).
        gravity: g ρ-free, scaled as g η_s²/(G0² ℓ); acts along -x[1].
        contact_angle_deg: equilibrium angle θ measured in the liquid (90: natural ∂_n c = 0).
        axisymmetric: weights r and hoop terms on.
        inertia: Navier-Stokes instead of Stokes.
        capillary_form: "potential" (μ∇c in the bulk, σ_K n on the wall, MODEL §12) or
            "korteweg" (the bulk stress σ_K:∇ψ).
    """

    surface_tension: float
    width: float
    mobility: float
    viscosity_liquid: float
    viscosity_ambient: float
    density_liquid: float = 0.0
    density_ambient: float = 0.0
    gravity: float = 0.0
    contact_angle_deg: float = 90.0
    axisymmetric: bool = True
    inertia: bool = False
    capillary_form: str = "potential"

    def __post_init__(self) -> None:
        if self.capillary_form not in CAPILLARY_FORMS:
            raise ValueError(f"capillary_form={self.capillary_form!r}; allowed: {CAPILLARY_FORMS}")

    @property
    def sigma_tilde(self) -> float:
        """σ̃ = 3γ/(2√2): the 1-D profile tanh(x/(√2ε)) then carries tension γ."""
        return 3.0 * self.surface_tension / (2.0 * math.sqrt(2.0))


# ---------------------------------------------------------------------------- operators


def radius(mesh) -> ufl.core.expr.Expr:
    """The radial coordinate x[0]."""
    return ufl.SpatialCoordinate(mesh)[0]


def weight(mesh, axisymmetric: bool):
    """The measure weight: r for axisymmetric (2π dropped), 1 for planar."""
    return radius(mesh) if axisymmetric else 1.0


def grad_vector(u, axisymmetric: bool):
    """∇u as a 3×3 tensor in (r, z, θ) order (axisymmetric), else the 2×2 planar gradient."""
    g = ufl.grad(u)
    if not axisymmetric:
        return g
    r = radius(ufl.domain.extract_unique_domain(u))
    return ufl.as_tensor([[g[0, 0], g[0, 1], 0.0],
                          [g[1, 0], g[1, 1], 0.0],
                          [0.0, 0.0, u[0] / r]])


def grad_scalar(c, axisymmetric: bool):
    """∇c padded to the tensor order of grad_vector."""
    g = ufl.grad(c)
    if not axisymmetric:
        return g
    return ufl.as_vector([g[0], g[1], 0.0])


def div_vector(u, axisymmetric: bool):
    """∇·u; axisymmetric: u_r,r + u_z,z + u_r/r."""
    d = ufl.div(u)
    if axisymmetric:
        d = d + u[0] / radius(ufl.domain.extract_unique_domain(u))
    return d


def sym_grad(u, axisymmetric: bool):
    g = grad_vector(u, axisymmetric)
    return 0.5 * (g + g.T)


def cell_quadrature_degree(coeffs: FluidCoefficients) -> int:
    """The cell quadrature degree of the step's forms: exact for each polynomial term.

    UFL's estimate counts every component of the mixed (c, μ, u, p) state at the mixed
    element's degree 2, so the double well's c³ϑ alone is estimated at 8 (planar; 9 with the
    weight r), where P1 c makes it 4. The highest true degrees with P1 (c, μ, p), P2 u and
    affine cells: c³ξ and its Jacobian 3c²δc ξ (4); with the Korteweg form the double well
    W(c) against ∇ψ (5); with inertia ρ(c)(∇u·u)·ψ (6); the weight r adds one. The hoop
    terms' 1/r and the clipped viscosity are not polynomials at any degree, so with r the
    stated degree is an approximation there (what it changes, and what it saves:
    tests/fem/test_fluid_quadrature.py, docs/fluid.md "The quadrature of the step's forms").
    """
    degree = 4
    if coeffs.capillary_form == "korteweg":
        degree = 5
    if coeffs.inertia:
        degree = 6
    return degree + (1 if coeffs.axisymmetric else 0)


# ------------------------------------------------------------------------ phase field


def double_well(c):
    """W(c) = (1 - c²)²/4."""
    return 0.25 * (1.0 - c**2) ** 2


def double_well_derivative(c):
    """W'(c) = c³ - c."""
    return c**3 - c


def wall_energy_derivative(c, coeffs: FluidCoefficients):
    """γ_fs'(c) of the wall energy γ_fs(c) = const - (γ cos θ/2)(3c - c³)/2 (Young's angle θ).

    With it the natural condition is σ̃ ε ∂_n c = -γ_fs'(c); at θ = 90° it vanishes (∂_n c = 0).
    """
    cos_theta = math.cos(math.radians(coeffs.contact_angle_deg))
    return -0.75 * coeffs.surface_tension * cos_theta * (1.0 - c**2)


def energy_density(c, coeffs: FluidCoefficients):
    """f(c) = σ̃ (ε|∇c|²/2 + W(c)/ε): the isotropic part of σ_K and the free-energy density."""
    eps = coeffs.width
    return coeffs.sigma_tilde * (0.5 * eps * ufl.inner(ufl.grad(c), ufl.grad(c))
                                 + double_well(c) / eps)


def korteweg_stress(c, coeffs: FluidCoefficients):
    """σ_K in the tensor order of grad_vector (axisymmetric: the θθ entry is f(c))."""
    gc = grad_scalar(c, coeffs.axisymmetric)
    dim = 3 if coeffs.axisymmetric else 2
    return (energy_density(c, coeffs) * ufl.Identity(dim)
            - coeffs.sigma_tilde * coeffs.width * ufl.outer(gc, gc))


def korteweg_wall_traction(c, n, coeffs: FluidCoefficients):
    """σ_K n on a boundary with in-plane normal n: σ̃[f n - ε (∂_n c) ∇c]."""
    return (energy_density(c, coeffs) * n
            - coeffs.sigma_tilde * coeffs.width * ufl.dot(ufl.grad(c), n) * ufl.grad(c))


def wetting_wall_traction(c, n, coeffs: FluidCoefficients):
    """σ_K n on a wall whose phase field obeys the wetting condition σ̃ε ∂_n c = −γ_fs′(c).

    The condition supplies ∂_n c; only the tangential gradient ∇_Γ c is taken from the field.
    The discrete ∂_n c, which the natural (weak) condition leaves O(h) wrong, would otherwise
    add a tangential force −σ̃ε (∂_n c) ∇_Γ c under every moving contact line (measured 0.45°
    of force rotation at h = 0.8ε, V̄ = 0.1: docs/coupled.md). At θ = 90° this is f(c) n with
    |∇c|² = |∇_Γ c|², the traction of MODEL §5.1.
    """
    sig, eps = coeffs.sigma_tilde, coeffs.width
    grad_c = ufl.grad(c)
    along = grad_c - ufl.dot(grad_c, n) * n
    dn_c = -wall_energy_derivative(c, coeffs) / (sig * eps)
    f = sig * (0.5 * eps * (ufl.dot(along, along) + dn_c**2) + double_well(c) / eps)
    return f * n - sig * eps * dn_c * (along + dn_c * n)


def phase_interpolation(c, liquid, ambient):
    """A property that is `liquid` at c = +1 and `ambient` at c = -1, clipped to that range."""
    c_clip = ufl.max_value(ufl.min_value(c, 1.0), -1.0)
    return 0.5 * (1.0 + c_clip) * liquid + 0.5 * (1.0 - c_clip) * ambient


# ----------------------------------------------------------------------------- residual


@dataclass(frozen=True, slots=True)
class StepData:
    """The coefficients a time step needs besides the unknowns.

    Attributes:
        c_old, u_old: the accepted state at t^n (u_old only matters with inertia).
        mesh_velocity: w, the ALE mesh velocity (a vector function or None for a fixed mesh).
        dt: a dolfinx Constant (or float) holding Δt.
        ds_wall: the measure over the walls that carry the wall energy (None: no wall energy).
        ds_outlet: the do-nothing outflow measure (None: no outflow).
        ds_inlet: the inflow measure, where liquid (c = +1) enters (None: no inflow).
        inlet_pressure: None (the inflow velocity is imposed), or a Constant p_in: the inlet is
            then open, with the do-nothing traction η ∂_n u - p n = -p_in n (a pressure-driven
            inflow, as from a reservoir: `fluid.reservoir`).
        conservative_ale: the time derivative is (∫_{Ω^{n+1}} c ϑ - ∫_{Ω^n} c^n ϑ)/Δt with the
            term -∫ c ∇·w ϑ (the moving test functions' Jacobian); the form then holds only
            ∫ c ϑ/Δt and the caller subtracts the vector ∫_{Ω^n} c^n ϑ/Δt assembled on the old
            mesh (`old_mass_form`). ∫c is then conserved on a moving mesh as on a fixed one.
        rate: None (backward Euler: the form holds ∫ c ϑ/Δt), or a Constant c₀, the coefficient
            of c^{n+1} in the scheme's rate c₀c^{n+1} + c₁c^n + c₂c^{n−1} (`time_scheme`; BDF2);
            the form then holds ∫ c₀ c ϑ and the caller adds the old levels' vectors. Only with
            `conservative_ale` (the old levels live on their own meshes).
    """

    c_old: object
    u_old: object
    mesh_velocity: object
    dt: object
    ds_wall: object = None
    ds_outlet: object = None
    ds_inlet: object = None
    inlet_pressure: object = None
    conservative_ale: bool = False
    rate: object = None

    def __post_init__(self):
        if self.rate is not None and not self.conservative_ale:
            raise ValueError("StepData: a rate coefficient (BDF2) needs conservative_ale=True")


def residual(state, tests, data: StepData, coeffs: FluidCoefficients, dx):
    """The monolithic residual F((c, μ, u, p); (ϑ, ξ, ψ, q)) of MODEL §4: backward Euler, or
    BDF2 in the phase field through `StepData.rate` (inertia stays backward Euler).

    The momentum rows hold ∫2η D(u):D(ψ) - p ∇·ψ plus the capillary force, either -μ∇c·ψ
    ("potential") or σ_K:∇ψ ("korteweg"); the do-nothing outflow needs no boundary term. Tested with
    a wall test function, the residual plus `capillary_wall_term` is the force the wall exerts on
    the fluid (see `wall_reaction_form`).

    Outflow: the symmetric-gradient form alone would impose σn = 0, which a Poiseuille profile
    violates (its shear stress η ∂_r u_z); the term -∫η (∇u)ᵀn·ψ turns it into the classical
    do-nothing condition η ∂_n u - p n = 0 that fully developed flow satisfies exactly.
    """
    c, mu, u, p = state
    vartheta, xi, psi, q = tests
    axi = coeffs.axisymmetric
    mesh = ufl.domain.extract_unique_domain(c)
    wr = weight(mesh, axi)
    eps = coeffs.width
    sig = coeffs.sigma_tilde

    advective = u if data.mesh_velocity is None else u - data.mesh_velocity
    if data.rate is not None:
        time_derivative = data.rate * c
    else:
        time_derivative = (c - (0.0 if data.conservative_ale else data.c_old)) / data.dt
    f_c = (time_derivative * vartheta
           + ufl.dot(advective, ufl.grad(c)) * vartheta
           + coeffs.mobility * ufl.inner(ufl.grad(mu), ufl.grad(vartheta))) * wr * dx
    if data.conservative_ale and data.mesh_velocity is not None:
        f_c = f_c - c * div_vector(data.mesh_velocity, axi) * vartheta * wr * dx
    if data.ds_inlet is not None:
        # weak upwind inflow: the inflow (u·n < 0) carries c = +1; tested with ϑ = 1 the mass
        # balance is d/dt ∫c = Φ_in - ∫_out c u·n exactly, and no flux condition is lost
        n = ufl.FacetNormal(mesh)
        f_c = f_c - ufl.dot(advective, n) * (c - 1.0) * vartheta * wr * data.ds_inlet
    f_mu = (mu * xi - sig * (eps * ufl.inner(ufl.grad(c), ufl.grad(xi))
                             + double_well_derivative(c) / eps * xi)) * wr * dx
    if data.ds_wall is not None and abs(coeffs.contact_angle_deg - 90.0) > 1e-12:
        f_mu = f_mu - wall_energy_derivative(c, coeffs) * xi * wr * data.ds_wall

    eta = phase_interpolation(c, coeffs.viscosity_liquid, coeffs.viscosity_ambient)
    f_u = (2.0 * eta * ufl.inner(sym_grad(u, axi), sym_grad(psi, axi))
           - p * div_vector(psi, axi)) * wr * dx
    if data.ds_outlet is not None:
        n = ufl.FacetNormal(mesh)
        f_u = f_u - eta * ufl.dot(ufl.dot(ufl.grad(u).T, n), psi) * wr * data.ds_outlet
    if data.inlet_pressure is not None and data.ds_inlet is not None:
        # σn = -p_in n + η(∇u)ᵀn on an open inlet (the outlet's do-nothing with a pressure)
        n = ufl.FacetNormal(mesh)
        f_u = f_u + (data.inlet_pressure * ufl.dot(n, psi)
                     - eta * ufl.dot(ufl.dot(ufl.grad(u).T, n), psi)) * wr * data.ds_inlet
    if coeffs.capillary_form == "potential":
        f_u = f_u - mu * ufl.dot(ufl.grad(c), psi) * wr * dx
    else:
        f_u = f_u + ufl.inner(korteweg_stress(c, coeffs), grad_vector(psi, axi)) * wr * dx
    if coeffs.inertia:
        rho = phase_interpolation(c, coeffs.density_liquid, coeffs.density_ambient)
        # the mass flux carried by Cahn-Hilliard diffusion, J = -(ρ_l - ρ_a)/2 M∇μ, transports
        # momentum too (Abels-Garcke-Grün); it keeps large density ratios energy-stable
        flux_j = -0.5 * (coeffs.density_liquid - coeffs.density_ambient) * coeffs.mobility \
            * ufl.grad(mu)
        f_u = f_u + (rho * ufl.dot((u - data.u_old) / data.dt
                                   + ufl.dot(ufl.grad(u), advective), psi)
                     + ufl.dot(ufl.dot(ufl.grad(u), flux_j), psi)) * wr * dx
    if coeffs.gravity != 0.0:
        rho = phase_interpolation(c, coeffs.density_liquid, coeffs.density_ambient)
        f_u = f_u + rho * coeffs.gravity * psi[1] * wr * dx
    f_p = -q * div_vector(u, axi) * wr * dx
    return f_c + f_mu + f_u + f_p


def old_mass_form(c_old, vartheta, coeffs: FluidCoefficients, dx):
    """∫ c^n ϑ (r): assembled on the mesh of the accepted state, before it moves (see StepData)."""
    return c_old * vartheta * weight(ufl.domain.extract_unique_domain(c_old),
                                     coeffs.axisymmetric) * dx


def capillary_wall_term(c, psi, coeffs: FluidCoefficients, ds):
    """∫_Γ (σ_K n)·ψ: the capillary part of the wall traction that the bulk μ∇c form leaves out.

    Needed only in the reaction (MODEL §3.1, option b): on Dirichlet walls it does not change the
    solution, but without it the wall never feels the meniscus.
    """
    n = ufl.FacetNormal(ufl.domain.extract_unique_domain(c))
    wr = weight(ufl.domain.extract_unique_domain(c), coeffs.axisymmetric)
    return ufl.dot(wetting_wall_traction(c, n, coeffs), psi) * wr * ds


def wall_reaction_form(state, tests, data: StepData, coeffs: FluidCoefficients, dx, ds_wall):
    """The residual whose wall rows are ∫_Γ (σ n)·ψ, σ = -pI + 2ηD(u) + σ_K: the total traction
    the wall exerts on the fluid, tested with the wall's velocity test functions."""
    form = residual(state, tests, data, coeffs, dx)
    if coeffs.capillary_form == "potential":
        form = form + capillary_wall_term(state[0], tests[2], coeffs, ds_wall)
    return form


def capillary_reaction_form(state, tests, coeffs: FluidCoefficients, dx, ds_wall):
    """Only the capillary rows of the reaction: the force the meniscus exerts through σ_K."""
    c, mu, _, _ = state
    psi = tests[2]
    axi = coeffs.axisymmetric
    wr = weight(ufl.domain.extract_unique_domain(c), axi)
    if coeffs.capillary_form == "potential":
        return (-mu * ufl.dot(ufl.grad(c), psi) * wr * dx
                + capillary_wall_term(c, psi, coeffs, ds_wall))
    return ufl.inner(korteweg_stress(c, coeffs), grad_vector(psi, axi)) * wr * dx


def chemical_potential_projection(c, mu_trial, xi, coeffs: FluidCoefficients, dx, ds_wall=None):
    """Bilinear and linear forms of the L2 projection μ = σ̃(W'(c)/ε - εΔc) (+ wall energy)."""
    wr = weight(ufl.domain.extract_unique_domain(c), coeffs.axisymmetric)
    eps = coeffs.width
    a = mu_trial * xi * wr * dx
    L = coeffs.sigma_tilde * (eps * ufl.inner(ufl.grad(c), ufl.grad(xi))
                              + double_well_derivative(c) / eps * xi) * wr * dx
    if ds_wall is not None and abs(coeffs.contact_angle_deg - 90.0) > 1e-12:
        L = L + wall_energy_derivative(c, coeffs) * xi * wr * ds_wall
    return a, L


def free_energy(c, coeffs: FluidCoefficients, dx, ds_wall=None):
    """The Ginzburg-Landau energy ∫ f(c) (+ the wall energy's c-dependent part)."""
    wr = weight(ufl.domain.extract_unique_domain(c), coeffs.axisymmetric)
    e = energy_density(c, coeffs) * wr * dx
    if ds_wall is not None and abs(coeffs.contact_angle_deg - 90.0) > 1e-12:
        cos_theta = math.cos(math.radians(coeffs.contact_angle_deg))
        e = e - 0.25 * coeffs.surface_tension * cos_theta * (3.0 * c - c**3) * wr * ds_wall
    return e
