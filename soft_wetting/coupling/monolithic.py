"""One coupled time step solved monolithically, for checking the partitioned coupler (serial).

The step the Dirichlet–Neumann coupler iterates (`system.CoupledSoftWetting.try_step`) is one
algebraic system in z = (x, w): x the fluid's mixed (c, μ, u, p) dofs, w the solid's (d, p) dofs,
both on their fixed meshes of this step. Built here from the two modules' own operators:

* fluid rows, except at the wall velocity dofs: the linearised step the fluid solves,
  F(xⁿ) + J(xⁿ)(x − xⁿ) = 0 (xⁿ: the fluid's `linearisation_point`, BDF2's extrapolation;
  J assembled *without* the wall Dirichlet rows), and x = g on the
  fluid's other Dirichlet dofs (inflow, axis, …);
* fluid wall velocity rows: continuity u_wall = P(c₀ d + c₁ dⁿ + c₂ dⁿ⁻¹) on the interface: the
  solid's velocity by its own time scheme (BE/BDF2 coefficients), P the interface transfer
  (a permutation on the conforming tube);
* solid rows: A_s w − b_s + Eᵀ Pᵀ R(x) = 0, R(x) = the fluid's wall reaction ∫_Γ(σn)·φ_i (the
  fluid momentum residual at the wall rows, capillary stress included): the two momentum
  residuals summed at the interface = traction balance (force on the solid = −R, Newton's third
  law stated here, not taken from the fluid's `write`); E puts interface values into the solid's
  rows, and the solid's own Dirichlet rows (clamped ends) stay; with the solid's
  `load_direction = "normal"` only the reference-normal part of −R loads it, as in its `read`.

Everything is linear but R, which is the fluid's residual evaluated at the new state; Newton on
z with R's exact Jacobian (∂R/∂x assembled from the reaction form) converges in a few
iterations. The modules' PETSc matrices are copied to scipy, glued there and factorised by
MUMPS on one rank, so this is serial. It reads the modules' read-only surfaces (the fluid's
compiled `J`, `F`, `bcs`, `wall_bc`, `old_levels_rhs`, wall dofs, `step_data`; the solid's `A`,
`b`, `rate_coefficients`) and changes neither module's state (with BDF2 it moves the fluid mesh
to the step's predicted geometry, a trial move as the partitioned step makes).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import soft_wetting._petsc  # noqa: F401

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc
from scipy import sparse

from soft_wetting.errors import NotYetImplemented, SolverError
from soft_wetting.fluid import forms as fluid_forms


def _csr(mat: PETSc.Mat) -> sparse.csr_matrix:
    indptr, indices, data = mat.getValuesCSR()
    return sparse.csr_matrix((data, indices, indptr), shape=mat.getSize())


def _vector(form) -> np.ndarray:
    vec = fem_petsc.assemble_vector(form)
    vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    out = vec.array_r.copy()
    vec.destroy()
    return out


class _DirectSolve:
    """MUMPS LU of one scipy matrix (serial), for one or many right-hand sides."""

    def __init__(self, matrix: sparse.csr_matrix):
        matrix = matrix.tocsr()
        self.A = PETSc.Mat().createAIJ(size=matrix.shape, comm=PETSc.COMM_SELF,
                                       csr=(matrix.indptr, matrix.indices, matrix.data))
        self.A.assemble()
        self.ksp = PETSc.KSP().create(PETSc.COMM_SELF)
        self.ksp.setOperators(self.A)
        self.ksp.setType("preonly")
        pc = self.ksp.getPC()
        pc.setType("lu")
        pc.setFactorSolverType("mumps")
        self.ksp.setUp()

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """A⁻¹ rhs for a vector or the columns of a dense matrix."""
        rhs = np.asarray(rhs, dtype=float)
        if rhs.ndim == 1:
            b, x = self.A.createVecRight(), self.A.createVecLeft()
            b.array[:] = rhs
            self.ksp.solve(b, x)
            if self.ksp.getConvergedReason() < 0:
                raise SolverError("monolithic step: the LU solve failed")
            out = x.array.copy()
            b.destroy()
            x.destroy()
            return out
        B = PETSc.Mat().createDense(rhs.shape, array=np.asfortranarray(rhs),
                                    comm=PETSc.COMM_SELF)
        X = PETSc.Mat().createDense(rhs.shape, comm=PETSc.COMM_SELF)
        X.setUp()
        self.ksp.getPC().getFactorMatrix().matSolve(B, X)
        out = X.getDenseArray().copy()
        B.destroy()
        X.destroy()
        return out

    def destroy(self) -> None:
        self.ksp.destroy()
        self.A.destroy()


def _rows(n: int, rows: np.ndarray) -> sparse.csr_matrix:
    """Diagonal 0/1 matrix selecting `rows` of an n-vector."""
    mask = np.zeros(n)
    mask[rows] = 1.0
    return sparse.diags(mask, format="csr")


@dataclass
class MonolithicStep:
    """The monolithic solution of one step, in the modules' own layouts."""

    fluid_state: np.ndarray  # the fluid's mixed array x (c, μ, u, p)
    solid_state: np.ndarray  # the solid's mixed array w (d, p)
    displacement: np.ndarray  # d^{n+1} on the solid's displacement space V0
    interface_velocity: np.ndarray  # at the fluid's wall dofs (layout of fluid.read)
    wall_force: np.ndarray  # force on the wall, −R, at the fluid's wall dofs (fluid.write)
    newton_corrections: list[float] = field(default_factory=list)  # ‖Δz‖/‖z‖ per iteration


