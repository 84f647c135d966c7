"""The Kelvin–Voigt layer on the translating reference annulus (MODEL §4 "Frame choice", §13).

The frame moves along the wall at V_f(t) (+s: +x of the flat layer, +z in the tube); its position
is X_f(t) = ∫V_f dt, and a frame point ζ is the lab point s = ζ + X_f. The material moves through
the frame at −V_f e_s. The displacement d(ζ, t) lives on the fixed frame mesh, and its material
rate is ḋ = ∂_t d − V_f ∂_s d (exact at any strain on a translating reference). The unknowns of a
step are (d^{n+1}, v^{n+1}, p^{n+1}), Taylor–Hood P2, P2, P1, with v = ḋ the material velocity:

* momentum (tested with the v-slot test function ψ, so that Dirichlet data on v replace its rows):
  ∫[2ε(d^{n+1}) + 2η ε(v^{n+1})]:ε(ψ) − p div ψ + γ_s stiffness(d^{n+1}, ψ) = ∫T·ψ + γ_s load;
* transport (tested with the d-slot test function χ, so that the inflow datum d = 0 replaces its
  rows): (d^{n+1} − d^n)/Δt − V_f ∂_s d^{n+1} − v^{n+1} = 0, backward Euler with V_f constant
  within the step (the caller's value), weighted by SUPG, χ − δ V_f ∂_s χ with δ = h/(4|V_f|);
  optionally variable-step BDF2 for ∂_t d at fixed ζ (c₀d^{n+1} + c₁d^n + c₂d^{n−1}, the
  coefficients of `KelvinVoigtLayer`; first step BE), V_f still taken at the new time level;
* incompressibility: −∫ q div d^{n+1} = 0 (on d, so the constraint does not drift).

Why this discretisation: ε(∂_s d) never appears (broken second derivatives of C⁰ elements would make
it inconsistent); only first derivatives of d enter. The SUPG weight multiplies the full strong
residual, time term included, so it is consistent at any h and Δt, and it damps the odd–even modes
plain Galerkin leaves in a first-order transport with an inflow datum. δ is exactly the one of the
steady co-moving solve (`forms.comoving_forms`): a steady state of this scheme (d^{n+1} = d^n) then
solves the co-moving equations themselves, so the time-dependent solver relaxes to the
`ComovingRidge` solution to round-off, whatever Δt (BDF2 too: c₀ + c₁ + c₂ = 0). Backward Euler
(or A-stable BDF2) with the implicit transport has no Courant limit on V_fΔt/h; BE is first
order in time (its transport error is measured in docs/solid.md), BDF2 second. At V_f = 0 the
transport rows are a projection in the displacement's own space, so d^{n+1} = d^n + Δt v^{n+1}
exactly and the step is that of `KelvinVoigtLayer` (the Stokes-like problem with viscosity
η + Δt and the pre-stress 2ε(d^n)); with BDF2 it is that layer's BDF2 step.

γ_s is semi-implicit on the reference surface: its stiffness acts on d^{n+1}, i.e. on the surface
position X_ref + d^{n+1} that the transport gives (the MODEL's "use w, not u": the surface moves
with w = ∂_t d, not with the material velocity v).

Boundary data (bonded wall rigid and moving with the material): d = v = 0 on ``BONDED``; v = 0 on
both ends (the material there moves at −V_f e_s in the frame); d = 0 only on the end where
material enters the frame (s = L for V_f > 0, s = 0 for V_f < 0, neither for V_f = 0), nothing for d
where it leaves. The wall velocity the fluid sees in the frame is v − V_f e_s
(:meth:`TranslatingLayer.wall_velocity`), the velocity of the frame mesh on Γ is ∂_t d
(:meth:`TranslatingLayer.mesh_velocity`); they differ by the tangential V_f ∂_s d, so (u − w)·n = 0.

The matrix depends on (Δt, V_f) and is linear in c₀ (1/Δt for backward Euler) and V_f for one sign
of V_f: its three parts (`translating_matrix_parts`) are assembled once per sign, and a new step's
matrix is their weighted sum. It is made again only when c₀ or V_f changes (a frame that follows
the contact line: every step; a constant V_f at a fixed Δt: never), and then factorised again,
or, with ``factorisation.mode = "reuse"``, preconditioned by older factors
(`soft_wetting.solid.linear_solver`).
"""

