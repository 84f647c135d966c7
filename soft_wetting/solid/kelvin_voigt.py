"""The Kelvin–Voigt layer in the lab frame: implicit time stepping and the coupler-facing interface.

Unknowns per step: (d^{n+1}, p^{n+1}) in Taylor–Hood P2–P1 on the fixed reference mesh. The rate is
ḋ^{n+1} = c₀ d^{n+1} + c₁ d^n + c₂ d^{n−1}, backward Euler (c₀ = 1/Δt, c₁ = −1/Δt) or variable-step
BDF2 (ω = Δt_n/Δt_{n−1}: c₀ = (1+2ω)/((1+ω)Δt), c₁ = −(1+ω)/Δt, c₂ = ω²/((1+ω)Δt)); the first
BDF2 step is backward Euler. Kelvin–Voigt then reads as a Stokes-like problem with the effective
modulus 1 + η c₀: the matrix changes only with c₀, so it is factorised once per step size.
Displacement is bonded (d = 0) on ``BONDED`` and clamped on the two ends (far from the load).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import PETSc

import basix.ufl
import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from soft_wetting.errors import SolverError
from soft_wetting.factor_reuse import FactorisationSettings
from soft_wetting.fem_spaces import collapse
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.reporting import LOG
from soft_wetting.solid import forms
from soft_wetting.solid.linear_solver import DirectSolver
from soft_wetting.solid.observables import RidgeObservables, SurfaceProfile
from soft_wetting.time_scheme import SCHEMES, rate_coefficients

LOAD_DIRECTIONS = ("vector", "normal")


@dataclass(frozen=True)
class SolidParameters:
    """The layer's constitutive data in scaled units (G0 = 1, ℓ = 1, τ = 1 when η_s > 0).

    ``viscosity``: η_s in units of G0 τ (1 for Kelvin–Voigt, 0 for the elastic layer);
    ``surface_tension``: γ_s/(G0 ℓ) (1, or 0 without solid surface tension).
    """

    kind: str = "planar"
    viscosity: float = 1.0
    surface_tension: float = 1.0
    surface_form: str = "linearised"
    reference_tension: bool = True
    orientation: str | None = None  # free surface: "layer" (top, y = h_s) or "wall" (x[0] = R)
    # What of an interface load acts: "vector" (all of it) or "normal" (its component along the
    # reference normal: the geometrically linear load that matches the linearised γ_s term).
    load_direction: str = "vector"

    def __post_init__(self) -> None:
        if self.load_direction not in LOAD_DIRECTIONS:
            raise ValueError(f"load_direction {self.load_direction!r} not in {LOAD_DIRECTIONS}")


@dataclass(frozen=True)
class LoadSpec:
    """A prescribed normal traction on the free surface: centre s_c(t) = start + speed·t.

    Lengths in ℓ, speed V = v/v_ℓ, times in τ. The load is on for t ≥ ``start_time``.
    """

    kind: str = "phase_field"
    start: float = 0.0
    speed: float = 0.0
    eps_over_ell: float = 0.125
    gamma_ratio: float = 1.0
    width: float = 0.125
    pressure: float = 0.0
    start_time: float = 0.0

    def centre(self, t: float) -> float:
        return self.start + self.speed * t

    @property
    def slope_step(self) -> float:
        """δ of the rotation stencil: 0.4 × the load width (see `observables`)."""
        return 0.4 * (self.width if self.kind == "gaussian" else self.eps_over_ell)


def mixed_space(msh, n_vector: int = 1) -> fem.FunctionSpace:
    """Taylor–Hood: ``n_vector`` P2 vector fields and one P1 pressure."""
    cell = msh.basix_cell()
    p2 = basix.ufl.element("Lagrange", cell, 2, shape=(msh.geometry.dim,))
    p1 = basix.ufl.element("Lagrange", cell, 1)
    return fem.functionspace(msh, basix.ufl.mixed_element([p2] * n_vector + [p1]))


def zero_dirichlet(W: fem.FunctionSpace, sub: int, facet_tags, tags) -> fem.DirichletBC:
    """d = 0 on the facets with any of ``tags`` for mixed sub-space ``sub`` (a vector field)."""
    msh = W.mesh
    fdim = msh.topology.dim - 1
    facets = np.concatenate([facet_tags.find(int(t)) for t in tags])
    Vs, _ = collapse(W.sub(sub))
    zero = fem.Function(Vs)
    dofs = fem.locate_dofs_topological((W.sub(sub), Vs), fdim, facets)
    return fem.dirichletbc(zero, dofs, W.sub(sub))


class InterfaceLoadReader:
    """The coupler's load read by a layer (lab frame or translating frame alike).

    The layer sets ``_iface`` (its owned interface dofs), ``interface_load`` ("traction": the
    values load ``traction_ext`` on the free surface; "force": nodal forces added to the
    right-hand side as ``_force_acting``), ``params`` and ``kin``.
    """

    def read(self, values: np.ndarray) -> None:
        """Take the coupler's interface load (layout of :meth:`interface_dofs`)."""
        values = np.asarray(values, dtype=float)
        if values.shape != self._iface.shape:
            raise ValueError(f"interface load has {values.shape} values, expected "
                             f"{self._iface.shape}")
        self.force_ext = values.copy()  # as handed over (the transfer's conservation is tested)
        acting = self.acting_load(values)
        if self.interface_load == "traction":
            self.traction_ext.x.array[:] = 0.0
            self.traction_ext.x.array[self._iface] = acting
            self.traction_ext.x.scatter_forward()
        else:
            self._force_acting = acting

    def acting_load(self, values: np.ndarray) -> np.ndarray:
        """The part of an interface load (layout of :meth:`interface_dofs`) that acts: all of it,
        or with ``load_direction = "normal"`` its component along the reference normal."""
        acting = np.array(values, dtype=float)
        if self.params.load_direction == "normal":
            acting[self.kin.wall_index::2] = 0.0  # interleaved (x0, x1): the along-wall part
        return acting


