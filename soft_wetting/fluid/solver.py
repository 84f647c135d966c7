"""The monolithic fluid step: (c, μ, u, p) solved together by Newton or by one linearised step.

Solving Cahn-Hilliard with a lagged velocity and Stokes afterwards is stable only for Δt ≲ ηh/γ
(MODEL §12); solving the four fields together removes that bound. Two modes share one Jacobian:

* ``"newton"``: full Newton iterations until the residual meets the tolerances;
* ``"linearised"``: exactly one Newton step from the accepted state (with BDF2: from its
  extrapolation, `linearisation_point`; one factorisation per step;
  further solves of the same step with new wall or inflow data reuse it: one back-substitution;
  with new wall data only, the step's right-hand side is kept too and only the lifting of the
  changed wall values is assembled, over the cells holding a wall dof: `step_cache`).

Across steps each new matrix is factorised afresh (``factorisation.mode = "fresh"``), or, with
``"reuse"``, an older step's LU preconditions FGMRES on the new matrix until it ages
(`factor_reuse`); the counters `factorisations` and `krylov_iterations*` say what was done.

PETSc options live under the prefix ``sw_fluid_`` (defaults: ``preonly`` + MUMPS LU, or FGMRES
over it with reuse: `FactorisationSettings.petsc_defaults`), below the
scene's and the command line's (:func:`soft_wetting._petsc.make_ksp`). Every KSP reason is
checked and a failure raises :class:`soft_wetting.errors.SolverError` on all ranks.

The object also is the fluid's face for the coupler (``read``/``solve``/``write``/``advance``/
``save_state``/``restore_state``): it reads the wall velocity on the owned wall velocity dofs and
writes the wall load, the force per dof that the fluid exerts on the wall including the capillary
stress (minus the variationally consistent reaction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import soft_wetting._petsc  # noqa: F401  (must precede dolfinx)
from soft_wetting._petsc import make_ksp

import basix.ufl
import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.common import Timer
from mpi4py import MPI
from petsc4py import PETSc

from soft_wetting.errors import SolverError
from soft_wetting.factor_reuse import FactorisationSettings, FactorReuse
from soft_wetting.fem_spaces import collapse
from soft_wetting.fluid import forms
from soft_wetting.fluid.step_cache import LinearisedStepCache
from soft_wetting.reporting import LOG
from soft_wetting.time_scheme import check_scheme, rate_coefficients

OPTIONS_PREFIX = "sw_fluid_"
FIELDS = ("c", "mu", "u", "p")
INFLOW_KINDS = ("flux", "pressure")
# the dolfinx timers of a step's parts (summed over every FluidSolver of the process)
ASSEMBLY_TIMER = "sw: fluid assemble"
LINEAR_TIMER = "sw: fluid solve"


def timer_seconds() -> dict[str, float]:
    """Seconds so far in the fluid's assembly and linear solves of this process, as
    ``fluid_assemble_s`` and ``fluid_linear_s``: what benchmarks split a fluid solve into."""
    from dolfinx.common import timing

    out = {}
    for key, name in (("fluid_assemble_s", ASSEMBLY_TIMER), ("fluid_linear_s", LINEAR_TIMER)):
        try:
            out[key] = timing(name)[1].total_seconds()
        except RuntimeError:  # no step yet
            out[key] = 0.0
    return out


@dataclass(frozen=True)
class Boundaries:
    """Which facet tags play which role (all tuples of facet tag values).

    Attributes:
        facet_tags: the mesh's facet MeshTags.
        wall: no-slip walls with a velocity given from outside (zero by default: rigid); these
            carry the wall energy and are the coupler's interface.
        free_slip: {tag: normal component index}: normal velocity zero, tangential traction free
            (axis-aligned boundaries); they carry the wall energy too.
        no_slip: rigid no-slip boundaries without wall energy (closed tube ends, box lids).
        axis: the symmetry axis x[0] = 0: u_r = 0, natural conditions otherwise.
        inlet: Poiseuille inflow along +x[1] with mean speed `inflow_speed`; liquid (c = +1)
            enters through a weak upwind condition, so ∫c stays balanced by the fluxes.
        outlet: do-nothing outflow.
        radius: R of the Poiseuille profile (tube radius or planar half-width).
    """

    facet_tags: object
    wall: tuple[int, ...] = ()
    free_slip: dict = field(default_factory=dict)
    no_slip: tuple[int, ...] = ()
    axis: tuple[int, ...] = ()
    inlet: tuple[int, ...] = ()
    outlet: tuple[int, ...] = ()
    radius: float = 1.0


@dataclass
class StepReport:
    """What one `solve` did."""

    iterations: int = 0
    residual_norm: float = float("nan")
    residual_norm0: float = float("nan")
    converged: bool = False
    assemble_time: float = 0.0
    solve_time: float = 0.0


@dataclass
class NewtonSettings:
    mode: str = "linearised"  # or "newton"
    max_iterations: int = 12
    abs_tolerance: float = 1e-10
    rel_tolerance: float = 1e-8


class FluidSolver:
    """Cahn-Hilliard + Stokes (+ inertia) on one mesh, monolithic; backward Euler, or BDF2 in the
    phase field (``scheme``).

    Args:
        mesh: the fluid mesh (2-D, x[0] = r or x).
        coeffs: scaled material numbers, see :class:`forms.FluidCoefficients`.
        boundaries: boundary roles of the facet tags.
        dt: the initial time step (scaled).
        degree_u: velocity degree (pressure, c, μ are P1; P2-P1 Taylor-Hood by default).
        newton: Newton / linearised settings.
        petsc_options: extra options under the prefix (the user's database entries win).
        inflow_speed: the mean inflow speed v̄ (scaled).
        inflow: "flux" (the Poiseuille profile of `inflow_speed` is imposed) or "pressure" (the
            inlet is open at the pressure `set_inlet_pressure` gives: a reservoir drives the flow,
            and `inlet_mean_speed` reports what entered).
        factorisation: fresh factors every step (default) or an older LU reused across steps.
        scheme: "backward_euler" (default) or "bdf2": ∂_t c and the ALE mesh velocity by
            variable-step BDF2 (`time_scheme`; the first step BE). Not with inertia, whose
            ∂_t u stays first order (refused rather than mixed silently).
    """

    def __init__(self, mesh, coeffs: forms.FluidCoefficients, boundaries: Boundaries, dt: float,
                 degree_u: int = 2, newton: NewtonSettings | None = None,
                 petsc_options: dict | None = None, inflow_speed: float = 0.0,
                 options_prefix: str = OPTIONS_PREFIX,
                 factorisation: FactorisationSettings | None = None, inflow: str = "flux",
                 scheme: str = "backward_euler"):
        self.mesh = mesh
        self.comm = mesh.comm
        self.coeffs = coeffs
        self.boundaries = boundaries
        self.newton = newton or NewtonSettings()
        if self.newton.mode not in ("newton", "linearised"):
            raise ValueError(f"newton.mode={self.newton.mode!r}; allowed: newton, linearised")
        if inflow not in INFLOW_KINDS:
            raise ValueError(f"inflow={inflow!r}; allowed: {', '.join(INFLOW_KINDS)}")
        if inflow == "pressure" and not boundaries.inlet:
            raise ValueError("inflow='pressure' needs an inlet boundary")
        self.inflow_kind = inflow
        self.scheme = check_scheme(scheme)
        if scheme == "bdf2" and coeffs.inertia:
            raise ValueError("time.scheme='bdf2' reaches the phase field only; a scene with "
                             "fluid inertia needs time.scheme='backward_euler'")
        # BDF2's history: the last accepted step and mesh move (None: the next is the first)
        self.dt_prev: float | None = None
        self._last_move: np.ndarray | None = None
        self._last_move_dt: float | None = None
        self._trial_move: tuple | None = None  # (displacement, Δt, the accepted coordinates)
        self.inflow_speed = float(inflow_speed)
        self.frame_velocity = 0.0
        self.prefix = options_prefix
        self.t = 0.0
        self.step_count = 0
        self.report = StepReport()
        self._cache = LinearisedStepCache(self.comm)
        self._factors = FactorReuse(factorisation)

        cell = mesh.basix_cell()
        gdim = mesh.geometry.dim
        p1 = basix.ufl.element("Lagrange", cell, 1)
        vec = basix.ufl.element("Lagrange", cell, degree_u, shape=(gdim,))
        self.W = fem.functionspace(mesh, basix.ufl.mixed_element([p1, p1, vec, p1]))
        self.spaces = []
        self.maps = []
        for i in range(4):
            space, dofmap = collapse(self.W.sub(i))
            self.spaces.append(space)
            self.maps.append(dofmap)
        self.V_c, self.V_mu, self.V_u, self.V_p = self.spaces
        owned = self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs
        self._owned_c = self.maps[0][self.maps[0] < owned]  # c's owned rows of a mixed vector

        self.x = fem.Function(self.W, name="state")  # the step's solution
        self.x_old = fem.Function(self.W, name="state_old")  # the accepted state
        # BDF2: the state before it, and the step's linearisation point extrapolated from both
        self.x_prev = fem.Function(self.W, name="state_prev") if scheme == "bdf2" else None
        self.x_lin = fem.Function(self.W, name="state_lin") if scheme == "bdf2" else None
        self.dt = fem.Constant(mesh, PETSc.ScalarType(dt))
        self.rate0 = fem.Constant(mesh, PETSc.ScalarType(1.0 / dt))  # BDF2's c₀ (unused by BE)
        self._coefficients = rate_coefficients(self.scheme, dt, None)  # of the step being solved
        self.mesh_velocity = fem.Function(
            fem.functionspace(mesh, basix.ufl.element("Lagrange", cell, 1, shape=(gdim,))),
            name="mesh_velocity")
        self._velocity_to_node = None
        self.wall_velocity = fem.Function(self.V_u, name="wall_velocity")
        self.inflow = fem.Function(self.V_u, name="inflow")
        self.inlet_pressure = fem.Constant(mesh, PETSc.ScalarType(0.0))

        ft = boundaries.facet_tags
        # the step's forms at the degree that integrates their polynomial terms exactly on
        # affine cells (UFL's estimate doubles it: forms.cell_quadrature_degree); None, and
        # curved cells: UFL's estimate
        degree = (forms.cell_quadrature_degree(coeffs) if mesh.geometry.cmaps[0].degree == 1
                  else None)
        self.quadrature = {} if degree is None else {"quadrature_degree": degree}
        self.dx = ufl.Measure("dx", domain=mesh, metadata=self.quadrature)
        self.ds = ufl.Measure("ds", domain=mesh, subdomain_data=ft)
        energy_tags = tuple(boundaries.wall) + tuple(boundaries.free_slip)
        self.ds_energy = self.ds(energy_tags) if energy_tags else None
        self.ds_wall = self.ds(tuple(boundaries.wall)) if boundaries.wall else None

        c, mu, u, p = ufl.split(self.x)
        c0, _, u0, _ = ufl.split(self.x_old)
        tests = ufl.TestFunctions(self.W)
        self._step_data = forms.StepData(c_old=c0, u_old=u0, mesh_velocity=self.mesh_velocity,
                                         dt=self.dt, ds_wall=self.ds_energy,
                                         ds_outlet=(self.ds(tuple(boundaries.outlet))
                                                    if boundaries.outlet else None),
                                         ds_inlet=(self.ds(tuple(boundaries.inlet))
                                                   if boundaries.inlet else None),
                                         inlet_pressure=(self.inlet_pressure
                                                         if inflow == "pressure" else None),
                                         conservative_ale=True,
                                         rate=self.rate0 if scheme == "bdf2" else None)
        F = forms.residual((c, mu, u, p), tests, self._step_data, coeffs, self.dx)
        J = ufl.derivative(F, self.x, ufl.TrialFunction(self.W))
        self._F = fem.form(F)
        self._old_mass = fem.form(forms.old_mass_form(c0, tests[0], coeffs, self.dx))
        self._J = fem.form(J)
        self._bcs = self._make_bcs()
        self._A = dolfinx.fem.petsc.create_matrix(self._J)
        self._b = dolfinx.fem.petsc.create_vector(self.W)
        self._dx_vec = dolfinx.fem.petsc.create_vector(self.W)
        self._b_old = dolfinx.fem.petsc.create_vector(self.W)  # ∫_{Ω^n} c^n ϑ on the old mesh
        # ∫_{Ω^{n−1}} c^{n−1} ϑ, BDF2's second level (the previous step's _b_old)
        self._b_old_prev = (dolfinx.fem.petsc.create_vector(self.W) if scheme == "bdf2"
                            else None)
        self._ksp = make_ksp(self.comm, self.prefix, self._factors.settings.petsc_defaults(),
                             petsc_options, operator=self._A)
        if self._factors.reusing:
            # a repeated solve of one step (the coupler's new wall data) starts from the last
            # answer; the test stays relative to |b| (PETSc's default for a nonzero guess)
            self._ksp.setInitialGuessNonzero(True)

        self._wall_dofs_collapsed, self._wall_dofs_mixed = self._interface_dofs()
        # the reaction forms over the cells that hold a wall velocity dof, the only ones adding
        # to the wall rows: the coupler's wall force reads just those rows, once per iteration
        self._wall_cells = None
        self._wall_reaction_form = None
        self._wall_capillary_form = None
        self._wall_lifting_form = None
        self._reaction_vec = None
        if boundaries.wall:
            self._wall_cells = self._wall_cell_tags()
            self.dx_wall_cells = ufl.Measure("dx", domain=mesh, subdomain_data=self._wall_cells,
                                             metadata=self.quadrature)(1)
            state = (c, mu, u, p)
            self._wall_reaction_form = fem.form(forms.wall_reaction_form(
                state, tests, self._step_data, coeffs, self.dx_wall_cells, self.ds_wall))
            self._wall_capillary_form = fem.form(forms.capillary_reaction_form(
                state, tests, coeffs, self.dx_wall_cells, self.ds_wall))
            # the Jacobian's wall-dof columns live on the same cells (the boundary terms stay
            # whole): what a change of the wall velocity alone adds to the lifting
            F_wall = forms.residual(state, tests, self._step_data, coeffs, self.dx_wall_cells)
            self._wall_lifting_form = fem.form(
                ufl.derivative(F_wall, self.x, ufl.TrialFunction(self.W)))
            self._reaction_vec = dolfinx.fem.petsc.create_vector(self.W)
        self._inlet_forms = None  # built on first use: `inlet_mean_speed`
        self._mass_form = fem.form(c * forms.weight(mesh, coeffs.axisymmetric) * self.dx)
        c_lin, _, u_lin, _ = ufl.split(self.x_lin) if self.x_lin is not None else (c0, 0, u0, 0)
        self._flux_form = self._make_flux_form(c, u, c_lin, u_lin)
        self.set_inflow_speed(self.inflow_speed)

    # ------------------------------------------------------- read-only surfaces (for checks)

    @property
    def A(self) -> PETSc.Mat:
        """The Jacobian matrix of the last assembly (Dirichlet rows set to identity)."""
        return self._A

    @property
    def b(self) -> PETSc.Vec:
        """The right-hand side (residual) of the last assembly, Dirichlet rows applied."""
        return self._b

    @property
    def F(self) -> fem.Form:
        """The compiled residual form of the step."""
        return self._F

    @property
    def J(self) -> fem.Form:
        """The compiled Jacobian form of the step."""
        return self._J

    @property
    def bcs(self) -> list:
        """The Dirichlet conditions of the step (the wall's last of the velocity ones)."""
        return list(self._bcs)

    @property
    def wall_bc(self) -> fem.DirichletBC:
        """The Dirichlet condition on the wall velocity dofs (the coupler's input)."""
        return self._wall_bc

    @property
    def ksp(self) -> PETSc.KSP:
        """The linear solver of the Newton / linearised step."""
        return self._ksp

    @property
    def correction(self) -> PETSc.Vec:
        """The Newton correction of the last linear solve (x ← x − correction)."""
        return self._dx_vec

    @property
    def old_levels_rhs(self) -> np.ndarray:
        """The old levels' part of the step's residual (owned entries), on their own meshes:
        −∫_{Ω^n} c^n ϑ/Δt (BE), c₁∫_{Ω^n} c^n ϑ + c₂∫_{Ω^{n−1}} c^{n−1} ϑ (BDF2)."""
        _, c1, c2 = self._coefficients
        out = c1 * self._b_old.array_r
        return out if c2 == 0.0 else out + c2 * self._b_old_prev.array_r

    @property
    def step_data(self) -> forms.StepData:
        """The UFL data of the step (old state, mesh velocity, Δt, boundary measures)."""
        return self._step_data

    @property
    def step_cache(self) -> LinearisedStepCache:
        """What the linearised mode reuses between solves of one step."""
        return self._cache

    @property
    def factorisation(self) -> FactorisationSettings:
        """Fresh factors every step, or an older LU reused across steps."""
        return self._factors.settings

    @property
    def factorisations(self) -> int:
        """LU factorisations of the fluid Jacobian since the solver was built."""
        return self._factors.factorisations

    @property
    def krylov_iterations(self) -> int:
        """Krylov iterations of the last linear solve (1 for a direct ``preonly`` solve)."""
        return self._factors.last_krylov

    @property
    def krylov_iterations_total(self) -> int:
        """Krylov iterations of all linear solves since the solver was built."""
        return self._factors.total_krylov

    @property
    def wall_dofs(self) -> np.ndarray:
        """The owned wall dofs in the collapsed velocity space (layout of `read`/`write`)."""
        return self._wall_dofs_collapsed

    @property
    def wall_dofs_mixed(self) -> np.ndarray:
        """The same dofs in the mixed space W (index into `x` and the residual)."""
        return self._wall_dofs_mixed

    @property
    def wall_cells(self):
        """Cell tags (value 1) of the owned cells holding a wall velocity dof (None: no wall)."""
        return self._wall_cells

    # ------------------------------------------------------------------ set-up helpers

    def _make_flux_form(self, c, u, c0, u0):
        """∫_∂Ω c u·n over the open ends (inflow carries c = +1), linearised about the accepted
        state in the linearised mode exactly as the step's transport term is, so that
        ∫c^{n+1} - ∫c^n + Δt·flux vanishes to round-off on a fixed mesh."""
        b = self.boundaries
        if not (b.inlet or b.outlet):
            return None
        n = ufl.FacetNormal(self.mesh)
        wr = forms.weight(self.mesh, self.coeffs.axisymmetric)
        if self.newton.mode == "linearised":
            cu = c0 * u + c * u0 - c0 * u0
        else:
            cu = c * u
        form = 0
        if b.outlet:
            form = form + ufl.dot(cu, n) * wr * self.ds(tuple(b.outlet))
        if b.inlet:
            form = form + ufl.dot(u, n) * wr * self.ds(tuple(b.inlet))
        return fem.form(form)

    def boundary_flux(self) -> float:
        """The net outflow of c through the open ends at the step's solution (see above)."""
        if self._flux_form is None:
            return 0.0
        return self.comm.allreduce(fem.assemble_scalar(self._flux_form), op=MPI.SUM)

    def facets(self, tags) -> np.ndarray:
        """Local facets carrying any of the facet tags `tags`."""
        ft = self.boundaries.facet_tags
        if not tags:
            return np.zeros(0, dtype=np.int32)
        return np.unique(np.concatenate([ft.find(int(t)) for t in tags])).astype(np.int32)

    def _make_bcs(self) -> list:
        fdim = self.mesh.topology.dim - 1
        b = self.boundaries
        bcs = []
        u_space = self.W.sub(2)
        zero_u = fem.Function(self.V_u)
        imposed = ((b.inlet, self.inflow),) if self.inflow_kind == "flux" else ()
        for tags, value in (*imposed, (b.no_slip, zero_u)):
            facets = self.facets(tags)
            dofs = fem.locate_dofs_topological((u_space, self.V_u), fdim, facets)
            bcs.append(fem.dirichletbc(value, dofs, u_space))
        components = [(b.axis, 0)] + [((tag,), comp) for tag, comp in b.free_slip.items()]
        for tags, comp in components:
            facets = self.facets(tags)
            sub = u_space.sub(comp)
            sub_collapsed, _ = collapse(sub)
            dofs = fem.locate_dofs_topological((sub, sub_collapsed), fdim, facets)
            bcs.append(fem.dirichletbc(fem.Function(sub_collapsed), dofs, sub))
        facets = self.facets(b.wall)
        dofs = fem.locate_dofs_topological((u_space, self.V_u), fdim, facets)
        # last of the velocity conditions: its values win on dofs shared with another one
        self._wall_bc = fem.dirichletbc(self.wall_velocity, dofs, u_space)
        bcs.append(self._wall_bc)
        if not b.outlet:  # closed domain: the pressure is fixed up to a constant; pin one dof
            bcs.append(self._pressure_pin())
        return bcs

    def _pressure_pin(self):
        p_space = self.W.sub(3)
        imap = self.V_p.dofmap.index_map
        # pin the dof of the global vertex with the smallest coordinates: same on 1 or N ranks
        coords = self.V_p.tabulate_dof_coordinates()[: imap.size_local, :2]
        key = coords[:, 1] * 1e6 + coords[:, 0] if coords.size else np.zeros(0)
        local_best = (float(key.min()) if key.size else math.inf, self.comm.rank)
        best = self.comm.allreduce(local_best, op=MPI.MIN)
        local = np.zeros(0, dtype=np.int32)
        if best[1] == self.comm.rank and key.size:
            local = np.array([int(np.argmin(key))], dtype=np.int32)
        mixed = self.maps[3][local]
        dofs = [np.asarray(mixed, dtype=np.int32), local]
        return fem.dirichletbc(fem.Function(self.V_p), dofs, p_space)

    def _interface_dofs(self):
        fdim = self.mesh.topology.dim - 1
        facets = self.facets(self.boundaries.wall)
        blocks = fem.locate_dofs_topological(self.V_u, fdim, facets)
        owned = np.sort(blocks[blocks < self.V_u.dofmap.index_map.size_local])
        bs = self.V_u.dofmap.index_map_bs
        collapsed = (bs * owned[:, None] + np.arange(bs)[None, :]).ravel().astype(np.int32)
        mixed = self.maps[2][collapsed]
        return collapsed, mixed

    def _wall_cell_tags(self):
        """Cell tags (value 1) of the owned cells whose closure holds a wall velocity dof.

        Found through the dofs, not the facets: a rank may own a cell that touches the wall at
        one vertex without holding the wall facet itself; the mark of every wall dof reaches it
        through the dof ghosts."""
        fdim = self.mesh.topology.dim - 1
        marker = fem.Function(self.V_u)
        blocks = fem.locate_dofs_topological(self.V_u, fdim, self.facets(self.boundaries.wall))
        bs = self.V_u.dofmap.index_map_bs
        marker.x.array[(bs * blocks[:, None] + np.arange(bs)[None, :]).ravel()] = 1.0
        marker.x.scatter_reverse(dolfinx.la.InsertMode.add)  # any rank that knows → the owner
        marked = marker.x.array.reshape(-1, bs)[:, 0] > 0.0
        marker.x.array[:] = np.repeat(marked, bs).astype(marker.x.array.dtype)
        marker.x.scatter_forward()  # the owner → every rank holding the dof as a ghost
        marked = marker.x.array.reshape(-1, bs)[:, 0] > 0.0
        n_owned = self.mesh.topology.index_map(self.mesh.topology.dim).size_local
        cell_blocks = self.V_u.dofmap.list[:n_owned]
        cells = np.flatnonzero(marked[cell_blocks].any(axis=1)).astype(np.int32)
        return dolfinx.mesh.meshtags(self.mesh, self.mesh.topology.dim, cells,
                                     np.ones(cells.size, dtype=np.int32))

    # --------------------------------------------------------------------- initial data

    def set_initial(self, c_expr, u_expr=None) -> None:
        """Set c (a callable of x) and optionally u, then μ by L2 projection of its definition."""
        self._cache.invalidate()
        self._factors.invalidate()
        c_fun = fem.Function(self.V_c)
        c_fun.interpolate(c_expr)
        self._assign(self.x, 0, c_fun)
        if u_expr is not None:
            u_fun = fem.Function(self.V_u)
            u_fun.interpolate(u_expr)
            self._assign(self.x, 2, u_fun)
        self._assign(self.x, 1, self.project_mu(c_fun))
        self.x_old.x.array[:] = self.x.x.array
        self.x_old.x.scatter_forward()
        self._assemble_old_mass()

    def project_mu(self, c_fun):
        trial, test = ufl.TrialFunction(self.V_mu), ufl.TestFunction(self.V_mu)
        a, L = forms.chemical_potential_projection(c_fun, trial, test, self.coeffs, self.dx,
                                                   self.ds_energy)
        problem = dolfinx.fem.petsc.LinearProblem(
            a, L, petsc_options_prefix=f"{self.prefix}mu_",
            petsc_options={"ksp_type": "preonly", "pc_type": "lu",
                           "pc_factor_mat_solver_type": "mumps"})
        mu = problem.solve()
        if problem.solver.getConvergedReason() < 0:
            raise SolverError("fluid: the projection of μ failed")
        return mu

    def _assign(self, target, index: int, source) -> None:
        target.x.array[self.maps[index]] = source.x.array[: len(self.maps[index])]
        target.x.scatter_forward()

    def field(self, name: str, which: str = "new"):
        """A collapsed copy of one field ('c', 'mu', 'u', 'p') of the step's or accepted state."""
        i = FIELDS.index(name)
        src = self.x if which == "new" else self.x_old
        out = fem.Function(self.spaces[i], name=name)
        out.x.array[:] = src.x.array[self.maps[i]]
        return out

    # ------------------------------------------------------------------ boundary data

    def set_inflow_speed(self, mean_speed: float, frame_velocity: float = 0.0) -> None:
        """Poiseuille inflow along +x[1] with mean speed v̄ (axisymmetric 2v̄(1-r²/R²), planar
        half-channel 1.5v̄(1-x²/R²)), seen from a frame moving at V_f along +x[1] (the lab
        profile minus V_f: MODEL §4 "Frame choice")."""
        self.inflow_speed = float(mean_speed)
        self.frame_velocity = float(frame_velocity)
        R = self.boundaries.radius
        peak = (2.0 if self.coeffs.axisymmetric else 1.5) * self.inflow_speed
        shift = self.frame_velocity
        self.inflow.interpolate(
            lambda x: np.vstack([0.0 * x[0], peak * (1.0 - (x[0] / R) ** 2) - shift]))

    def set_inlet_pressure(self, pressure: float) -> None:
        """The pressure p_in of an open inlet (`inflow = "pressure"`), held for the next step."""
        if self.inflow_kind != "pressure":
            raise ValueError("set_inlet_pressure needs inflow='pressure'")
        self.inlet_pressure.value = float(pressure)

    def inlet_mean_speed(self) -> float:
        """The mean speed through the inlet at the step's solution, -∫u·n w ds / ∫w ds, in the
        mesh's frame (a frame moving at V_f sees the lab's mean minus V_f)."""
        if self._inlet_forms is None:
            n = ufl.FacetNormal(self.mesh)
            wr = forms.weight(self.mesh, self.coeffs.axisymmetric)
            ds_in = self.ds(tuple(self.boundaries.inlet))
            u = ufl.split(self.x)[2]
            self._inlet_forms = (fem.form(-ufl.dot(u, n) * wr * ds_in),
                                 fem.form(wr * ds_in))
        flux, area = (self.comm.allreduce(fem.assemble_scalar(f), op=MPI.SUM)
                      for f in self._inlet_forms)
        return flux / area

    def set_wall_velocity(self, values: np.ndarray) -> None:
        """Set the wall velocity on the owned wall dofs (layout of `interface_coordinates`)."""
        values = np.asarray(values, dtype=float).ravel()
        if values.size != self._wall_dofs_collapsed.size:
            raise ValueError(f"wall velocity has {values.size} entries, expected "
                             f"{self._wall_dofs_collapsed.size} (owned wall dofs × components)")
        self.wall_velocity.x.array[self._wall_dofs_collapsed] = values
        self.wall_velocity.x.scatter_forward()

    def interface_coordinates(self) -> np.ndarray:
        """Coordinates (n_owned_wall_nodes, 2) of the interface velocity nodes; each node has
        two consecutive entries (x[0], x[1] components) in the read/write arrays."""
        coords = self.V_u.tabulate_dof_coordinates()[:, :2]
        bs = self.V_u.dofmap.index_map_bs
        return coords[self._wall_dofs_collapsed[::bs] // bs]

    def set_geometry(self, new_coordinates: np.ndarray, dt: float, trial: bool = False) -> None:
        """Move the mesh nodes to `new_coordinates` (shape of mesh.geometry.x[:, :2]) over one
        step Δt; the mesh velocity w = Δx/Δt (BE) or the BDF2 rate of the last three positions,
        c₀(x^{n+1} − x^n) − c₂(x^n − x^{n−1}), then enters the transport terms (ALE).

        `trial`: the mesh of the step about to be solved (the coupled run's predicted geometry),
        moved from the accepted mesh: a later call starts again from the accepted mesh (a retry),
        and `advance` commits it. Without it the move is committed at once (the lagged geometry:
        the mesh of the next step)."""
        self._cache.invalidate()
        geom = self.mesh.geometry.x
        if self._trial_move is not None:  # back to the accepted mesh
            geom[:] = self._trial_move[2]
            self._trial_move = None
        disp = np.asarray(new_coordinates)[:, :2] - geom[:, :2]
        c0, _, c2 = rate_coefficients(self.scheme, dt, self._last_move_dt)
        rate = disp / dt if c2 == 0.0 else c0 * disp - c2 * self._last_move
        self._set_mesh_velocity(rate)
        if trial:
            self._trial_move = (disp.copy(), float(dt), geom.copy())
        elif self.scheme == "bdf2":
            self._last_move, self._last_move_dt = disp.copy(), float(dt)
        geom[:, :2] = np.asarray(new_coordinates)[:, :2]

    def _set_mesh_velocity(self, nodal_rate: np.ndarray) -> None:
        if self._velocity_to_node is None:
            # P1 vector dofs sit on the (P1) geometry nodes; the pairing is fixed by the topology,
            # so it is found once, by position, before the first move
            coords = self.mesh_velocity.function_space.tabulate_dof_coordinates()[:, :2]
            self._velocity_to_node = _match_points(coords, self.mesh.geometry.x[:, :2])
        vals = nodal_rate[self._velocity_to_node]
        self.mesh_velocity.x.array[:] = vals.ravel()
        self.mesh_velocity.x.scatter_forward()

    # ----------------------------------------------------------------------- the step

    def set_time_step(self, dt: float) -> None:
        """Δt of the next step, and the time scheme's coefficients for it (from the last
        accepted step's Δt with BDF2)."""
        self.dt.value = dt
        self._coefficients = rate_coefficients(self.scheme, float(dt), self.dt_prev)
        self.rate0.value = self._coefficients[0]

    def solve(self, dt: float | None = None) -> StepReport:
        """Compute the step t → t + Δt from the accepted state; nothing is committed."""
        self.set_time_step(float(self.dt.value) if dt is None else dt)
        self.x.x.array[:] = self.linearisation_point()
        self.x.x.scatter_forward()
        settings = self.newton
        report = StepReport()
        max_it = 1 if settings.mode == "linearised" else settings.max_iterations
        t0 = MPI.Wtime()
        for it in range(1, max_it + 1):
            ta = MPI.Wtime()
            key = self._cache.key(self.step_count, self._matrix_dt())
            reuse = settings.mode == "linearised" and key == self._cache.factorised_for
            with Timer(ASSEMBLY_TIMER):
                if reuse and self._cache.rhs_kept_for(key, self.inflow.x.array):
                    self._assemble_wall_change()
                else:
                    self._assemble(matrix=not reuse, keep_rhs_for=key
                                   if settings.mode == "linearised" else None)
            if not reuse:  # a new matrix: its own factors, or an older step's
                self._ksp.getPC().setReusePreconditioner(
                    not self._factors.refactor_for(self._matrix_dt()))
                if self._factors.reusing:  # the guess of a new matrix's first solve: zero
                    self._dx_vec.zeroEntries()
            self._cache.set_factorised(key if settings.mode == "linearised" else None)
            report.assemble_time += MPI.Wtime() - ta
            norm = self._b.norm()
            if it == 1:
                report.residual_norm0 = norm
            if not math.isfinite(norm):
                raise SolverError(f"fluid: residual is {norm} at Newton iteration {it}")
            if settings.mode == "newton" and (norm < settings.abs_tolerance or (
                    it > 1 and norm < settings.rel_tolerance * report.residual_norm0)):
                report.converged = True
                report.iterations = it - 1
                report.residual_norm = norm
                break
            ts = MPI.Wtime()
            with Timer(LINEAR_TIMER):
                self._linear_solve()
            report.solve_time += MPI.Wtime() - ts
            self.x.x.petsc_vec.axpy(-1.0, self._dx_vec)
            self.x.x.scatter_forward()
            report.iterations = it
        else:
            if settings.mode == "newton":
                self._assemble()
                report.residual_norm = self._b.norm()
                report.converged = (report.residual_norm < settings.abs_tolerance
                                    or report.residual_norm
                                    < settings.rel_tolerance * report.residual_norm0)
                if not report.converged:
                    raise SolverError(
                        f"fluid: Newton did not converge in {max_it} iterations (residual "
                        f"{report.residual_norm:.3e}, initial {report.residual_norm0:.3e})")
            else:
                report.converged = True
        if not np.isfinite(self.comm.allreduce(float(np.sum(self.x.x.array)), op=MPI.SUM)):
            raise SolverError("fluid: the solution contains NaN/inf")
        self.report = report
        LOG.debug("fluid step: %d it, residual %.3e, %.2fs", report.iterations,
                  report.residual_norm, MPI.Wtime() - t0)
        return report

    def _assemble(self, matrix: bool = True, keep_rhs_for=None) -> None:
        """Jacobian (if `matrix`) and right-hand side at the current x, over the whole mesh.
        `keep_rhs_for` (a step key): keep the right-hand side before `set_bc`, and the wall
        velocity it was lifted with, for `_assemble_wall_change`."""
        if matrix:
            self._A.zeroEntries()
            dolfinx.fem.petsc.assemble_matrix(self._A, self._J, bcs=self._bcs)
            self._A.assemble()
        with self._b.localForm() as loc:
            loc.set(0.0)
        dolfinx.fem.petsc.assemble_vector(self._b, self._F)
        dolfinx.fem.petsc.apply_lifting(self._b, [self._J], bcs=[self._bcs],
                                        x0=[self.x.x.petsc_vec], alpha=-1.0)
        self._b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        # the old-mesh part of the conservative ALE time derivative (owned entries are exact)
        _, c1, c2 = self._coefficients  # of the step `set_time_step` set (BE: c₁ = −1/Δt)
        self._b.axpy(c1, self._b_old)
        if c2 != 0.0:
            self._b.axpy(c2, self._b_old_prev)
        self._cache.forget_rhs()
        if keep_rhs_for is not None and self._wall_lifting_form is not None:
            self._cache.keep_rhs(self._b, self.wall_velocity.x.array, self.maps[2],
                                 self.inflow.x.array, keep_rhs_for)
        dolfinx.fem.petsc.set_bc(self._b, self._bcs, self.x.x.petsc_vec, -1.0)

    def _assemble_wall_change(self) -> None:
        """The right-hand side for new wall velocity values in a step whose right-hand side is
        kept (see :class:`LinearisedStepCache`); equal to `_assemble(matrix=False)` to
        round-off."""
        self._cache.rhs_with_new_wall(self._b, self._wall_lifting_form, self._wall_bc)
        dolfinx.fem.petsc.set_bc(self._b, self._bcs, self.x.x.petsc_vec, -1.0)

    def _linear_solve(self) -> None:
        """Solve A dx = b; a failure with an older step's factors is retried once with fresh
        factors of A (a failure with A's own factors raises)."""
        reason = self._try_linear_solve()
        if reason < 0 and not self._factors.factors_current:
            LOG.info("fluid: KSP reason %d with reused factors; refactorising", reason)
            self._ksp.getPC().setReusePreconditioner(False)
            self._factors.refactored(self._matrix_dt())
            reason = self._try_linear_solve()
        if reason < 0:
            raise SolverError(f"fluid: KSP diverged, reason {reason}")
        self._dx_vec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)

    def _try_linear_solve(self) -> int:
        try:
            self._ksp.solve(self._b, self._dx_vec)
        except PETSc.Error as exc:
            raise SolverError(f"fluid: the linear solver failed ({exc})") from exc
        self._factors.solved(self._ksp.getIterationNumber())
        return self._ksp.getConvergedReason()

    def linearisation_point(self) -> np.ndarray:
        """Where the step set by `set_time_step` starts (and, linearised, where it linearises):
        the accepted state, or with BDF2 its extrapolation xⁿ + ω(xⁿ − xⁿ⁻¹), ω = Δt/Δt_prev.
        One Newton step leaves a residual quadratic in the distance from this point to the
        solution: O(Δt²) about xⁿ, O(Δt⁴) about the extrapolation. Both keep BDF2 second order
        (the residual's 1/Δt rows turn it into O(Δt³) and O(Δt⁵) of state per step);
        `benchmarks/fluid_bdf2_order.py` measures the result (docs/fluid.md). (Read-only: a
        view.)"""
        if self.x_lin is None:
            return self.x_old.x.array
        if self.dt_prev is None:
            self.x_lin.x.array[:] = self.x_old.x.array
        else:
            omega = float(self.dt.value) / self.dt_prev
            self.x_lin.x.array[:] = ((1.0 + omega) * self.x_old.x.array
                                     - omega * self.x_prev.x.array)
        return self.x_lin.x.array

    def _matrix_dt(self) -> float:
        """The step the matrix belongs to: Δt, or 1/c₀ with BDF2 (its c-block scales with c₀)."""
        if self._b_old_prev is None:
            return float(self.dt.value)
        return 1.0 / float(self.rate0.value)

    def outflow_increment(self) -> float:
        """The ∫c that the step's open ends let through, as the time scheme balances it: Δt·F
        (BE), or (F − c₂(m^n − m^{n−1}))/c₀ (BDF2, m^k = ∫c^k on its own mesh), so that
        ∫c^{n+1} − ∫c^n + this vanishes to round-off (call between solve and advance)."""
        flux = self.boundary_flux()
        c0, _, c2 = self._coefficients
        if c2 == 0.0:
            return float(self.dt.value) * flux
        masses = [self.comm.allreduce(float(np.sum(vec.array_r[self._owned_c])), op=MPI.SUM)
                  for vec in (self._b_old, self._b_old_prev)]
        return (flux - c2 * (masses[0] - masses[1])) / c0

    def advance(self) -> None:
        """Accept the solved step as the new state."""
        if self.x_prev is not None:
            self.x_prev.x.array[:] = self.x_old.x.array
        self.x_old.x.array[:] = self.x.x.array
        self.x_old.x.scatter_forward()
        self.t += float(self.dt.value)
        self.step_count += 1
        if self._b_old_prev is not None:
            self._b_old.copy(self._b_old_prev)
            self.dt_prev = float(self.dt.value)
        if self._trial_move is not None:  # the step's mesh is now the accepted one
            if self.scheme == "bdf2":
                self._last_move, self._last_move_dt = self._trial_move[:2]
            self._trial_move = None
        self._assemble_old_mass()

    def _assemble_old_mass(self) -> None:
        """∫ c^n ϑ on the current mesh: call whenever the accepted state is set, before the mesh
        moves (set_geometry keeps it: it belongs to the old mesh)."""
        with self._b_old.localForm() as loc:
            loc.set(0.0)
        dolfinx.fem.petsc.assemble_vector(self._b_old, self._old_mass)
        self._b_old.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)

    # ---------------------------------------------------------------- coupler face

    def read(self, values: np.ndarray) -> None:
        """The coupler's input: the wall velocity on the owned wall dofs."""
        self.set_wall_velocity(values)

    def write(self) -> np.ndarray:
        """The coupler's output: the load on the wall (force per wall dof exerted by the fluid,
        including σ_K n), i.e. minus the variationally consistent reaction."""
        return -self.wall_reaction()

    def wall_reaction(self, capillary_only: bool = False) -> np.ndarray:
        """∫_Γ (σ n)·φ_i over the owned wall velocity dofs (σ n: traction of the wall on the
        fluid), from the residual of the last solve; `capillary_only` keeps only σ_K."""
        form = self._wall_capillary_form if capillary_only else self._wall_reaction_form
        if form is None:
            return np.zeros(0)
        vec = self._reaction_vec
        with vec.localForm() as loc:
            loc.set(0.0)
        dolfinx.fem.petsc.assemble_vector(vec, form)  # the cells holding a wall dof only
        vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        return vec.array_r[self._wall_dofs_mixed].copy()

    def save_state(self) -> dict:
        return {"x_old": self.x_old.x.array.copy(), "t": self.t, "step": self.step_count,
                "geometry": self.mesh.geometry.x.copy(), "dt": float(self.dt.value),
                "wall_velocity": self.wall_velocity.x.array.copy(),
                "mesh_velocity": self.mesh_velocity.x.array.copy(),
                # ∫ c^n ϑ on the mesh *before* the last move: not recomputable after it
                "old_mass": self._b_old.array_r.copy(),
                # BDF2's history (None with backward Euler)
                "dt_prev": self.dt_prev, "last_move_dt": self._last_move_dt,
                "last_move": None if self._last_move is None else self._last_move.copy(),
                "old_mass_prev": (None if self._b_old_prev is None
                                  else self._b_old_prev.array_r.copy()),
                "x_prev": None if self.x_prev is None else self.x_prev.x.array.copy()}

    def restore_state(self, state: dict) -> None:
        self._cache.invalidate()
        self._trial_move = None
        self._factors.invalidate()  # a restart: the factors belong to another trajectory
        self.x_old.x.array[:] = state["x_old"]
        self.x.x.array[:] = state["x_old"]
        self.t = state["t"]
        self.step_count = state["step"]
        self.mesh.geometry.x[:] = state["geometry"]
        self.dt.value = state["dt"]
        self.wall_velocity.x.array[:] = state["wall_velocity"]
        self.mesh_velocity.x.array[:] = state["mesh_velocity"]
        self.x_old.x.scatter_forward()
        if "old_mass" in state:
            self._b_old.array[:] = state["old_mass"]
        else:
            self._assemble_old_mass()
        if self._b_old_prev is not None:
            self.dt_prev = state.get("dt_prev")
            self._last_move_dt = state.get("last_move_dt")
            self._last_move = state.get("last_move")
            if self.dt_prev is not None:  # a backward-Euler state has none: BE first step
                self._b_old_prev.array[:] = state["old_mass_prev"]
                self.x_prev.x.array[:] = state["x_prev"]

    # ------------------------------------------------------------------- integrals

    def mass(self, which: str = "new") -> float:
        """∫ c (weighted by r when axisymmetric)."""
        if which == "old":
            form = fem.form(ufl.split(self.x_old)[0]
                            * forms.weight(self.mesh, self.coeffs.axisymmetric) * self.dx)
        else:
            form = self._mass_form
        return self.comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM)

    def c_bounds(self) -> tuple[float, float]:
        c = self.x.x.array[self.maps[0]]
        n_owned = self.V_c.dofmap.index_map.size_local
        local = c[:n_owned]
        lo = self.comm.allreduce(float(local.min()) if local.size else math.inf, op=MPI.MIN)
        hi = self.comm.allreduce(float(local.max()) if local.size else -math.inf, op=MPI.MAX)
        return lo, hi

    def destroy(self) -> None:
        if self._reaction_vec is not None:
            self._reaction_vec.destroy()
        self._cache.destroy()
        self._ksp.destroy()
        self._A.destroy()
        self._b.destroy()
        self._dx_vec.destroy()
        self._b_old.destroy()
        if self._b_old_prev is not None:
            self._b_old_prev.destroy()


def _match_points(points: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Index into `reference` of each row of `points` (same point sets, any order)."""
    from scipy.spatial import cKDTree

    dist, idx = cKDTree(reference).query(points)
    if dist.size and dist.max() > 1e-10 * max(1.0, np.abs(reference).max()):
        raise SolverError("fluid: mesh velocity nodes do not match the geometry nodes")
    return idx
