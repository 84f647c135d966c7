"""The rigid-wall fluid run: scene → mesh → monolithic steps → metrics, fields, figures, summary.

`soft-wetting run` calls :func:`run` when the physics plan says fluid only (``solid.model =
"rigid"``). Three set-ups (:class:`FluidCase`): a meniscus driven through a tube by the Poiseuille
inflow (the paper's forcing on a rigid wall), a planar drop relaxing on a wall with angle θ, and a
rising bubble (Navier-Stokes, gravity). Everything inside is in scaled units (ℓ, τ, G0); the
summary reports the scales so that SI values can be recovered. The steps run on the shared time
loop (`soft_wetting.io.timeloop`, through `RigidWallFluid`), so checkpoints, restart, stops and
summary statuses are those of the solid-only and coupled runs.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass

import soft_wetting._petsc  # noqa: F401

import numpy as np
from mpi4py import MPI

from soft_wetting.config.scales import derived_groups
from soft_wetting.config.schema import Scene
from soft_wetting.errors import SceneError, SolverError
from soft_wetting.fluid import forms
from soft_wetting.fluid import observables as obs
from soft_wetting.fluid.solver import Boundaries, FluidSolver, NewtonSettings
from soft_wetting.fluid.timestep import StepController
from soft_wetting.io.timeloop import StepResult, run_time_loop
from soft_wetting.mesh.tags import FacetTag

LOG = logging.getLogger(__name__)
SETUPS = ("meniscus", "drop", "bubble")


@dataclass(frozen=True)
class FluidCase:
    """What the scene schema does not (yet) say about a fluid-only run; scaled units.

    The scene's ``fluid`` section may carry ``setup``, ``drop_radius`` and ``drop_centre_height``
    (SI) once the schema has them; until then the defaults below apply (see `case_from_scene`).

    Attributes:
        setup: "meniscus" (tube, Poiseuille inflow, do-nothing outflow), "drop" (planar half drop
            on the bottom wall x[1] = 0, symmetry x[0] = 0, closed box) or "bubble" (the phase
            c = -1 in a box with free-slip side x[0] = W, no-slip top and bottom).
        newton_mode: "linearised" (one Newton step per time step) or "newton".
        isoline_window_over_eps: the δ window of φ_iso (MODEL §8), in ε.
        force_window_over_eps: the half-width of the wall window of φ_F, in ε.
        drop_radius: initial drop/bubble radius (None: 0.125 of the box height for bubbles,
            half the smaller box side for drops).
        drop_centre_height: initial centre x[1] (None: 0 for drops, the Hysing 0.25 H for bubbles).
    """

    setup: str = "meniscus"
    newton_mode: str = "linearised"
    isoline_window_over_eps: tuple[float, float] = (4.0, 8.0)
    force_window_over_eps: float = 6.0
    drop_radius: float | None = None
    drop_centre_height: float | None = None


def case_from_scene(scene: Scene) -> FluidCase:
    """The run's set-up from the scene.

    An explicit ``fluid.setup`` key wins (once the schema has it); otherwise the set-up follows
    from the physics: inertia with gravity and no imposed speed → "bubble"; a planar scene with
    no imposed speed and θ ≠ 90° → "drop"; anything else → "meniscus".
    """
    ell = derived_groups(scene).ell
    f, fo = scene.fluid, scene.forcing
    setup = getattr(f, "setup", None)
    if setup is None:
        no_speed = all(getattr(fo, k) in (None, 0.0) for k in ("speed_ratio", "speed", "flux"))
        if f.inertia and f.gravity > 0.0 and no_speed:
            setup = "bubble"
        elif (no_speed and scene.geometry.kind == "planar"
              and abs(f.contact_angle_deg - 90.0) > 1e-9):
            setup = "drop"
        else:
            setup = "meniscus"
    if setup not in SETUPS:
        raise SceneError(f"fluid.setup = {setup!r} is not allowed: choose one of {SETUPS}")
    radius = getattr(f, "drop_radius", None)
    height = getattr(f, "drop_centre_height", None)
    return FluidCase(setup=setup,
                     drop_radius=None if radius is None else radius / ell,
                     drop_centre_height=None if height is None else height / ell)


def coefficients_from_scene(scene: Scene, capillary_form: str = "potential"
                            ) -> forms.FluidCoefficients:
    g = derived_groups(scene)
    f = scene.fluid
    return forms.FluidCoefficients(
        surface_tension=g.gamma_ratio, width=g.eps_over_ell, mobility=g.mobility_scaled,
        viscosity_liquid=g.viscosity_liquid_scaled, viscosity_ambient=g.viscosity_ambient_scaled,
        density_liquid=f.density_liquid / g.density_scale,
        density_ambient=f.density_ambient / g.density_scale,
        gravity=g.gravity_scaled if f.inertia else 0.0,
        contact_angle_deg=f.contact_angle_deg, axisymmetric=scene.geometry.kind == "axisymmetric",
        inertia=f.inertia, capillary_form=capillary_form)


@dataclass
class Problem:
    """A built fluid problem: the solver, its case and the initial phase field."""

    solver: FluidSolver
    case: FluidCase
    coeffs: forms.FluidCoefficients
    radius: float
    length: float


def meniscus_distance(x0, x1, radius: float, z_m: float, theta_deg: float):
    """Signed distance (positive in the liquid) to the equilibrium meniscus meeting the wall
    x[0] = `radius` at Young's angle θ at the height x[1] = `z_m`.

    The liquid (c = +1) fills x[1] < z_m and θ is measured through it. The equilibrium shape is a
    surface of constant curvature meeting the wall at θ: a sphere (tube) or a circle (channel)
    of radius ρ = R/|cos θ| centred on the axis, here taken with the contact line on the wall at
    z_m, where the mesh refines it. For θ < 90° the liquid climbs the wall: the centre lies above,
    x[1] = z_m + ρ sin θ, and the liquid is outside the circle, below its lower half. For
    θ > 90° the picture of 180° − θ is mirrored about z_m and the phases swapped: the centre
    lies below and the liquid inside. Above the centre's height (θ < 90°) the nearest
    point of the lower half is its rim, so the distance never changes sign far from the
    meniscus. At θ = 90° (|cos θ| below 1e-12) this is the flat meniscus, z_m − x[1], exactly.
    """
    cos_t = math.cos(math.radians(theta_deg))
    if abs(cos_t) < 1e-12:
        return z_m - x1
    rho = radius / abs(cos_t)
    rise = rho * math.sin(math.radians(theta_deg))  # centre height above (θ < 90°) z_m
    side = 1.0 if cos_t > 0.0 else -1.0
    w = side * (x1 - z_m)  # height above the contact line, mirrored for θ > 90°
    u = w - rise  # height above the centre
    # |x − centre| − ρ of the lower half (liquid outside, θ < 90° picture), written without
    # the cancellation of two large numbers near 90° (ρ² − rise² = R²)
    lower = (x0**2 - radius**2 + w * (w - 2.0 * rise)) / (np.hypot(x0, u) + rho)
    upper = -np.hypot(u, np.maximum(rho - np.abs(x0), 0.0))  # the rim, for points above
    return side * np.where(u <= 0.0, lower, upper)


def meniscus_profile(radius: float, z_m: float, theta_deg: float, eps: float):
    """c = tanh(d/(√2ε)) of the equilibrium meniscus (`meniscus_distance`), as a callable of x.

    A run at θ ≠ 90° started from the flat meniscus would first have to turn the interface at
    the wall by 90° − θ within one cell: that first step is far from the accepted state and the
    linearised step throws c far outside [−1, 1]. Started from the equilibrium shape, the
    wetting condition σ̃ε ∂_n c = −γ_fs′(c) holds at the wall from the start (∂_n d = cos θ
    there) and the first steps only relax the profile.
    """
    scale = math.sqrt(2.0) * eps
    return lambda x: np.tanh(meniscus_distance(x[0], x[1], radius, z_m, theta_deg) / scale)


def meniscus_depth(radius: float, theta_deg: float) -> float:
    """Contact line to apex height of the equilibrium meniscus: R(1 − sin θ)/|cos θ|."""
    t = math.radians(theta_deg)
    return radius * (1.0 - math.sin(t)) / max(abs(math.cos(t)), 1e-300)


def _warn_if_cap_leaves_band(scene: Scene, radius: float, theta_deg: float) -> None:
    """The tube mesh refines a band of half-width mesh.interface_band_over_ell about z_m; a cap
    deeper than that crosses cells coarser than the interface, where the step cannot hold c."""
    m = scene.mesh
    depth = meniscus_depth(radius, theta_deg)
    if not m.file and depth > m.interface_band_over_ell:
        LOG.warning("the equilibrium meniscus at θ = %g° reaches %.3g ℓ from z_m, beyond the "
                    "refined band (mesh.interface_band_over_ell = %g): set it ≥ %.3g",
                    theta_deg, depth, m.interface_band_over_ell, depth)


def build_problem(scene: Scene, comm: MPI.Comm, case: FluidCase | None = None,
                  mesh_and_tags=None) -> Problem:
    """Mesh (or use `mesh_and_tags` = (mesh, facet_tags)), boundaries, solver, initial state."""
    case = case or case_from_scene(scene)
    groups = derived_groups(scene)
    coeffs = coefficients_from_scene(scene)
    R, L = groups.radius_over_ell, groups.length_over_ell
    eps = coeffs.width
    t = scene.time
    newton = NewtonSettings(mode=case.newton_mode)
    petsc_opts = scene.petsc.get("fluid", {})
    if case.setup == "meniscus":
        if mesh_and_tags is None:
            from soft_wetting.mesh import tube_from_scene

            part = tube_from_scene(scene, comm, parts=("fluid",)).parts["fluid"]
            mesh_and_tags = (part.mesh, part.facet_tags)
        msh, ft = mesh_and_tags
        bnd = Boundaries(ft, wall=(FacetTag.INTERFACE,), axis=(FacetTag.AXIS,),
                         inlet=(FacetTag.INLET,), outlet=(FacetTag.OUTLET,), radius=R)
        solver = FluidSolver(msh, coeffs, bnd, dt=t.dt_over_tau, newton=newton,
                             petsc_options=petsc_opts, inflow_speed=groups.speed_ratio)
        z_m = scene.geometry.meniscus_position * L
        _warn_if_cap_leaves_band(scene, R, coeffs.contact_angle_deg)
        solver.set_initial(meniscus_profile(R, z_m, coeffs.contact_angle_deg, eps))
    else:
        radius = case.drop_radius
        if case.setup == "drop":
            radius = radius if radius is not None else 0.5 * min(R, L)
            centre = case.drop_centre_height or 0.0
            phase = 1.0
        else:
            radius = radius if radius is not None else 0.25 * L / 2.0
            centre = case.drop_centre_height if case.drop_centre_height is not None else 0.25 * L
            phase = -1.0
        if mesh_and_tags is None:
            from soft_wetting.mesh import box

            size = scene.mesh.interface_size_over_ell  # a uniform box at the interface size
            part = box(R, L, size, kind=scene.geometry.kind, comm=comm).parts["box"]
            mesh_and_tags = (part.mesh, part.facet_tags)
        msh, ft = mesh_and_tags
        if case.setup == "drop":
            bnd = Boundaries(ft, wall=(FacetTag.BOTTOM,), axis=(FacetTag.LEFT,),
                             no_slip=(FacetTag.RIGHT, FacetTag.TOP), radius=R)
        else:
            bnd = Boundaries(ft, axis=(FacetTag.LEFT,), free_slip={int(FacetTag.RIGHT): 0},
                             no_slip=(FacetTag.BOTTOM, FacetTag.TOP), radius=R)
        solver = FluidSolver(msh, coeffs, bnd, dt=t.dt_over_tau, newton=newton,
                             petsc_options=petsc_opts)
        solver.set_initial(lambda x: phase * np.tanh(
            (radius - np.hypot(x[0], x[1] - centre)) / (math.sqrt(2.0) * eps)))
    return Problem(solver=solver, case=case, coeffs=coeffs, radius=R, length=L)


CL_SPEED_STATES = 5  # v_cl is the slope of z_cl(t) fitted over this many accepted states


def contact_line_speed(history: list[tuple[float, float]]) -> float:
    """v_cl: the least-squares slope of z_cl(t) over the (t, z_cl) pairs of `history`.

    MODEL §8 asks for dz_cl/dt "smoothed over a few steps": z_cl hops by a fraction of a cell
    as the contact line crosses wall nodes, and a one-step difference turns that into spikes
    of hop/Δt (a 0.007τ step gave 0.81 at V̄ = 0.3). A uniform motion is returned exactly.
    """
    pts = np.array([(t, z) for t, z in history if math.isfinite(z)], dtype=float)
    if len(pts) < 2 or np.ptp(pts[:, 0]) <= 0.0:
        return float("nan")
    t = pts[:, 0] - pts[:, 0].mean()
    return float(np.dot(t, pts[:, 1] - pts[:, 1].mean()) / np.dot(t, t))


class Observer:
    """The per-step observables of a set-up, as one flat dict (the metrics.csv row)."""

    def __init__(self, problem: Problem):
        self.p = problem
        self.mass0 = problem.solver.mass()
        self.size0 = None
        self.cl_history: list[tuple[float, float]] = []  # (t, z_cl) of the last few states
        self.outflow = 0.0  # ∫ boundary flux dt of the accepted steps

    def state(self) -> dict:
        """What the observables carry from step to step (checkpointed)."""
        t, z = zip(*self.cl_history, strict=True) if self.cl_history else ((), ())
        return {"mass0": self.mass0, "outflow": self.outflow,
                "cl_t": np.asarray(t, dtype=float), "cl_z": np.asarray(z, dtype=float)}

    def restore(self, state: dict) -> None:
        self.mass0, self.outflow = state["mass0"], state["outflow"]
        if "cl_t" in state:
            self.cl_history = [(float(t), float(z))
                               for t, z in zip(state["cl_t"], state["cl_z"], strict=True)]
        else:  # a checkpoint written before v_cl was smoothed: its last point only
            last = (state["last_t"], state["last_cl"])
            self.cl_history = [] if math.isnan(last[0]) else [last]

    def accepted(self, dt: float) -> None:
        """Book the step's boundary flux (call between solve and advance)."""
        self.outflow += dt * self.p.solver.boundary_flux()

    def row(self) -> dict:
        s = self.p.solver
        case = self.p.case
        eps = self.p.coeffs.width
        lo, hi = s.c_bounds()
        row = {"t": s.t, "dt": float(s.dt.value), "iterations": s.report.iterations,
               "residual0": s.report.residual_norm0,  # at the accepted state (both modes)
               "residual": s.report.residual_norm,  # after Newton (NaN: linearised, not formed)
               "c_min": lo, "c_max": hi,
               "mass": s.mass(), "max_speed": obs.max_speed(s)}
        if case.setup == "meniscus":
            inflow = self.p.solver.inflow_speed * (2.0 if s.coeffs.axisymmetric else 1.5)
            # ∫c changes only by what the ends let through: the drift is the balance's residual
            row["mass_drift"] = row["mass"] - self.mass0 + self.outflow
            pts = obs.contact_points(s)
            z_cl = pts[0][1] if pts else float("nan")
            r_cl = pts[0][0] if pts else float("nan")
            row["z_cl"] = z_cl
            if not self.cl_history or s.t > self.cl_history[-1][0]:
                self.cl_history = [*self.cl_history, (s.t, z_cl)][-CL_SPEED_STATES:]
            row["v_cl"] = contact_line_speed(self.cl_history)
            row["apex"] = obs.axis_crossing(s)
            iso = obs.isoline_points(s)
            window = tuple(w * eps for w in case.isoline_window_over_eps)
            row["phi_iso_deg"] = math.degrees(obs.isoline_angle(iso, (r_cl, z_cl), window))
            row["phi_force_deg"] = math.degrees(
                obs.force_angle(s, (r_cl, z_cl), case.force_window_over_eps * eps))
            row["max_speed_minus_poiseuille"] = obs.max_speed(
                s, lambda x: np.vstack([0.0 * x[0], inflow * (1.0 - (x[0] / self.p.radius) ** 2)]))
        else:
            row["mass_drift"] = row["mass"] - self.mass0
            phase = 1 if case.setup == "drop" else -1
            body = obs.phase_body(s, phase)
            row["phase_size"] = body.size  # ∫(1 ± c)/2: conserved exactly
            row["centre_x"], row["centre_y"] = body.centre
            row["rise_velocity"] = body.velocity[1]
            if case.setup == "bubble":
                # Hysing et al. define centre and rise velocity over the bubble {c < 0}; the
                # diffuse χ also weighs the wake the bubble leaves behind (kept as *_diffuse)
                sharp = obs.phase_body(s, phase, sharp=True)
                row["centre_y_diffuse"], row["rise_velocity_diffuse"] = (row["centre_y"],
                                                                         row["rise_velocity"])
                row["centre_x"], row["centre_y"] = sharp.centre
                row["rise_velocity"] = sharp.velocity[1]
                # half domain (symmetry x[0] = 0): the whole bubble has twice area and perimeter
                area = obs.level_set_area(s, phase)
                row["circularity"] = obs.circularity(2.0 * area, 2.0 * obs.isoline_length(s))
            else:
                pts = obs.contact_points(s)
                row["contact_x"] = pts[-1][0] if pts else float("nan")
                cap = obs.planar_cap(s)  # the benchmark's and the tests' definition
                row["cap_radius"] = cap.radius
                row["cap_angle_deg"] = cap.angle_deg
                row["cap_radius_expected"] = cap.expected_radius
                row["cap_radius_error"] = cap.radius_error
        return {k: (float(v) if not isinstance(v, int) else v) for k, v in row.items()}


