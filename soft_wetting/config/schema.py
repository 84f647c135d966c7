"""The scene: frozen dataclasses with the paper's defaults (MODEL.md §1, Table 1).

Physical inputs are SI. Numerical controls carry their scale in the name (`*_over_ell` for mesh
sizes in units of ℓ = γ_s/G0, `*_over_tau` for times in units of τ = η_s/G0). Each field's metadata
holds its allowed range or choices, which `soft_wetting.config.loader` checks and reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

INF = float("inf")


def num(default: float, lo: float = -INF, hi: float = INF, *, lo_open=False, hi_open=False,
        allow_inf=False, unit: str = "", doc: str = "") -> Any:
    """A float field with an allowed interval, a unit and a one-line meaning.

    Values must be finite: an upper bound of INF means "no finite limit", not that inf itself is
    allowed. `allow_inf` admits +inf for keys where it has a meaning (a wall-time limit: none).
    """
    return field(default=default, metadata=dict(kind="float", lo=lo, hi=hi, lo_open=lo_open,
                                                hi_open=hi_open, allow_inf=allow_inf, unit=unit,
                                                doc=doc))


def opt_num(lo: float = -INF, hi: float = INF, *, lo_open=False, unit: str = "", doc: str = ""):
    """An optional float (None means: not given, derive it)."""
    return field(default=None, metadata=dict(kind="float?", lo=lo, hi=hi, lo_open=lo_open,
                                             hi_open=False, allow_inf=False, unit=unit, doc=doc))


def integer(default: int, lo: int = 0, hi: int = 2**31, doc: str = "") -> Any:
    return field(default=default, metadata=dict(kind="int", lo=lo, hi=hi, doc=doc))


def choice(default: str, choices: tuple[str, ...], doc: str = "") -> Any:
    return field(default=default, metadata=dict(kind="choice", choices=choices, doc=doc))


def flag(default: bool, doc: str = "") -> Any:
    return field(default=default, metadata=dict(kind="bool", doc=doc))


def text(default: str, doc: str = "") -> Any:
    return field(default=default, metadata=dict(kind="str", doc=doc))


@dataclass(frozen=True, slots=True)
class Geometry:
    kind: str = choice("axisymmetric", ("axisymmetric", "planar"),
                       doc="axisymmetric tube (r, z) or planar channel (x, y)")
    radius: float = num(1.0e-3, 0.0, lo_open=True, unit="m",
                        doc="inner tube radius R (planar: channel half-width); not in the paper")
    wall_thickness: float = num(1.0e-3, 0.0, lo_open=True, unit="m", doc="soft wall thickness h_s")
    length: float = num(8.0e-3, 0.0, lo_open=True, unit="m", doc="tube length L")
    meniscus_position: float = num(0.5, 0.0, 1.0, lo_open=True, hi_open=True,
                                   doc="initial meniscus position, fraction of L from the inlet")


@dataclass(frozen=True, slots=True)
class Fluid:
    model: str = choice("two_phase", ("two_phase", "single_phase", "none"),
                        doc="phase-field two-phase flow, one fluid, or no fluid at all")
    viscosity_liquid: float = num(1.0e-3, 0.0, lo_open=True, unit="Pa s", doc="η of the liquid")
    viscosity_ambient: float = num(1.0e-3, 0.0, lo_open=True, unit="Pa s", doc="η of the ambient")
    density_liquid: float = num(1.0e3, 0.0, lo_open=True, unit="kg/m^3",
                                doc="used only with inertia")
    density_ambient: float = num(1.0e3, 0.0, lo_open=True, unit="kg/m^3",
                                 doc="used only with inertia")
    surface_tension: float = num(0.038, 0.0, lo_open=True, unit="N/m", doc="γ liquid-ambient")
    interface_width: float = num(4.75e-6, 0.0, lo_open=True, unit="m", doc="phase-field width ε")
    mobility: float | None = opt_num(0.0, lo_open=True, unit="m^2/(Pa s)",
                                     doc="Cahn-Hilliard mobility M; default: l_D = sqrt(M η) = ε")
    contact_angle_deg: float = num(90.0, 0.0, 180.0, lo_open=True, hi_open=True, unit="deg",
                                   doc="equilibrium contact angle θ_eq")
    inertia: bool = flag(False, doc="Navier-Stokes instead of Stokes")
    gravity: float = num(0.0, 0.0, unit="m/s^2", doc="gravity along -z (needs inertia)")
    capillary_form: str = choice(
        "potential", ("potential", "korteweg"),
        doc="the capillary force: 'potential' μ∇c in the bulk (σ_K n on the wall; the fewest "
            "spurious currents, docs/fluid.md) or 'korteweg' the stress σ_K:∇ψ; equal in the "
            "continuum, not on a mesh (docs/coupled.md, 'The meniscus's pressure')")


@dataclass(frozen=True, slots=True)
class Solid:
    model: str = choice("kelvin_voigt", ("rigid", "elastic", "kelvin_voigt"),
                        doc="rigid wall, elastic (η_s = 0) or Kelvin-Voigt soft wall")
    shear_modulus: float = num(1.0e3, 0.0, lo_open=True, unit="Pa", doc="static shear modulus G0")
    viscosity: float = num(3.0, 0.0, lo_open=True, unit="Pa s",
                           doc="substrate viscosity η_s (also sets the scales for elastic)")
    surface_tension: float = num(0.038, 0.0, unit="N/m", doc="solid surface tension γ_s")
    kinematics: str = choice(
        "linear", ("linear", "finite"),
        doc="the wall's strain measure: 'linear' (small strain on the reference wall, the "
            "analytical model's) or 'finite' (incompressible neo-Hookean Kelvin-Voigt, viscous "
            "stress on the rate of deformation, γ_s on the current surface; Newton per step); "
            "'finite' needs a deformable solid.model; with a fluid the whole fluid force acts on "
            "the current wall, whatever solid.interface_load says (lab or translating frame)")
    interface_load: str = choice(
        "normal", ("normal", "vector"),
        doc="what of the fluid's wall force loads the solid: 'normal', its component along the "
            "reference wall normal (consistent with the linearised γ_s term, the analytical "
            "model's problem, MODEL §3.3), or 'vector', the whole force, whose O(H'·T) part "
            "along the wall is then balanced by nothing and strains the wall along itself")


@dataclass(frozen=True, slots=True)
class Forcing:
    load: str = choice("fluid", ("fluid", "phase_field", "gaussian", "uniform", "none"),
                       doc="what loads the solid: the fluid, or a prescribed traction moving at "
                           "the forcing speed (phase_field T(x - vt) of MODEL §5.1, gaussian, "
                           "uniform pressure)")
    speed_ratio: float | None = opt_num(0.0, doc="mean contact-line speed V̄ = v̄/v_ℓ")
    speed: float | None = opt_num(0.0, unit="m/s", doc="mean contact-line speed v̄")
    flux: float | None = opt_num(0.0, unit="m^3/s", doc="imposed flux Φ (axisymmetric: πR²v̄)")
    inlet: str = choice("flux", ("flux", "reservoir"),
                        doc="how the flux enters the tube: imposed as the inlet's Poiseuille "
                            "profile ('flux'), or imposed on a compliant reservoir whose pressure "
                            "drives an open inlet ('reservoir', soft_wetting.fluid.reservoir): the "
                            "narrow tube's meniscus then stores volume as a meniscus across "
                            "reservoir_radius_over_ell would, the soft spring stick-slip needs")
    reservoir_radius_over_ell: float | None = opt_num(
        0.0, lo_open=True, doc="inlet = 'reservoir': R_eff/ℓ, the tube radius whose meniscus "
                               "compliance the reservoir imitates (more than twice the radius)")
    reservoir_start_radius_over_ell: float = num(
        0.0, 0.0, doc="inlet = 'reservoir': a stiff start, R_start/ℓ: the reservoir fills as a "
                      "meniscus across R_start (more than twice the radius, less than "
                      "reservoir_radius_over_ell) until the inflow first reaches 0.99 V̄ "
                      "while it fills, with the contact line at 0.95 V̄ or faster, then "
                      "softens to R_eff at the same pressure "
                      "(soft_wetting.fluid.reservoir); "
                      "it shortens the slow filling at low V̄. 0: soft from the start")
    load_width: float = num(4.75e-6, 0.0, lo_open=True, unit="m",
                            doc="gaussian load: standard deviation")
    load_pressure: float = num(0.0, unit="Pa", doc="uniform load: pressure on the free surface")
    load_start_time_over_tau: float = num(0.0, 0.0, doc="a prescribed load is switched on then")


@dataclass(frozen=True, slots=True)
class Mesh:
    contact_line_size_over_ell: float = num(0.05, 0.0, lo_open=True,
                                            doc="cell size at the contact line on the wall")
    interface_size_over_ell: float = num(0.05, 0.0, lo_open=True,
                                         doc="cell size along the meniscus")
    wall_size_over_ell: float = num(0.2, 0.0, lo_open=True, doc="cell size along the soft wall")
    bulk_size_over_ell: float = num(2.0, 0.0, lo_open=True, doc="cell size far from everything")
    refine_radius_over_ell: float = num(3.0, 0.0, lo_open=True,
                                        doc="distance from the contact line kept at the fine size")
    interface_band_over_ell: float = num(0.5, 0.0, lo_open=True,
                                         doc="half-width of the band along the meniscus kept at "
                                             "the interface size")
    refine_travel_over_ell: float = num(0.0, 0.0,
                                        doc="keep the contact-line and meniscus refinement this "
                                            "far ahead (+z) of the initial meniscus: the path a "
                                            "lab-frame run travels, about V̄·end_time")
    meniscus_sweep_deg: float = num(0.0, 0.0, 45.0,
                                    doc="keep the meniscus band at its size over every cap the "
                                        "meniscus bulges into, up to this rotation from the flat "
                                        "interface (a wide tube's meniscus: its apex runs "
                                        "R·tan(φ/2) ahead of the contact line); 0: the flat "
                                        "band only")
    conforming: bool = flag(True, doc="one mesh with fluid/solid submeshes (else two meshes)")
    file: str = text("", doc="the scene's own tube mesh in any format meshio reads (coordinates "
                             "in ℓ, tags of soft_wetting.mesh.tags; relative to the scene file); "
                             "empty: mesh the scene with gmsh")
    interface_far_size_over_ell: float | None = opt_num(
        0.0, lo_open=True, doc="cell size of the meniscus band away from the wall: it grows at "
                               "the mesh grading from the interface size beyond "
                               "refine_radius_over_ell from the wall; default: the interface "
                               "size everywhere")
    wall_grading: float = num(0.0, 0.0, doc="growth of the wall cell size per ℓ of distance "
                                            "along the wall from the contact-line path (a "
                                            "geometric coarsening of the wall cells); 0: the "
                                            "wall size along the whole wall")


@dataclass(frozen=True, slots=True)
class Time:
    end_time_over_tau: float = num(10.0, 0.0, lo_open=True, doc="simulated time")
    stop_rule: str = choice("end_time", ("end_time", "steady", "settled"),
                            doc="stop at the end time, or earlier: steady = the observables "
                                "change less than steady_tolerance per τ; settled = the regime "
                                "classifier (docs/regimes.md) finds steady motion or "
                                "settled_cycles repeatable stick-slip cycles")
    settled_cycles: int = integer(3, 2, 1000,
                                  doc="settled: repeatable cycles that make a limit cycle")
    steady_tolerance: float = num(1e-4, 0.0, lo_open=True,
                                  doc="steady: relative change of the observables per τ")
    dt_over_tau: float = num(0.01, 0.0, lo_open=True, doc="initial (or fixed) time step")
    dt_min_over_tau: float = num(1e-6, 0.0, lo_open=True, doc="smallest step before giving up")
    dt_max_over_tau: float = num(0.05, 0.0, lo_open=True, doc="largest adaptive step")
    adaptive: bool = flag(True, doc="adapt the step to the iteration count / error estimate")
    scheme: str = choice("backward_euler", ("backward_euler", "bdf2"),
                         doc="time integrator of the solid's ∂_t d and the phase field's ∂_t c "
                             "(bdf2: variable step, first step BE, the coupled step's fluid "
                             "mesh predicted; not with fluid inertia)")
    contact_line_step: float = num(0.0, 0.0, 1.0,
                                   doc="adaptive: c1 of |v_cl| Δt ≤ c1·min(ε, "
                                       "mesh.contact_line_size_over_ell) (0: off)")
    wall_time_limit: float = num(INF, 0.0, lo_open=True, allow_inf=True, unit="s",
                                 doc="end cleanly with a checkpoint after this wall time "
                                     "(inf: no limit)")


@dataclass(frozen=True, slots=True)
class Coupling:
    # Default: IQN-ILS that uses its reused columns already in a step's first iteration, with the
    # last 2 steps reused: the fewest iterations per step of the schemes compared in
    # docs/coupled.md ("Cost of a step with the default scheme").
    scheme: str = choice("iqn_ils", ("constant", "aitken", "iqn_ils"),
                         doc="Dirichlet-Neumann acceleration")
    relaxation: float = num(1.0, 0.0, 1.0, lo_open=True, doc="ω (initial ω for aitken/iqn_ils)")
    abs_tolerance: float = num(1e-10, 0.0, lo_open=True, doc="interface residual, scaled units")
    rel_tolerance: float = num(1e-6, 0.0, lo_open=True, doc="residual relative to the update")
    max_iterations: int = integer(30, 1, 10_000, doc="fixed-point iterations per step")
    reuse_steps: int = integer(2, 0, 1000, doc="IQN-ILS: earlier steps whose columns are reused")
    quasi_newton_first_iteration: bool = flag(
        True, doc="IQN-ILS: apply the reused columns already in a step's first iteration "
                  "(false: that iteration is relaxed with ω)")
    predictor: str = choice("linear", ("none", "constant", "linear"),
                            doc="interface-velocity predictor from earlier steps")


@dataclass(frozen=True, slots=True)
class Frame:
    kind: str = choice("lab", ("lab", "translating"),
                       doc="lab: the meniscus travels through the tube (the refined band must "
                           "cover its path); translating: the mesh moves along the tube at "
                           "V_f(t), the wall material streams through it (MODEL §4 'Frame "
                           "choice'), and the meniscus stays in its band")
    velocity: str = choice("mean", ("mean", "contact_line"),
                           doc="translating frame: V_f = V̄ (mean), or V_f following the "
                               "contact line (a smoothed v_cl plus a pull back to the "
                               "meniscus's starting place in the mesh)")
    follow_time_over_tau: float = num(0.2, 0.0, lo_open=True,
                                      doc="velocity = 'contact_line': the time over which V_f "
                                          "follows v_cl and pulls the contact line back home")


@dataclass(frozen=True, slots=True)
class Solver:
    # Opt-in: "reuse" pays where the fluid's matrix changes slowly from step to step (a meniscus
    # that stays put in the mesh); docs/fluid.md, "Reusing the factorisation across steps".
    fluid_factorisation: str = choice(
        "fresh", ("fresh", "reuse"),
        doc="fresh: factorise the fluid Jacobian every step (direct solve); reuse: an older "
            "step's LU preconditions FGMRES on the new step's matrix until it ages")
    fluid_refactor_krylov: int = integer(
        20, 1, 1000, doc="reuse: a solve that needs more FGMRES iterations than this "
                         "refactorises the next matrix (3× this: the solve itself is redone "
                         "with fresh factors)")
    fluid_refactor_dt_ratio: float = num(
        2.0, 1.0, doc="reuse: refactorise when Δt differs from the factorised step's by more "
                      "than this factor")
    fluid_krylov_rtol: float = num(
        1e-10, 0.0, 1.0, lo_open=True, hi_open=True,
        doc="reuse: FGMRES relative residual; the answer's difference to the direct solve is "
            "about 10-100× this (an ill-conditioned system)")
    # Opt-in: "reuse" pays where the solid's matrix is refreshed every step by a frame that
    # follows the contact line; docs/solid.md, "Reusing the solid's factorisation".
    solid_factorisation: str = choice(
        "fresh", ("fresh", "reuse"),
        doc="fresh: factorise the solid's matrix whenever Δt or V_f changes (direct solve); "
            "reuse: an older matrix's LU preconditions FGMRES on the new one until it ages")
    solid_refactor_krylov: int = integer(
        10, 1, 1000, doc="solid reuse: a solve that needs more FGMRES iterations than this "
                         "refactorises the next matrix")
    solid_refactor_dt_ratio: float = num(
        2.0, 1.0, doc="solid reuse: refactorise when Δt differs from the factorised step's by "
                      "more than this factor")
    solid_krylov_rtol: float = num(
        1e-10, 0.0, 1.0, lo_open=True, hi_open=True,
        doc="solid reuse: FGMRES relative residual of each solid solve")


@dataclass(frozen=True, slots=True)
class Output:
    directory: str = text("results", doc="parent folder of the run directory")
    run_id: str = text("", doc="run directory name; default: a hash of the resolved scene")
    fields_every: int = integer(10, 0, doc="write VTX fields every N steps (0: never)")
    checkpoint_every: int = integer(50, 0, doc="checkpoint every N steps (0: never)")
    figures: bool = flag(True, doc="draw the run's figures at the end")


@dataclass(frozen=True, slots=True)
class Scene:
    name: str = text("soft_wetting", doc="a label for the run")
    description: str = text("", doc="free text")
    fidelity: str = choice("none", ("none", "draft", "standard", "paper"),
                           doc="a named set of the numerical controls (soft_wetting.config."
                               "fidelity) for the keys the scene does not set; none: the "
                               "schema's defaults")
    geometry: Geometry = field(default_factory=Geometry)
    fluid: Fluid = field(default_factory=Fluid)
    solid: Solid = field(default_factory=Solid)
    forcing: Forcing = field(default_factory=Forcing)
    mesh: Mesh = field(default_factory=Mesh)
    time: Time = field(default_factory=Time)
    coupling: Coupling = field(default_factory=Coupling)
    frame: Frame = field(default_factory=Frame)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)
    # PETSc options per sub-problem, e.g. petsc.solid = {ksp_type = "preonly", pc_type = "lu"}.
    # Keys are checked against the known sub-problems; the options themselves are PETSc's.
    petsc: dict = field(default_factory=dict, metadata=dict(kind="petsc"))


SECTIONS = ("geometry", "fluid", "solid", "forcing", "mesh", "time", "coupling", "frame",
            "solver", "output")
PETSC_SUBPROBLEMS = ("fluid", "solid", "mesh")  # CH and Stokes are one monolithic solve