class MonolithicCoupledStep:
    """The coupled step t → t + Δt of `CoupledSoftWetting` as one system (see the module doc).

    Built from the system's accepted state (the one a partitioned `try_step(t, dt)` would start
    from) and Δt. Building and solving overwrite the modules' unaccepted solve results (the fluid's
    x, the solid's w): `restore_state` before running the partitioned step from the same state.
    """

    def __init__(self, system, dt: float):
        if system.comm.size != 1:
            raise NotYetImplemented("the monolithic step gathers both modules' matrices into "
                                    "scipy: serial only")
        self.fluid, self.solid = system.fluid, system.solid
        self.dt = float(dt)
        fluid, solid = self.fluid, self.solid
        fluid.set_time_step(self.dt)
        solid.set_time_step(self.dt)
        system.prepare_geometry(self.dt)  # the step's fluid mesh (BDF2: predicted; a trial move)

        # --- fluid: residual and Jacobian of the linearised step at the accepted state
        self.x_lin = fluid.linearisation_point().copy()  # xⁿ, or BDF2's extrapolation of it
        self._set_fluid_state(self.x_lin)
        J = fem_petsc.assemble_matrix(fluid.J)
        J.assemble()
        self.J = _csr(J)
        J.destroy()
        self.F0 = _vector(fluid.F) + fluid.old_levels_rhs
        self.n_f = self.x_lin.size
        self.wall = np.asarray(fluid.wall_dofs_mixed)
        # the wall BC's data is the coupler's input; it sits on exactly the wall dofs
        if not np.array_equal(np.sort(fluid.wall_bc.dof_indices()[0]), np.sort(self.wall)):
            raise SolverError("monolithic step: the fluid's wall Dirichlet BC is not on its "
                              "wall dofs")
        self.g = np.zeros(self.n_f)
        other = []
        for bc in fluid.bcs:
            if bc is not fluid.wall_bc:
                bc.set(self.g)
                other.append(bc.dof_indices()[0])
        # the fluid applies its wall BC last: at dofs it shares with another BC its data win
        self.fixed = np.setdiff1d(np.concatenate(other), self.wall)
        self.free = np.setdiff1d(np.arange(self.n_f), np.union1d(self.fixed, self.wall))
        # ∂R/∂x: the reaction form's Jacobian (R itself is the fluid's own `wall_reaction`)
        state = ufl.split(fluid.x)
        react = fluid_forms.wall_reaction_form(state, ufl.TestFunctions(fluid.W),
                                               fluid.step_data, fluid.coeffs, fluid.dx,
                                               fluid.ds_wall)
        self._dreact = fem.form(ufl.derivative(react, fluid.x, ufl.TrialFunction(fluid.W)))

        # --- solid: its matrix and load-free right-hand side of this step (its own solve)
        solid.read(np.zeros_like(solid.interface_dofs(), dtype=float))
        solid.solve()
        self.A_s = _csr(solid.A)
        self.b_s = solid.b.array_r.copy()
        self.n_s = self.b_s.size
        self.c0, c1, c2 = solid.rate_coefficients(self.dt)
        self.history = c1 * solid.d_n.x.array + c2 * solid.d_nm1.x.array  # on V0
        iface = solid.interface_dofs()
        self.solid_rows = np.asarray(solid.v0_to_w)[iface]  # interface dofs in w
        solid_fixed = np.concatenate([bc.dof_indices()[0] for bc in solid.bcs])
        self.load_mask = ~np.isin(self.solid_rows, solid_fixed)  # set_bc wipes loads there
        # only the components the solid lets act (all, or the reference-normal ones)
        self.load_mask &= solid.acting_load(np.ones(iface.size)) != 0.0
        # transfer: fluid wall values = T · solid interface values (node-major, 2 components)
        self.T = sparse.kron(system.parts.force_transfer.matrix, sparse.identity(2),
                             format="csr")
        self.E = sparse.csr_matrix(  # solid interface value k -> solid row solid_rows[k]
            (np.ones(iface.size), (self.solid_rows, np.arange(iface.size))),
            shape=(self.n_s, iface.size))
        self.history_iface = self.history[iface]
        self._static_blocks()
        self._lu = None

    # ----------------------------------------------------------------------- pieces
    def _set_fluid_state(self, x: np.ndarray) -> None:
        self.fluid.x.x.array[:] = x
        self.fluid.x.x.scatter_forward()

    def _static_blocks(self) -> None:
        n_f, n_s = self.n_f, self.n_s
        constrained = np.union1d(self.fixed, self.wall)
        self.M_ff = (_rows(n_f, self.free) @ self.J + _rows(n_f, constrained)).tocsr()
        # wall rows: u_wall − T(c0 d_iface + history) = 0
        pick = sparse.csr_matrix((np.ones(self.solid_rows.size),
                                  (np.arange(self.solid_rows.size), self.solid_rows)),
                                 shape=(self.solid_rows.size, n_s))
        block = -self.c0 * (self.T @ pick)
        W = sparse.csr_matrix((np.ones(self.wall.size), (self.wall, np.arange(self.wall.size))),
                              shape=(n_f, self.wall.size))
        self.M_fs = (W @ block).tocsr()
        self._load = self.E @ sparse.diags(self.load_mask.astype(float)) @ self.T.T

    def velocity(self, w: np.ndarray) -> np.ndarray:
        """The solid's interface velocity c0 d + history at the fluid's wall dofs."""
        return self.T @ (self.c0 * w[self.solid_rows] + self.history_iface)

    def reaction(self, x: np.ndarray) -> np.ndarray:
        """R(x): the fluid's wall reaction at state x (its own assembly)."""
        self._set_fluid_state(x)
        return self.fluid.wall_reaction()

    def residual(self, z: np.ndarray) -> np.ndarray:
        """G(z) of the monolithic step (zero at its solution)."""
        x, w = z[: self.n_f], z[self.n_f:]
        g_f = np.zeros(self.n_f)
        g_f[self.free] = (self.F0 + self.J @ (x - self.x_lin))[self.free]
        g_f[self.fixed] = (x - self.g)[self.fixed]
        g_f[self.wall] = x[self.wall] - self.velocity(w)
        force = -self.reaction(x)  # the fluid's force on the wall (Newton's third law)
        g_s = self.A_s @ w - self.b_s - self._load @ force
        return np.concatenate([g_f, g_s])

    def jacobian(self, z: np.ndarray) -> sparse.csc_matrix:
        self._set_fluid_state(z[: self.n_f])
        K = fem_petsc.assemble_matrix(self._dreact)
        K.assemble()
        dR = _csr(K)[self.wall]
        K.destroy()
        self.reaction_jacobian = dR  # ∂R/∂x at the last state the Jacobian was taken
        M_sf = self._load @ dR
        return sparse.bmat([[self.M_ff, self.M_fs], [M_sf, self.A_s]], format="csc")

    def correction(self, z: np.ndarray) -> np.ndarray:
        """The Newton correction M(z)⁻¹ G(z) (also: the first-order distance of z from the
        monolithic solution)."""
        if self._lu is not None:
            self._lu.destroy()
        self._lu = _DirectSolve(self.jacobian(z))
        return self._lu.solve(self.residual(z))

    def continuity_sensitivity(self) -> np.ndarray:
        """M⁻¹E (n × wall dofs) at the last Jacobian: how z moves per unit residual in the
        continuity rows, i.e. the distance of a partitioned state from the monolithic one per
        unit interface residual (to first order)."""
        if self._lu is None:
            raise SolverError("monolithic step: solve() first")
        rhs = np.zeros((self.n_f + self.n_s, self.wall.size))
        rhs[self.wall, np.arange(self.wall.size)] = 1.0
        return self._lu.solve(rhs)

    # ------------------------------------------------------------------------ solve
    def initial_guess(self) -> np.ndarray:
        w0 = np.zeros(self.n_s)
        w0[np.asarray(self.solid.v0_to_w)] = self.solid.d_n.x.array
        return np.concatenate([self.x_lin, w0])

    def solve(self, rtol: float = 1e-13, max_iterations: int = 20) -> MonolithicStep:
        z = self.initial_guess()
        history = []
        for _ in range(max_iterations):
            dz = self.correction(z)
            z = z - dz
            history.append(float(np.linalg.norm(dz) / np.linalg.norm(z)))
            if history[-1] <= rtol:
                break
        else:
            raise SolverError(f"monolithic step: Newton did not converge ({history})")
        return self.unpack(z, history)

    def pack(self, fluid_state: np.ndarray, solid_state: np.ndarray) -> np.ndarray:
        return np.concatenate([fluid_state, solid_state])

    def unpack(self, z: np.ndarray, history=()) -> MonolithicStep:
        x, w = z[: self.n_f].copy(), z[self.n_f:].copy()
        return MonolithicStep(fluid_state=x, solid_state=w,
                              displacement=w[np.asarray(self.solid.v0_to_w)],
                              interface_velocity=self.velocity(w),
                              wall_force=-self.reaction(x), newton_corrections=list(history))