# what the "steady" stop rule watches per set-up (time.stop_rule = "steady")
STEADY_KEYS = {"meniscus": ("v_cl", "phi_iso_deg"), "drop": ("contact_x", "cap_angle_deg"),
               "bubble": ("rise_velocity", "circularity")}
LOG_KEYS = ("iterations", "rejected", "max_phase_change", "z_cl", "phi_iso_deg", "rise_velocity",
            "circularity", "cap_angle_deg", "mass_drift")
STEP_METRICS_BEFORE_ANY_STEP = {"rejected": 0, "max_phase_change": 0.0, "wall_time": 0.0}


# |c| − 1 beyond which a step is refused (adaptive or not): healthy steps overshoot by a few
# per cent at most (docs/reliability.md, C7, C8, F10); a c beyond ±1.5 is no phase field, and
# committing it only carries the wild state on (the flat meniscus at θ = 30° on a mesh that
# cannot resolve the cap)
C_WILD = 0.5


class RigidWallFluid:
    """The rigid-wall fluid as a `Stepper` of the shared time loop (`soft_wetting.io.timeloop`).

    The fluid's Δt rule (`StepController`'s thresholds) in the loop's terms: with
    ``time.adaptive`` a solved step whose phase field changed by more than ``dc_reject`` anywhere
    raises a `SolverError`, which the loop retries at Δt/2; an accepted step's difficulty is
    |Δc|/``dc_target`` (or iterations/``max_iterations_target`` when Newton needed more than
    that), so Δt grows while |Δc| ≤ dc_target/2 and shrinks above dc_target.
    """

    def __init__(self, problem: Problem, adaptive: bool, writers=None):
        self.problem = problem
        self.solver = problem.solver
        self.observer = Observer(problem)
        self.rule = StepController(dt=1.0, dt_min=1.0, dt_max=1.0)  # only its thresholds
        self.adaptive = adaptive
        self.writers = writers
        # over the whole run (checkpointed, so a restart reports the same numbers)
        self.totals = {"rejected_steps": 0, "mass_drift_max": 0.0, "c_min": math.inf,
                       "c_max": -math.inf}
        self._dt: float | None = None
        self._failed = 0  # failed trials of the step being tried
        self._step_started = 0.0
        self._observed: dict | None = None  # observables of the accepted state

    def try_step(self, t: float, dt: float) -> StepResult:
        if self._failed == 0:
            self._step_started = time.perf_counter()
        try:
            report = self.solver.solve(dt)
        except SolverError:
            self._failed += 1
            raise
        lo, hi = self.solver.c_bounds()
        if lo < -1.0 - C_WILD or hi > 1.0 + C_WILD:
            self._failed += 1
            raise SolverError(f"fluid: the phase field left [{-1.0 - C_WILD:g}, {1.0 + C_WILD:g}] "
                              f"(c in [{lo:.3g}, {hi:.3g}]): the step is far from a solution")
        dc = max_phase_change(self.solver)
        if self.adaptive and dc > self.rule.dc_reject:
            self._failed += 1
            raise SolverError(f"fluid: the phase field changed by |Δc| = {dc:.3f} > "
                              f"{self.rule.dc_reject} in one step")
        self._dt = dt
        difficulty = dc / self.rule.dc_target
        if report.iterations > self.rule.max_iterations_target:
            difficulty = max(difficulty, report.iterations / self.rule.max_iterations_target)
        return StepResult({"rejected": self._failed, "max_phase_change": dc,
                           "wall_time": time.perf_counter() - self._step_started},
                          difficulty=difficulty)

    def accept(self) -> None:
        self.observer.accepted(self._dt)  # the boundary flux of the solved step
        self.solver.advance()
        self.totals["rejected_steps"] += self._failed
        self._failed = 0
        self._observed = None

    def observables(self) -> dict[str, float]:
        """`Observer.row` of the accepted state, computed once per state (v_cl needs that)."""
        if self._observed is None:
            row = self.observer.row()
            tot = self.totals
            tot["c_min"], tot["c_max"] = min(tot["c_min"], row["c_min"]), max(tot["c_max"],
                                                                            row["c_max"])
            tot["mass_drift_max"] = max(tot["mass_drift_max"], abs(row["mass_drift"]))
            self._observed = row
        return dict(self._observed)

    def save_state(self) -> dict:
        ob = self.observer
        return {"fluid": self.solver.save_state(),
                "observer": ob.state(), "totals": dict(self.totals)}

    def restore_state(self, state: dict) -> None:
        fluid = state["fluid"]
        if fluid["x_old"].shape != self.solver.x_old.x.array.shape:
            raise SolverError(f"fluid: the checkpoint belongs to another mesh "
                              f"({fluid['x_old'].size} local dofs, this run has "
                              f"{self.solver.x_old.x.array.size}): were mesh or geometry keys "
                              "changed?")
        self.solver.restore_state(fluid)
        self.observer.restore(state["observer"])
        self.totals = dict(state["totals"])
        self.totals["rejected_steps"] = int(self.totals["rejected_steps"])
        self._failed = 0
        self._observed = None

    def write_fields(self, t: float) -> None:
        write_fields(self.writers, self.solver, t)

    def close(self) -> None:
        for w in self.writers or ():
            w.close()
        self.writers = None