from __future__ import annotations

import math

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import PETSc

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from soft_wetting.errors import SolverError
from soft_wetting.factor_reuse import FactorisationSettings
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.reporting import LOG
from soft_wetting.solid import forms
from soft_wetting.solid.kelvin_voigt import (
    InterfaceLoadReader,
    LoadSpec,
    SolidParameters,
    mixed_space,
    zero_dirichlet,
)
from soft_wetting.solid.linear_solver import DirectSolver
from soft_wetting.solid.observables import RidgeObservables, SurfaceProfile
from soft_wetting.time_scheme import SCHEMES, rate_coefficients


def translating_matrix_parts(kin: forms.Kinematics, trial, test, history_rate, load_vector, eta,
                             upwind, gamma, n, dx, ds_surface, h,
                             surface_form: str = "linearised", reference_tension: bool = True):
    """One implicit step of (d, v, p) on the translating reference (module docstring): its
    bilinear form in the three parts that Δt and V_f weight, and its linear form.

    ∂_t d ≈ c₀·d^{n+1} + history_rate (backward Euler: c₀ = 1/Δt, history −d^n/Δt). The form is
    linear in c₀ and V_f for one sign of V_f: a = rest + c₀·rate + V_f·advection. ``upwind`` =
    sign(V_f)/4 is a Constant, so δ V_f = h sign(V_f)/4 is the SUPG weight of
    `forms.comoving_forms` with δ = h/(4|V_f|), and the forms are compiled once. Assembled once per
    sign, the parts make a new step's matrix a sum of three (`TranslatingLayer`), instead of an
    assembly every step.
    """
    d, v, p = trial
    chi, psi, q = test
    weight_fn = chi - h * upwind * kin.wall_derivative(chi)
    rest = (forms.elastic_viscous_stress_form(kin, d, v, psi, eta, dx)
            - p * kin.div(psi) * kin.weight * dx
            + forms.surface_tension_stiffness(kin, d, psi, n, gamma, ds_surface, surface_form)
            - ufl.dot(v, weight_fn) * kin.weight * dx
            - q * kin.div(d) * kin.weight * dx)
    rate = ufl.dot(d, weight_fn) * kin.weight * dx
    advection = -ufl.dot(kin.wall_derivative(d), weight_fn) * kin.weight * dx
    L = (ufl.dot(load_vector, psi) * kin.weight * ds_surface
         - ufl.dot(history_rate, weight_fn) * kin.weight * dx)
    if reference_tension:
        L += forms.surface_tension_load(kin, psi, n, gamma, ds_surface)
    return rest, rate, advection, L


def _collapsed(W, sub):
    space, dof_map = W.sub(sub).collapse()
    return space, np.asarray(dof_map[0] if isinstance(dof_map, list) else dof_map)