class KelvinVoigtLayer(InterfaceLoadReader):
    """Lab-frame Kelvin–Voigt (or elastic) layer under a prescribed and/or coupler traction.

    Coupler face (``soft_wetting.coupling.interface.InterfaceSolver``): :meth:`read` takes the
    interface load on the owned free-surface dofs (layout of :meth:`interface_dofs`, interleaved
    components), :meth:`solve` computes the step ``t → t + dt`` from the accepted state,
    :meth:`write` returns the interface velocity ḋ of that solve, :meth:`advance` accepts it.
    ``interface_load`` chooses what ``read`` means: ``"traction"`` (values of a P2 traction field,
    integrated here) or ``"force"`` (the variationally consistent nodal reaction, added to the
    right-hand side as is). ``params.load_direction`` chooses which components of it act
    (:meth:`acting_load`).
    """

    def __init__(self, msh, facet_tags, params: SolidParameters | None = None,
                 load: LoadSpec | None = None, scheme: str = "backward_euler",
                 interface_load: str = "traction", petsc_options: dict | None = None,
                 prefix: str = "sw_solid_",
                 factorisation: FactorisationSettings | None = None) -> None:
        if scheme not in SCHEMES:
            raise ValueError(f"time scheme {scheme!r} not in {SCHEMES}")
        if interface_load not in ("traction", "force"):
            raise ValueError(f"interface_load {interface_load!r} not in ('traction', 'force')")
        params = params or SolidParameters()
        self.mesh, self.facet_tags, self.params, self.scheme = msh, facet_tags, params, scheme
        self.load = load or LoadSpec(kind="none")
        self.interface_load = interface_load
        self.comm = msh.comm
        self.W = mixed_space(msh, 1)
        self.V0, self.v0_to_w = collapse(self.W.sub(0))
        self.kin = forms.Kinematics(params.kind, ufl.SpatialCoordinate(msh), params.orientation)
        self.bcs = [zero_dirichlet(self.W, 0, facet_tags, (FacetTag.BONDED,
                                                            FacetTag.SOLID_INLET_END,
                                                            FacetTag.SOLID_OUTLET_END))]
        # State: accepted displacements d^n, d^{n-1}, time, and the last accepted step.
        self.d_n = fem.Function(self.V0, name="displacement")
        self.d_nm1 = fem.Function(self.V0)
        self.t = 0.0
        self.dt_prev: float | None = None
        self.steps = 0
        # Solve result (not yet accepted).
        self.w = fem.Function(self.W)
        self.d_new = fem.Function(self.V0, name="displacement")
        self.v_new = fem.Function(self.V0, name="velocity")
        self.v_n = fem.Function(self.V0, name="velocity")
        # Coefficients of the step.
        self.c0 = fem.Constant(msh, PETSc.ScalarType(1.0))
        self.c1 = fem.Constant(msh, PETSc.ScalarType(-1.0))
        self.c2 = fem.Constant(msh, PETSc.ScalarType(0.0))
        self.time = fem.Constant(msh, PETSc.ScalarType(0.0))
        self.load_on = fem.Constant(msh, PETSc.ScalarType(0.0))
        self.traction_ext = fem.Function(self.V0, name="interface_traction")
        self.force_ext = np.zeros(0)  # the last interface force read, as handed over
        self._force_acting = np.zeros(0)  # the part of it that loads the layer
        self.surface = SurfaceProfile(self.V0, facet_tags, params.kind,
                                      orientation=params.orientation)
        self._iface = self.surface.interface_dofs()
        self._build_forms()
        self.solver = DirectSolver(self.comm, prefix, petsc_options, factorisation)
        self._A = None
        self._c0_factorised: float | None = None
        self._dt = None

    @property
    def A(self) -> PETSc.Mat | None:
        """The assembled step matrix of the current step size (None before the first solve)."""
        return self._A

    @property
    def b(self) -> PETSc.Vec:
        """The right-hand side of the last solve (interface load and Dirichlet rows applied)."""
        return self._b

    # ----------------------------------------------------------------------------------------
    def _build_forms(self) -> None:
        msh, kin, lp = self.mesh, self.kin, self.load
        dx = ufl.Measure("dx", domain=msh)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=self.facet_tags)
        ds_free = ds(int(FacetTag.FREE_SURFACE))
        n = ufl.FacetNormal(msh)
        centre = lp.start + lp.speed * self.time
        T = forms.traction_profile(lp.kind, kin.wall_coordinate - centre,
                                   eps_over_ell=lp.eps_over_ell, gamma_ratio=lp.gamma_ratio,
                                   width=lp.width, pressure=lp.pressure)
        load_vector = self.load_on * T * kin.toward_fluid
        if self.interface_load == "traction":
            load_vector = load_vector + self.traction_ext
        d, p = ufl.TrialFunctions(self.W)
        psi, q = ufl.TestFunctions(self.W)
        history = self.c1 * self.d_n + self.c2 * self.d_nm1
        gamma = fem.Constant(msh, PETSc.ScalarType(self.params.surface_tension))
        eta = fem.Constant(msh, PETSc.ScalarType(self.params.viscosity))
        a, L = forms.time_step_forms(kin, (d, p), (psi, q), history, load_vector, eta, self.c0,
                                     gamma, n, dx, ds_free, self.params.surface_form,
                                     self.params.reference_tension)
        self.a_form = fem.form(a)
        self.L_form = fem.form(L)
        self._b = fem_petsc.create_vector(self.W)

    def rate_coefficients(self, dt: float) -> tuple[float, float, float]:
        """(c₀, c₁, c₂) of ḋ^{n+1} = c₀ d^{n+1} + c₁ d^n + c₂ d^{n−1} for a step Δt from here."""
        return rate_coefficients(self.scheme, dt, self.dt_prev)

    def _ensure_matrix(self, c0: float) -> None:
        effective = c0 * self.params.viscosity  # the matrix depends on c0 only through η c0
        if self._A is not None and self._c0_factorised is not None and math.isclose(
                effective, self._c0_factorised, rel_tol=1e-12, abs_tol=1e-300):
            return
        if self._A is None:  # one matrix object: reused factors stay attached to its KSP
            self._A = fem_petsc.create_matrix(self.a_form)
        self._A.zeroEntries()
        fem_petsc.assemble_matrix(self._A, self.a_form, bcs=self.bcs)
        self._A.assemble()
        self.solver.set_matrix(self._A, dt=1.0 / c0)
        self._c0_factorised = effective
        LOG.debug("solid matrix assembled for η c0 = %g", effective)

    # ---------------------------------------------------------------- coupler face -----------
    def interface_dofs(self) -> np.ndarray:
        """Owned free-surface dofs of the displacement space (unrolled, interleaved components)."""
        return self._iface

    def interface_coordinates(self) -> np.ndarray:
        """Coordinates (n, 2) of the owned interface dofs, one row per value of :meth:`write`."""
        xyz = self.V0.tabulate_dof_coordinates()[:, :2]
        return xyz[self._iface // self.V0.dofmap.index_map_bs]

    def set_time_step(self, dt: float) -> None:
        if not (dt > 0 and math.isfinite(dt)):
            raise SolverError(f"solid time step must be positive and finite, got {dt}")
        self._dt = float(dt)

    def _start_step(self) -> tuple[float, tuple[float, float, float], float]:
        """Δt, the time scheme's (c₀, c₁, c₂) and t + Δt of the step to solve, with the step's
        constants set (the coefficients, the time, whether the prescribed load acts)."""
        if self._dt is None:
            raise SolverError("solid: set_time_step(dt) before solve()")
        dt = self._dt
        c0, c1, c2 = self.rate_coefficients(dt)
        self.c0.value, self.c1.value, self.c2.value = c0, c1, c2
        t_new = self.t + dt
        self.time.value = t_new
        self.load_on.value = 1.0 if t_new >= self.load.start_time - 1e-12 else 0.0
        return dt, (c0, c1, c2), t_new

    def _set_velocity(self, coefficients: tuple[float, float, float]) -> None:
        """v^{n+1} = c₀ d^{n+1} + c₁ d^n + c₂ d^{n−1}: the scheme's rate of the solved d."""
        c0, c1, c2 = coefficients
        self.v_new.x.array[:] = (c0 * self.d_new.x.array + c1 * self.d_n.x.array
                                 + c2 * self.d_nm1.x.array)

    def solve(self) -> None:
        """Solve the step t → t + Δt from the accepted state (nothing is committed)."""
        dt, coefficients, t_new = self._start_step()
        self._ensure_matrix(coefficients[0])
        b = self._b
        with b.localForm() as local:
            local.set(0.0)
        fem_petsc.assemble_vector(b, self.L_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        if self.interface_load == "force" and self.force_ext.size:
            with b.localForm() as local:
                local.array[self.v0_to_w[self._iface]] += self._force_acting
        # Homogeneous Dirichlet data: lifting adds nothing, set_bc zeroes the constrained rows.
        fem_petsc.set_bc(b, self.bcs)
        self.solver.solve(b, self.w.x.petsc_vec)
        self.d_new.x.array[:] = self.w.x.array[self.v0_to_w]
        self._set_velocity(coefficients)
        finite = bool(np.all(np.isfinite(self.d_new.x.array)))
        if not self.comm.allreduce(finite, op=MPI.LAND):  # collective: every rank raises
            raise SolverError(f"solid solve produced NaN/inf at t = {t_new:g} τ (Δt = {dt:g} τ)")

    def write(self) -> np.ndarray:
        """Interface velocity ḋ of the last solve (accepted velocity before any solve)."""
        return self.v_new.x.array[self._iface].copy()

    def wall_velocity(self) -> np.ndarray:
        """The fluid's no-slip datum on the interface: in the lab frame the material velocity ḋ
        itself (`TranslatingLayer.wall_velocity` subtracts the frame's velocity)."""
        return self.write()

    def interface_displacement(self) -> np.ndarray:
        return self.d_new.x.array[self._iface].copy()

    def advance(self) -> None:
        """Accept the last solve."""
        self.d_nm1.x.array[:] = self.d_n.x.array
        self.d_n.x.array[:] = self.d_new.x.array
        self.v_n.x.array[:] = self.v_new.x.array
        self.t += self._dt
        self.dt_prev = self._dt
        self.steps += 1

    def save_state(self) -> dict:
        return {"d_n": self.d_n.x.array.copy(), "d_nm1": self.d_nm1.x.array.copy(),
                "v_n": self.v_n.x.array.copy(), "t": self.t, "dt_prev": self.dt_prev,
                "steps": self.steps}

    def restore_state(self, state: dict) -> None:
        self.d_n.x.array[:] = state["d_n"]
        self.d_nm1.x.array[:] = state["d_nm1"]
        self.v_n.x.array[:] = state["v_n"]
        self.d_new.x.array[:] = state["d_n"]
        self.v_new.x.array[:] = state["v_n"]
        self.t, self.dt_prev, self.steps = state["t"], state["dt_prev"], state["steps"]

    # ---------------------------------------------------------------- convenience ------------
    def step(self, dt: float) -> None:
        """Prescribed-load step: set Δt, solve, accept."""
        self.set_time_step(dt)
        self.solve()
        self.advance()

    def pressure(self) -> fem.Function:
        Q, q_map = collapse(self.W.sub(1))
        p = fem.Function(Q, name="pressure")
        p.x.array[:] = self.w.x.array[q_map]
        return p

    def observables(self) -> RidgeObservables:
        return self.surface.observables(self.d_n, self.load.centre(self.t), self.load.slope_step)

    def dofs_global(self) -> int:
        im = self.W.dofmap.index_map
        return im.size_global * self.W.dofmap.index_map_bs

    def destroy(self) -> None:
        if self._A is not None:
            self._A.destroy()
        self.solver.destroy()
        self._b.destroy()