def run(scene: Scene, rundir, comm: MPI.Comm = MPI.COMM_WORLD, restart: bool = False,
        case: FluidCase | None = None, mesh_and_tags=None) -> dict:
    """Run a rigid-wall fluid scene on the shared time loop; returns (and writes) the summary.

    Checkpoints, restart (`restart`: from ``checkpoint/latest.json``, same number of ranks, the
    metrics rows after it dropped), STOP file, SIGTERM, wall-time limit and the status names are
    the loop's. A step that cannot be saved by halving Δt ends the run with a summary of status
    "failed" (the message names the cause) and the loop's checkpoint, then raises `SolverError`.
    """
    started = time.perf_counter()
    if restart:
        _check_restartable(rundir, comm)
    problem = build_problem(scene, comm, case, mesh_and_tags)
    solver = problem.solver
    stepper = RigidWallFluid(problem, scene.time.adaptive,
                             field_writers(solver, rundir, scene.output.fields_every > 0))
    loop, failure = None, None
    try:
        loop = run_time_loop(stepper, scene, rundir, comm, restart=restart,
                             steady_keys=STEADY_KEYS[problem.case.setup], log_keys=LOG_KEYS,
                             initial_metrics=STEP_METRICS_BEFORE_ANY_STEP)
    except SolverError as exc:
        failure = exc
        LOG.error("fluid run failed: %s", exc)
    finally:
        stepper.close()
    groups = derived_groups(scene)
    summary = {
        "driver": "fluid_only", "status": "failed" if loop is None else loop["status"],
        "message": "" if failure is None else str(failure), "setup": problem.case.setup,
        "steps": solver.step_count, "t_over_tau": solver.t, "t_end_over_tau": solver.t,
        "retries": None if loop is None else loop["retries"],
        "rejected_steps": stepper.totals["rejected_steps"],
        "mass_drift_max": stepper.totals["mass_drift_max"],
        "c_min": stepper.totals["c_min"], "c_max": stepper.totals["c_max"],
        "final": stepper.observables(), "case": asdict(problem.case),
        "coefficients": asdict(problem.coeffs),
        "scales": {"ell_m": groups.ell, "tau_s": groups.tau, "v_ell_m_per_s": groups.v_ell},
        "dofs": solver.W.dofmap.index_map.size_global * solver.W.dofmap.index_map_bs,
        "ranks": comm.size, "wall_time_s": time.perf_counter() - started,
        "loop_wall_time_s": None if loop is None else loop["loop_wall_time_s"],
    }
    if scene.output.figures:
        figures = rundir.draw(_draw_figures, rundir, *_gather_phase(problem))
        if figures:
            summary["figures"] = figures
    if failure is not None:  # the summary of every failed run (status, cause, checkpoint)
        rundir.write_failure(failure, summary)
        raise failure
    rundir.write_summary(summary)
    return summary