class TranslatingLayer(InterfaceLoadReader):
    """Kelvin–Voigt layer in a frame translating at ``frame_velocity`` along the wall.

    The coupler face is the one of `KelvinVoigtLayer` (``InterfaceSolver``): ``set_time_step``,
    ``read`` (interface load on the owned free-surface dofs, interleaved components; "traction" or
    "force" as ``interface_load``), ``solve`` (from the accepted state), ``write`` (the material
    velocity ḋ = v on the interface), ``interface_displacement``, ``advance``,
    ``save_state``/``restore_state``, ``interface_dofs``/``interface_coordinates`` (frame
    coordinates: the mesh never moves). Per step, set :attr:`frame_velocity` before ``solve``; it
    is part of the step, as Δt is. :meth:`wall_velocity` (v − V_f e_s) is what the fluid's no-slip
    condition needs in the frame, :meth:`mesh_velocity` (∂_t d) what its mesh motion needs.

    A ``load`` (LoadSpec) is prescribed in the lab: its centre is at ``start + speed·t`` in the lab
    and at that minus :attr:`frame_position` in the frame (fixed in the frame if speed = V_f).
    ``scheme``: "backward_euler" (default) or "bdf2" (variable step, first step BE).
    """

    def __init__(self, msh, facet_tags, params: SolidParameters | None = None,
                 load: LoadSpec | None = None, frame_velocity: float = 0.0,
                 scheme: str = "backward_euler", interface_load: str = "traction",
                 petsc_options: dict | None = None, prefix: str = "sw_solid_",
                 factorisation: FactorisationSettings | None = None) -> None:
        if scheme not in SCHEMES:
            raise ValueError(f"time scheme {scheme!r} not in {SCHEMES}")
        if interface_load not in ("traction", "force"):
            raise ValueError(f"interface_load {interface_load!r} not in ('traction', 'force')")
        self.scheme = scheme
        params = params or SolidParameters()
        self.mesh, self.facet_tags, self.params = msh, facet_tags, params
        self.load = load or LoadSpec(kind="none")
        self.interface_load = interface_load
        self.comm = msh.comm
        self.W = mixed_space(msh, 2)
        self.V0, self.d_map = _collapsed(self.W, 0)
        V1, self.v_map = _collapsed(self.W, 1)
        # d and v share one P2 space: the collapsed layouts must agree for V0 to hold both.
        if not np.array_equal(V1.tabulate_dof_coordinates(), self.V0.tabulate_dof_coordinates()):
            raise SolverError("translating solid: displacement and velocity dof layouts differ")
        self.kin = forms.Kinematics(params.kind, ufl.SpatialCoordinate(msh), params.orientation)
        bonded, inlet, outlet = (FacetTag.BONDED, FacetTag.SOLID_INLET_END,
                                 FacetTag.SOLID_OUTLET_END)
        v_bc = zero_dirichlet(self.W, 1, facet_tags, (bonded, inlet, outlet))
        # Keyed by sign(V_f): d = 0 where material enters (the material moves at −V_f e_s).
        self._bcs = {1: [zero_dirichlet(self.W, 0, facet_tags, (bonded, outlet)), v_bc],
                     -1: [zero_dirichlet(self.W, 0, facet_tags, (bonded, inlet)), v_bc],
                     0: [zero_dirichlet(self.W, 0, facet_tags, (bonded,)), v_bc]}
        # Accepted state.
        self.d_n = fem.Function(self.V0, name="displacement")
        self.d_nm1 = fem.Function(self.V0)
        self.v_n = fem.Function(self.V0, name="velocity")
        self.t = 0.0
        self.dt_prev: float | None = None
        self._position = 0.0
        self.steps = 0
        self._frame_velocity = 0.0
        self.frame_velocity = frame_velocity
        # Last solve (not yet accepted).
        self.w = fem.Function(self.W)
        self.d_new = fem.Function(self.V0, name="displacement")
        self.v_new = fem.Function(self.V0, name="velocity")
        self._solved: tuple | None = None  # (Δt, V_f, c₀, c₁, c₂) of the last solve
        # Step constants (c₀ and V_f weight the matrix parts, `_ensure_matrix`).
        self.c1 = fem.Constant(msh, PETSc.ScalarType(-1.0))
        self.c2 = fem.Constant(msh, PETSc.ScalarType(0.0))
        self.upwind = fem.Constant(msh, PETSc.ScalarType(0.0))
        self.load_centre = fem.Constant(msh, PETSc.ScalarType(0.0))
        self.load_on = fem.Constant(msh, PETSc.ScalarType(0.0))
        self.traction_ext = fem.Function(self.V0, name="interface_traction")
        self.force_ext = np.zeros(0)
        self._force_acting = np.zeros(0)
        self.surface = SurfaceProfile(self.V0, facet_tags, params.kind,
                                      orientation=params.orientation)
        self._iface = self.surface.interface_dofs()
        self._build_forms()
        self.solver = DirectSolver(self.comm, prefix, petsc_options, factorisation)
        self._A = None
        self._factorised_for: tuple[float, float] | None = None  # (c₀, V_f) of the matrix
        self._parts: tuple | None = None  # (rest, rate, advection) matrices of one sign of V_f
        self._parts_sign: int | None = None
        self._dt: float | None = None

    # ----------------------------------------------------------------------------------------
    def _build_forms(self) -> None:
        msh, kin, lp = self.mesh, self.kin, self.load
        dx = ufl.Measure("dx", domain=msh)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=self.facet_tags)
        ds_free = ds(int(FacetTag.FREE_SURFACE))
        T = forms.traction_profile(lp.kind, kin.wall_coordinate - self.load_centre,
                                   eps_over_ell=lp.eps_over_ell, gamma_ratio=lp.gamma_ratio,
                                   width=lp.width, pressure=lp.pressure)
        load_vector = self.load_on * T * kin.toward_fluid
        if self.interface_load == "traction":
            load_vector = load_vector + self.traction_ext
        gamma = fem.Constant(msh, PETSc.ScalarType(self.params.surface_tension))
        eta = fem.Constant(msh, PETSc.ScalarType(self.params.viscosity))
        history = self.c1 * self.d_n + self.c2 * self.d_nm1
        rest, rate, advection, L = translating_matrix_parts(
            kin, ufl.TrialFunctions(self.W), ufl.TestFunctions(self.W), history, load_vector,
            eta, self.upwind, gamma, ufl.FacetNormal(msh), dx, ds_free, ufl.CellDiameter(msh),
            self.params.surface_form, self.params.reference_tension)
        self.matrix_part_forms = tuple(fem.form(f) for f in (rest, rate, advection))
        self.L_form = fem.form(L)
        self._b = fem_petsc.create_vector(self.W)

    @property
    def bcs(self) -> list:
        """The Dirichlet conditions of the current frame velocity (inflow end by its sign)."""
        return self._bcs[int(np.sign(self._frame_velocity))]

    def rate_coefficients(self, dt: float) -> tuple[float, float, float]:
        """(c₀, c₁, c₂) of ∂_t d ≈ c₀ d^{n+1} + c₁ d^n + c₂ d^{n−1} for a step Δt from here."""
        return rate_coefficients(self.scheme, dt, self.dt_prev)

    def _ensure_matrix(self, c0: float, speed: float) -> None:
        key = (c0, speed)
        if self._A is not None and self._factorised_for == key:
            return
        # a sign change of V_f moves the inflow datum d = 0 and flips the SUPG weight: new parts,
        # and another matrix structure, which older factors do not precondition
        sign = int(np.sign(speed))
        rows_moved = self._parts_sign is not None and self._parts_sign != sign
        if self._parts_sign != sign:
            self._assemble_parts(sign)
        same = PETSc.Mat.Structure.SAME_NONZERO_PATTERN
        rest, rate, advection = self._parts
        if self._A is None:  # one matrix object: reused factors stay attached to its KSP
            self._A = rest.duplicate(copy=True)
        else:
            rest.copy(self._A, structure=same)
        self._A.axpy(c0, rate, structure=same)
        self._A.axpy(speed, advection, structure=same)
        self.solver.set_matrix(self._A, dt=1.0 / c0, refactor=rows_moved)
        self._factorised_for = key
        LOG.debug("translating solid matrix for c0 = %g, V_f = %g", c0, speed)

    def _assemble_parts(self, sign: int) -> None:
        """rest (with the unit diagonal of the Dirichlet rows), rate and advection (zero there)
        for one sign of V_f; the same sparsity pattern, so their sums need no new pattern."""
        self.upwind.value = 0.25 * sign
        bcs = self._bcs[sign]
        if self._parts is None:
            self._parts = tuple(fem_petsc.create_matrix(self.matrix_part_forms[0])
                                for _ in self.matrix_part_forms)
        for k, (M, form) in enumerate(zip(self._parts, self.matrix_part_forms, strict=True)):
            M.zeroEntries()
            fem_petsc.assemble_matrix(M, form, bcs=bcs, diag=1.0 if k == 0 else 0.0)
            M.assemble()
        self._parts_sign = sign

    # ---------------------------------------------------------------- per-step inputs --------
    @property
    def frame_velocity(self) -> float:
        """V_f of the next step (along +s); constant within a step and its coupling iterations."""
        return self._frame_velocity

    @frame_velocity.setter
    def frame_velocity(self, value: float) -> None:
        value = float(value)
        if not math.isfinite(value):
            raise SolverError(f"frame_velocity must be finite, got {value}")
        self._frame_velocity = value

    @property
    def frame_position(self) -> float:
        """X_f = ∫V_f dt over the accepted steps: lab s = frame ζ + X_f."""
        return self._position

    @property
    def inflow_tag(self) -> int | None:
        """The end where material enters the frame (d = 0 there), None at V_f = 0."""
        if self._frame_velocity == 0.0:
            return None
        return int(FacetTag.SOLID_OUTLET_END if self._frame_velocity > 0
                   else FacetTag.SOLID_INLET_END)

    @property
    def displacement(self) -> fem.Function:
        """Accepted d^n on the frame mesh (read only: copy before changing)."""
        return self.d_n

    @property
    def velocity(self) -> fem.Function:
        """Accepted material velocity v^n = ḋ on the frame mesh (read only)."""
        return self.v_n

    def set_time_step(self, dt: float) -> None:
        if not (dt > 0 and math.isfinite(dt)):
            raise SolverError(f"solid time step must be positive and finite, got {dt}")
        self._dt = float(dt)

    # ---------------------------------------------------------------- coupler face -----------
    def interface_dofs(self) -> np.ndarray:
        """Owned free-surface dofs of the displacement space (unrolled, interleaved components)."""
        return self._iface

    def interface_coordinates(self) -> np.ndarray:
        """Frame coordinates (n, 2) of the owned interface dofs, one row per interface value."""
        xyz = self.V0.tabulate_dof_coordinates()[:, :2]
        return xyz[self._iface // self.V0.dofmap.index_map_bs]

    def solve(self) -> None:
        """Solve the step t → t + Δt at the current V_f from the accepted state (no commit)."""
        if self._dt is None:
            raise SolverError("solid: set_time_step(dt) before solve()")
        dt, speed = self._dt, self._frame_velocity
        t_new = self.t + dt
        lab_centre = self.load.centre(t_new)
        self.load_centre.value = lab_centre - (self._position + speed * dt)
        self.load_on.value = 1.0 if t_new >= self.load.start_time - 1e-12 else 0.0
        c0, c1, c2 = self.rate_coefficients(dt)
        self.c1.value, self.c2.value = c1, c2
        self._ensure_matrix(c0, speed)
        b = self._b
        with b.localForm() as local:
            local.set(0.0)
        fem_petsc.assemble_vector(b, self.L_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        if self.interface_load == "force" and self.force_ext.size:
            with b.localForm() as local:
                local.array[self.v_map[self._iface]] += self._force_acting
        fem_petsc.set_bc(b, self.bcs)  # homogeneous data: no lifting needed
        self.solver.solve(b, self.w.x.petsc_vec)
        self.d_new.x.array[:] = self.w.x.array[self.d_map]
        self.v_new.x.array[:] = self.w.x.array[self.v_map]
        self._solved = (dt, speed, c0, c1, c2)
        finite = bool(np.all(np.isfinite(self.w.x.array)))
        if not self.comm.allreduce(finite, op=MPI.LAND):  # collective: every rank raises
            raise SolverError(f"translating solid solve produced NaN/inf at t = {t_new:g} τ "
                              f"(Δt = {dt:g} τ, V_f = {speed:g})")

    def write(self) -> np.ndarray:
        """Interface material velocity ḋ of the last solve (accepted one before any solve)."""
        return self.v_new.x.array[self._iface].copy()

    def interface_displacement(self) -> np.ndarray:
        return self.d_new.x.array[self._iface].copy()

    def wall_velocity(self) -> np.ndarray:
        """Velocity of the wall material in the frame, ḋ − V_f e_s, on the interface (last solve;
        accepted state before any): the fluid's no-slip datum in the translating frame."""
        values = self.write()
        speed = self._solved[1] if self._solved else self._frame_velocity
        values[self.kin.wall_index::2] -= speed
        return values

    def mesh_velocity(self) -> np.ndarray:
        """∂_t d on the interface as the scheme has it (BE: (d^{n+1} − d^n)/Δt): how Γ moves
        through the frame mesh."""
        if self._solved is None:
            return np.zeros(self._iface.size)
        c0, c1, c2 = self._solved[2:]
        i = self._iface
        return (c0 * self.d_new.x.array[i] + c1 * self.d_n.x.array[i]
                + c2 * self.d_nm1.x.array[i])

    def advance(self) -> None:
        """Accept the last solve (the frame moves by V_f Δt)."""
        if self._solved is None:
            raise SolverError("solid: solve() before advance()")
        dt, speed = self._solved[:2]
        self.d_nm1.x.array[:] = self.d_n.x.array
        self.d_n.x.array[:] = self.d_new.x.array
        self.v_n.x.array[:] = self.v_new.x.array
        self.t += dt
        self._position += speed * dt
        self.steps += 1
        self.dt_prev = dt
        self._solved = None

    def save_state(self) -> dict:
        return {"d_n": self.d_n.x.array.copy(), "d_nm1": self.d_nm1.x.array.copy(),
                "v_n": self.v_n.x.array.copy(), "t": self.t, "dt_prev": self.dt_prev,
                "frame_position": self._position, "frame_velocity": self._frame_velocity,
                "steps": self.steps}

    def restore_state(self, state: dict) -> None:
        self.d_n.x.array[:] = state["d_n"]
        self.d_nm1.x.array[:] = state["d_nm1"]
        self.v_n.x.array[:] = state["v_n"]
        self.d_new.x.array[:] = state["d_n"]
        self.v_new.x.array[:] = state["v_n"]
        self.t, self.steps, self.dt_prev = state["t"], state["steps"], state["dt_prev"]
        self._position = state["frame_position"]
        self.frame_velocity = state["frame_velocity"]
        self._solved = None

    # ---------------------------------------------------------------- convenience ------------
    def step(self, dt: float) -> None:
        """Prescribed-load step at the current frame velocity: set Δt, solve, accept."""
        self.set_time_step(dt)
        self.solve()
        self.advance()

    def load_centre_in_frame(self) -> float:
        """ζ of the prescribed load's centre at the accepted time."""
        return self.load.centre(self.t) - self._position

    def observables(self) -> RidgeObservables:
        """Ridge observables of d^n at the load centre (frame coordinates)."""
        return self.surface.observables(self.d_n, self.load_centre_in_frame(),
                                        self.load.slope_step)

    def profile(self) -> tuple[np.ndarray, np.ndarray]:
        """(ξ, H) of d^n along the surface, ξ relative to the load centre."""
        return self.surface.s - self.load_centre_in_frame(), self.surface.values(self.d_n)

    def dofs_global(self) -> int:
        return self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs

    def destroy(self) -> None:
        for M in (self._A, *(self._parts or ())):
            if M is not None:
                M.destroy()
        self.solver.destroy()
        self._b.destroy()
