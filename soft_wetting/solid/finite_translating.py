"""The finite-strain Kelvin–Voigt wall on the translating reference annulus.

`translating.TranslatingLayer`'s frame (the material moves through a fixed frame mesh at −V_f e_s,
the unknowns (d, v, p) with v = ḋ the material velocity, the transport of d with its SUPG weight,
d = 0 where material enters) with `finite_forms`'s momentum and constraint in place of the linear
ones: incompressible neo-Hookean elasticity, Kelvin–Voigt viscosity on the rate of deformation,
γ_s on the current surface, the coupler's force on the current wall.

Why this is exact on a translating reference: a frame point ζ holds, at time t, the material whose
reference position is X = ζ + X_f(t). A translation does not change gradients, so F = I + Grad_ζ d
is the deformation gradient of that material, and the material rate of F is Grad_ζ v (the
material derivative commutes with the reference gradient). Hence the first Piola stress of
`finite_forms.first_piola` with the rate ḋ = v, and the transport rows of `TranslatingLayer`
(linear in d and v at any strain: ḋ = ∂_t d − V_f ∂_s d) are unchanged. At V_f = 0 the transport
rows give ḋ = (d^{n+1} − d^n)/Δt exactly in the displacement's space, and a step is the
lab-frame `FiniteStrainLayer`'s (tested).

Newton on the whole residual (`finite_strain.NewtonSteps`: the exact Jacobian factorised every
iteration, damped by halving), so the factorisation is always fresh.
"""

from __future__ import annotations

import soft_wetting._petsc  # noqa: F401
from soft_wetting._petsc import PETSc

import dolfinx.fem.petsc as fem_petsc
import numpy as np
import ufl
from dolfinx import fem

from soft_wetting.errors import SolverError
from soft_wetting.mesh.tags import FacetTag
from soft_wetting.solid import finite_forms, forms
from soft_wetting.solid.finite_strain import NewtonSteps
from soft_wetting.solid.translating import TranslatingLayer


class FiniteTranslatingLayer(NewtonSteps, TranslatingLayer):
    """Neo-Hookean Kelvin–Voigt layer in a frame translating at ``frame_velocity``.

    The face of `TranslatingLayer` (the coupler's ``read``/``solve``/``write``/``advance``,
    ``wall_velocity``, ``mesh_velocity``, save/restore, the observables). Differences in meaning,
    as for `FiniteStrainLayer`: ``interface_load = "traction"`` is a traction per *current* wall
    length; ``params.surface_form`` and ``params.reference_tension`` do not apply;
    ``newton_iterations`` counts the iterations of the last solve. No ``factorisation`` argument:
    each Newton iteration factorises its own Jacobian.
    """

    def __init__(self, *args, **kwargs) -> None:
        if kwargs.pop("factorisation", None) is not None:
            raise ValueError("the finite-strain wall factorises its Jacobians afresh: no "
                             "factorisation settings")
        super().__init__(*args, **kwargs)
        self._dw = fem_petsc.create_vector(self.W)
        self._w_accepted = self.w.x.array.copy()  # (d^n, v^n, p^n): every Newton solve starts here

    def _build_forms(self) -> None:
        msh, kin, lp = self.mesh, self.kin, self.load
        self.c0 = fem.Constant(msh, PETSc.ScalarType(1.0))
        self.speed = fem.Constant(msh, PETSc.ScalarType(0.0))
        meta = {"quadrature_degree": finite_forms.QUADRATURE_DEGREE}
        dx = ufl.Measure("dx", domain=msh, metadata=meta)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=self.facet_tags, metadata=meta)
        ds_free = ds(int(FacetTag.FREE_SURFACE))
        T = forms.traction_profile(lp.kind, kin.wall_coordinate - self.load_centre,
                                   eps_over_ell=lp.eps_over_ell, gamma_ratio=lp.gamma_ratio,
                                   width=lp.width, pressure=lp.pressure)
        dead_load = self.load_on * T * kin.toward_fluid
        current = self.traction_ext if self.interface_load == "traction" else None
        d, v, p = ufl.split(self.w)
        chi, psi, q = ufl.TestFunctions(self.W)
        gamma = fem.Constant(msh, PETSc.ScalarType(self.params.surface_tension))
        eta = (fem.Constant(msh, PETSc.ScalarType(self.params.viscosity))
               if self.params.viscosity != 0.0 else None)
        R = finite_forms.step_residual(kin, d, p, psi, q, v, eta, gamma, ufl.FacetNormal(msh),
                                       dx, ds_free, dead_load, current)
        # transport, tested with the SUPG weight of `translating_matrix_parts`
        weight_fn = chi - ufl.CellDiameter(msh) * self.upwind * kin.wall_derivative(chi)
        rate = self.c0 * d + self.c1 * self.d_n + self.c2 * self.d_nm1
        R += (ufl.dot(rate - self.speed * kin.wall_derivative(d) - v, weight_fn)
              * kin.weight * dx)
        self.residual_form = fem.form(R)
        self.jacobian_form = fem.form(ufl.derivative(R, self.w, ufl.TrialFunction(self.W)))
        self._b = fem_petsc.create_vector(self.W)

    @property
    def _force_rows(self):
        return self.v_map[self._iface]

    def solve(self) -> None:
        """Newton for the step t → t + Δt at the current V_f from the accepted state."""
        if self._dt is None:
            raise SolverError("solid: set_time_step(dt) before solve()")
        dt, speed = self._dt, self._frame_velocity
        t_new = self.t + dt
        self.load_centre.value = self.load.centre(t_new) - (self._position + speed * dt)
        self.load_on.value = 1.0 if t_new >= self.load.start_time - 1e-12 else 0.0
        c0, c1, c2 = self.rate_coefficients(dt)
        self.c0.value, self.c1.value, self.c2.value = c0, c1, c2
        self.speed.value = speed
        self.upwind.value = 0.25 * np.sign(speed)
        self._newton(dt, t_new)
        self.d_new.x.array[:] = self.w.x.array[self.d_map]
        self.v_new.x.array[:] = self.w.x.array[self.v_map]
        self._solved = (dt, speed, c0, c1, c2)