def _check_restartable(rundir, comm) -> None:
    """A restart needs the shared loop's checkpoint; name the old driver's npz files if found."""
    problem = None
    if comm.rank == 0 and not (rundir.checkpoint_dir / "latest.json").is_file():
        old = sorted(rundir.checkpoint_dir.glob("fluid_rank*.npz"))
        hint = (f"; {old[0].name} … were written by the fluid driver before it used the shared "
                "time loop and cannot be continued: run afresh") if old else ""
        problem = f"no checkpoint in {rundir.checkpoint_dir} to restart from{hint}"
    problem = comm.bcast(problem, root=0)
    if problem:
        raise SolverError(problem)


def max_phase_change(solver: FluidSolver) -> float:
    idx = solver.maps[0][: solver.V_c.dofmap.index_map.size_local]
    local = np.abs(solver.x.x.array[idx] - solver.x_old.x.array[idx])
    return solver.comm.allreduce(float(local.max()) if local.size else 0.0, op=MPI.MAX)


class _Writers(list):
    pass


def field_writers(solver: FluidSolver, rundir, active: bool):
    """One VTX writer per element family: (c, μ, p) on P1 and u on P2."""
    out = _Writers()
    if not active:
        return out
    from dolfinx.io import VTXWriter

    out.functions = {name: solver.field(name) for name in ("c", "mu", "u", "p")}
    out.append(VTXWriter(solver.comm, str(rundir.fields_dir / "phase.bp"),
                         [out.functions[k] for k in ("c", "mu", "p")], engine="BP4"))
    out.append(VTXWriter(solver.comm, str(rundir.fields_dir / "velocity.bp"),
                         [out.functions["u"]], engine="BP4"))
    return out


