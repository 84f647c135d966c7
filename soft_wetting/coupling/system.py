"""The coupled soft-wetting system: fluid + Kelvin–Voigt wall + transfer + ALE mesh + coupler.

One time step t → t + Δt (geometry explicit, MODEL §12):

1. the Dirichlet–Neumann coupler iterates on the fixed fluid mesh Ω^n: the fluid takes the wall
   velocity and returns its nodal wall force (capillary stress included), the solid takes that
   force and returns the interface velocity, until the interface residual meets the tolerances;
2. the solid's new wall displacement is extended harmonically into the fluid and the candidate
   mesh is checked (no crushed or inverted cell) — still inside the trial step, so a bad step is
   retried with a smaller Δt before anything is committed;
3. on acceptance both modules advance and the fluid mesh moves to X_ref + m^{n+1}; the mesh
   velocity (X^{n+1} − X^n)/Δt enters the next step's transport terms.

With ``time.scheme = "bdf2"`` the geometry is predicted instead of lagged: before step 1 the
fluid mesh moves to X_ref + m*, m* = m^n + ω(m^n − m^{n−1}) (ω = Δt/Δt_prev; the extension is
linear, so this is the extension of the extrapolated wall), the mesh at t^{n+1} to O(Δt²). The
lagged mesh is one step behind the wall, an O(Δt) error that would leave the coupled step first
order whatever the modules' rates (docs/coupled.md, "BDF2").

The fluid and the solid live on the two submeshes of one conforming tube mesh, or on two meshes
made separately (`mesh.conforming = false`); their interface dofs are paired by their reference
wall coordinate z (`LineInterfaceTransfer`: a permutation when they coincide).

In a translating frame (`frame.kind = "translating"`, `coupling.frame.FrameMotion`) the mesh moves
along the tube at V_f, held constant within a step: the solid is the `TranslatingLayer` (material
streams through the mesh at −V_f), the fluid's wall datum is the wall material's velocity in the
frame (ḋ − V_f e_z), its inflow the lab profile minus V_f, and the mesh follows X_ref + d as in the
lab frame, so the mesh velocity on Γ is ∂_t d. z_cl and v_cl are reported in the lab
(z = ζ + X_f); the angles and the ridge are measured in the mesh, where they are the same.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict

import soft_wetting._petsc  # noqa: F401

import numpy as np

from soft_wetting.config.schema import Scene
from soft_wetting.coupling.dirichlet_neumann import coupler_from_config
from soft_wetting.coupling.frame import FrameMotion
from soft_wetting.coupling.scene import CoupledParts, build_parts
from soft_wetting.coupling.transfer import SolidSeenFromFluid
from soft_wetting.errors import SolverError
from soft_wetting.fluid.observables import (
    contact_line_speed,
    contact_points,
    max_phase_change,
)
from soft_wetting.fluid.reservoir import reservoir_from_scene
from soft_wetting.fluid.timestep import PHASE_CHANGE, contact_line_step_limit
from soft_wetting.io.timeloop import StepResult


class Timed:
    """Wraps a coupled module so that the time of each of its calls is booked under a name."""

    def __init__(self, inner, name: str, timings: dict[str, float]):
        self.inner, self.name, self.timings = inner, name, timings

    def _timed(self, what: str, *args):
        t0 = time.perf_counter()
        out = getattr(self.inner, what)(*args)
        self.timings[f"{self.name} {what}"] += time.perf_counter() - t0
        return out

    def read(self, values):
        return self._timed("read", values)

    def solve(self):
        return self._timed("solve")

    def write(self):
        return self._timed("write")

    def wall_velocity(self):  # what the solid writes for the fluid: booked as its write
        t0 = time.perf_counter()
        out = self.inner.wall_velocity()
        self.timings[f"{self.name} write"] += time.perf_counter() - t0
        return out

    def save_state(self):
        return self.inner.save_state()

    def restore_state(self, state):
        self.inner.restore_state(state)

    def advance(self):
        return self._timed("advance")


class CoupledSoftWetting:
    """The `Stepper` of the coupled run (see `soft_wetting.io.timeloop`).

    `timings` accumulates wall time per part: "fluid solve", "fluid write" (the wall-force
    assembly), "solid read"/"solid write" (transfer + solid I/O), "solid solve", "mesh motion",
    "step" (the whole trial step) — what `benchmarks/coupling.py` reports.
    """

    def __init__(self, scene: Scene, comm, parts: CoupledParts | None = None,
                 extra_observables: tuple = ()):
        """`parts` from `build_parts` (default: built from the scene); `extra_observables`:
        functions of the system returning more metrics columns (a study's own measures, e.g.
        `soft_wetting.analysis.material_frame.material_frame`), appended to every row."""
        from soft_wetting.fluid.observables import Observer

        self.scene = scene
        self.comm = comm
        self.extra_observables = tuple(extra_observables)
        self.parts = parts or build_parts(scene, comm)
        self.fluid = self.parts.fluid_problem.solver
        self.solid = self.parts.solid
        self.motion = self.parts.mesh_motion
        self.observer = Observer(self.parts.fluid_problem)
        self.timings: dict[str, float] = defaultdict(float)
        solid_side = SolidSeenFromFluid(Timed(self.solid, "solid", self.timings),
                                        self.parts.force_transfer)
        self.coupler = coupler_from_config(scene.coupling,
                                           Timed(self.fluid, "fluid", self.timings),
                                           Timed(solid_side, "interface", self.timings), comm)
        self._candidate: np.ndarray | None = None
        self._dt: float | None = None
        # the predicted geometry (BDF2): the converged extensions m^n, m^{n−1} and Δt of step n
        self.predicts_geometry = scene.time.scheme == "bdf2"
        self._extensions: list[np.ndarray] = []
        self._extension_dt: float | None = None
        self.eps = self.parts.fluid_problem.coeffs.width
        self.writers = None
        self.frame: FrameMotion | None = None
        if scene.frame.kind == "translating":
            # behind a reservoir the contact line starts at rest (the reservoir takes up the
            # flux first); an imposed flux moves it at ≈ V̄ from the first steps
            at_rest = scene.forcing.inlet == "reservoir"
            self.frame = FrameMotion(scene.frame.velocity, self.fluid.inflow_speed,
                                     home=self._contact_line_in_mesh(),
                                     follow_time=scene.frame.follow_time_over_tau,
                                     initial_speed=0.0 if at_rest else None)
            self.frame.start(self.fluid.t, self.frame.home)
        self.reservoir = reservoir_from_scene(scene)

    # ------------------------------------------------------------------ the frame
    @property
    def frame_velocity(self) -> float:
        """V_f of the next step (0 in the lab frame)."""
        return 0.0 if self.frame is None else self.frame.velocity

    @property
    def frame_position(self) -> float:
        """X_f of the accepted state: lab z = mesh ζ + X_f (0 in the lab frame)."""
        return 0.0 if self.frame is None else self.frame.position

    def _contact_line_in_mesh(self) -> float:
        pts = contact_points(self.fluid)
        return float(pts[0][1]) if pts else math.nan

    # ------------------------------------------------------------------ the step
    def try_step(self, t: float, dt: float) -> StepResult:
        t0 = time.perf_counter()
        factorisations, krylov = self.fluid.factorisations, self.fluid.krylov_iterations_total
        solid_lu = self.solid.solver
        solid_factorisations = solid_lu.factorisations
        solid_krylov = solid_lu.krylov_iterations_total
        self.fluid.set_time_step(dt)
        self.solid.set_time_step(dt)
        if self.frame is not None:
            speed = self.frame.velocity
            self.solid.frame_velocity = speed
            if speed != self.fluid.frame_velocity:
                self.fluid.set_inflow_speed(self.fluid.inflow_speed, speed)
        if self.reservoir is not None:
            self.fluid.set_inlet_pressure(self.reservoir.pressure)
        self.prepare_geometry(dt)
        report = self.coupler.step(dt, accept=False)
        # the mesh this step's wall displacement asks for, checked before anything is committed
        t1 = time.perf_counter()
        d_wall = self.parts.mesh_transfer.values_to_fluid(
            self.solid.interface_displacement().reshape(-1, 2))
        self.motion.extend(d_wall)
        quality = self.motion.candidate_quality()
        self.timings["mesh motion"] += time.perf_counter() - t1
        self.timings["step"] += time.perf_counter() - t0
        self.timings["steps"] += 1
        self.timings["coupling iterations"] += report.iterations
        # the phase field first: a wild c pulls the wall hard enough to crush cells, and the
        # message should name the cause, not the symptom
        dc = max_phase_change(self.fluid)
        if dc > PHASE_CHANGE.reject:  # the fluid driver's rule: the interface moved ≳ 0.7ε
            raise SolverError(f"the phase field changed by {dc:.3f} > {PHASE_CHANGE.reject} "
                              "in one step")
        if quality < self.motion.min_area_ratio:
            raise SolverError(f"the fluid mesh would crush a cell to {quality:.3g} of its "
                              "reference area")
        self._candidate = self.motion.moved_coordinates()
        self._dt = dt
        target = max(1, self.scene.coupling.max_iterations // 3)
        difficulty = max(report.iterations / target, dc / PHASE_CHANGE.target)
        metrics = {"coupling_iterations": report.iterations,
                   "coupling_residual": report.final_residual,
                   "mesh_quality": quality, "max_phase_change": dc,
                   "fluid_factorisations": self.fluid.factorisations - factorisations,
                   "fluid_krylov_its": self.fluid.krylov_iterations_total - krylov,
                   "solid_factorisations": solid_lu.factorisations - solid_factorisations,
                   "solid_krylov_its": solid_lu.krylov_iterations_total - solid_krylov}
        # MODEL §13: the next step from the accepted states' v_cl (lab). The contact line drags
        # the phase field through the fluid mesh at v_cl − V_f, and its load through the mesh on
        # which the solid takes its time derivative: the wall material in the lab (v_cl), the
        # translating mesh in a translating frame (v_cl − V_f; a steady state there is a fixed
        # point of the step, whatever Δt)
        c1 = self.scene.time.contact_line_step
        v_cl = contact_line_speed(self.observer.cl_history)
        v_mesh = v_cl - self.frame_velocity
        dt_limit = contact_line_step_limit(v_mesh, v_cl if self.frame is None else v_mesh,
                                           self.eps, self.scene.mesh.contact_line_size_over_ell,
                                           c1)
        if c1 > 0.0:
            metrics["contact_line_dt_limit"] = dt_limit
        return StepResult(metrics, difficulty=difficulty, dt_limit=dt_limit)

    def prepare_geometry(self, dt: float) -> None:
        """The fluid mesh of the step Δt about to be solved: with BDF2 the predicted X_ref + m*
        (a trial move, undone by a retry or a restore; see the module docstring); with backward
        Euler nothing (the accepted mesh, lagged)."""
        if not self.predicts_geometry:
            return
        t1 = time.perf_counter()
        if len(self._extensions) == 2:
            omega = dt / self._extension_dt
            m_star = (1.0 + omega) * self._extensions[0] - omega * self._extensions[1]
        else:
            m_star = self.motion.m_old.x.array
        predicted = self.motion.coordinates_for(m_star)
        quality = self.motion.quality_of(predicted)
        if quality < self.motion.min_area_ratio:
            raise SolverError(f"the predicted fluid mesh would crush a cell to {quality:.3g} of "
                              "its reference area")
        self.fluid.set_geometry(predicted, dt, trial=True)
        self.timings["mesh motion"] += time.perf_counter() - t1

    def accept(self) -> None:
        if self.reservoir is not None:  # the lab inflow of the step, before the frame moves on
            self.reservoir.accepted(self._dt, self.fluid.inlet_mean_speed() + self.frame_velocity,
                                    contact_line_speed(self.observer.cl_history))
        self.observer.accepted()
        self.coupler.accept()  # a predicted mesh is committed with the fluid's state
        if self.predicts_geometry:
            self._extensions = [self.motion.m.x.array.copy(), *self._extensions[:1]]
            self._extension_dt = self._dt
        else:
            self.fluid.set_geometry(self._candidate, self._dt)
        self.motion.m_old.x.array[:] = self.motion.m.x.array
        self._candidate = None
        if self.frame is not None:
            self.frame.accepted(self.fluid.t, self._dt, self._contact_line_in_mesh())
            self.observer.frame_position = self.frame.position

    # --------------------------------------------------------------- observables
    def observables(self) -> dict[str, float]:
        """Fluid observables plus the ridge at the wall material under the contact line.

        H(s) lives on the wall's reference coordinate s while z_cl is a current position, and
        the wall also moves along itself (d_z ≈ 0.02–0.1ℓ under the contact line). The material
        point under the contact line solves s_cl + d_z(s_cl) = z_cl (a fixed point: |d_z'| ≪ 1);
        the ridge-tip rotation is −H′(s_cl) and the lag the distance from s_cl to the ridge top,
        as in the linear model, whose traction centre is such a material point.
        """
        from soft_wetting.solid.observables import central_slope, ridge_maximum, value_at

        row = self.observer.row()
        out = {k: row[k] for k in ("z_cl", "v_cl", "phi_iso_deg", "phi_force_deg", "apex",
                                   "mass_drift", "c_min", "c_max", "max_speed") if k in row}
        s, H, d_t = self.wall_profile()
        z_cl = row.get("z_cl", math.nan) - self.frame_position  # in the mesh, as s is
        if self.frame is not None:
            # the V_f that carried the frame to this state (the next step's is frame.velocity)
            out.update(z_cl_mesh=z_cl, frame_position=self.frame.position,
                       frame_velocity=self.frame.last_velocity)
        if self.reservoir is not None:
            out.update(reservoir_lag_over_ell=self.reservoir.lag,
                       inlet_pressure=self.reservoir.pressure)
            if self.reservoir.has_stiff_start:
                out["reservoir_starting"] = float(self.reservoir.starting)
        step = 0.4 * self.eps  # 4th-order central difference: no jumps as z_cl crosses edges
        z_top, h_top = ridge_maximum(s, H)
        out.update(phi_ridge_tip_deg=math.nan, ridge_lag_over_ell=math.nan,
                   wall_dz_at_cl_over_ell=math.nan, ridge_height_over_ell=h_top)
        if math.isfinite(z_cl) and s[0] + 2 * step < z_cl < s[-1] - 2 * step:
            s_cl = z_cl
            for _ in range(20):
                s_cl = z_cl - value_at(s, d_t, s_cl)
            out["phi_ridge_tip_deg"] = math.degrees(-central_slope(s, H, s_cl, step))
            out["ridge_lag_over_ell"] = z_top - s_cl
            out["wall_dz_at_cl_over_ell"] = z_cl - s_cl
        for extra in self.extra_observables:
            out.update(extra(self))
        return {k: float(v) for k, v in out.items()}

    def wall_profile(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sorted reference wall coordinate s, ridge height H(s), tangential displacement d_z(s)."""
        surface = self.solid.surface
        d = self.solid.d_n
        tangential = 1 - surface.normal_component
        local = d.x.array[surface.blocks * surface.bs + tangential]
        d_t = np.concatenate(surface.comm.allgather(local))[surface.order]
        return surface.s, surface.values(d), d_t

    # --------------------------------------------------------------- state, output
    def save_state(self) -> dict:
        state = {"fluid": self.fluid.save_state(), "solid": self.solid.save_state(),
                 "coupler": self.coupler.save_state(), "mesh_motion": self.motion.state(),
                 "observer": self.observer.state(),
                 # the time loop's seconds run on over a restart, so the modules' must too
                 "timings": dict(self.timings)}
        if self.predicts_geometry:
            state["extensions"] = {"dt": self._extension_dt,
                                   **{f"m{k}": m for k, m in enumerate(self._extensions)}}
        if self.frame is not None:
            state["frame"] = self.frame.state()
        if self.reservoir is not None:
            state["reservoir"] = self.reservoir.state()
        return state

    def restore_state(self, state: dict) -> None:
        self.fluid.restore_state(state["fluid"])
        self.solid.restore_state(state["solid"])
        self.coupler.restore_state(state["coupler"])
        self.motion.m.x.array[:] = state["mesh_motion"]["m"]
        self.motion.m_old.x.array[:] = state["mesh_motion"]["m_old"]
        if self.predicts_geometry:
            saved = state.get("extensions") or {}
            self._extension_dt = saved.get("dt")
            self._extensions = [np.asarray(saved[k]).copy() for k in ("m0", "m1") if k in saved]
        self.observer.restore(state["observer"])
        self.timings.clear()  # in place: the timed wrappers hold this dict
        self.timings.update(state.get("timings", {}))
        if self.frame is not None:
            self.frame.restore(state["frame"])
            self.observer.frame_position = self.frame.position
        if self.reservoir is not None:
            self.reservoir.restore(state["reservoir"])

    def open_writers(self, rundir) -> None:
        """VTX fields of both modules, and `ridge_profiles.csv` (H(z) at every field output)."""
        from soft_wetting.fluid.output import field_writers as fluid_writers
        from soft_wetting.solid.output import field_writers as solid_writers

        self.writers = (fluid_writers(self.fluid, rundir, True),
                        solid_writers(self.solid, rundir, self.comm))
        self._profiles = rundir.metrics("ridge_profiles.csv", resume=True)

    def write_fields(self, t: float) -> None:
        if self.writers is None:
            return
        from soft_wetting.fluid.output import write_fields as write_fluid
        from soft_wetting.solid.output import write_fields as write_solid

        write_fluid(self.writers[0], self.fluid, t)
        write_solid(self.writers[1], self.solid)
        s, H, d_t = self.wall_profile()
        z_cl = self.observables().get("z_cl", math.nan)
        # current lab positions along the wall
        for z, h in zip(s + d_t + self.frame_position, H, strict=True):
            self._profiles.append({"t_over_tau": t, "z_over_ell": float(z),
                                   "z_minus_z_cl_over_ell": float(z - z_cl),
                                   "H_over_ell": float(h)})

    def close(self) -> None:
        if self.writers is not None:
            for w in (*self.writers[0], *self.writers[1]):
                w.close()
            self.writers = None

    def dofs(self) -> dict[str, int]:
        W = self.fluid.W
        return {"fluid_dofs": W.dofmap.index_map.size_global * W.dofmap.index_map_bs,
                "solid_dofs": self.solid.dofs_global(),
                "interface_dofs": int(self.comm.allreduce(len(self.solid.interface_dofs())))}