def write_fields(writers, solver: FluidSolver, t: float) -> None:
    if not writers:
        return
    for name, fun in writers.functions.items():
        i = ("c", "mu", "u", "p").index(name)
        fun.x.array[:] = solver.x_old.x.array[solver.maps[i]]
    for w in writers:
        w.write(t)


def _gather_phase(problem: Problem) -> tuple:
    """The final phase field's dof points and values, gathered on rank 0 (None elsewhere)."""
    solver = problem.solver
    c = solver.field("c", "old")
    coords = c.function_space.tabulate_dof_coordinates()[:, :2]
    n = c.function_space.dofmap.index_map.size_local
    return (solver.comm.gather(coords[:n], root=0), solver.comm.gather(c.x.array[:n], root=0))


def _draw_figures(rundir, pts, vals) -> None:
    """Time series of the main observables and the final phase field (rank 0 draws)."""
    pts = np.concatenate(pts)
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vals = np.concatenate(vals)
    fig, ax = plt.subplots(figsize=(4, 6))
    tc = ax.tricontourf(pts[:, 0], pts[:, 1], vals, levels=np.linspace(-1.05, 1.05, 22))
    ax.tricontour(pts[:, 0], pts[:, 1], vals, levels=[0.0], colors="w")
    ax.set_aspect("equal")
    ax.set_xlabel("x[0] / ℓ")
    ax.set_ylabel("x[1] / ℓ")
    fig.colorbar(tc, ax=ax, label="c")
    fig.tight_layout()
    fig.savefig(rundir.figures_dir / "fluid_phase_final.png", dpi=120)
    plt.close(fig)
    with open(rundir.path / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    keys = [k for k in ("z_cl", "apex", "phi_iso_deg", "phi_force_deg", "rise_velocity",
                        "centre_y", "circularity", "cap_angle_deg", "mass_drift", "max_speed")
            if k in rows[0]]
    t = np.array([float(r["t"]) for r in rows])
    fig, axes = plt.subplots(len(keys), 1, figsize=(6, 1.6 * len(keys)), sharex=True)
    for ax, k in zip(np.atleast_1d(axes), keys, strict=True):
        ax.plot(t, [float(r[k]) for r in rows])
        ax.set_ylabel(k)
    np.atleast_1d(axes)[-1].set_xlabel("t / τ")
    fig.tight_layout()
    fig.savefig(rundir.figures_dir / "fluid_timeseries.png", dpi=120)
    plt.close(fig)
