"""The rigid-wall fluid run: scene → mesh → monolithic steps → metrics, fields, figures, summary.

`soft-wetting run` calls :func:`run` when the physics plan says fluid only (``solid.model =
"rigid"``). Three set-ups (:class:`FluidCase`): a meniscus driven through a tube by the Poiseuille
inflow (the paper's forcing on a rigid wall), a planar drop relaxing on a wall with angle θ, and a
rising bubble (Navier-Stokes, gravity). Everything inside is in scaled units (ℓ, τ, G0); the
summary reports the scales so that SI values can be recovered.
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
        solver.set_initial(lambda x: np.tanh((z_m - x[1]) / (math.sqrt(2.0) * eps)))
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


class Observer:
    """The per-step observables of a set-up, as one flat dict (the metrics.csv row)."""

    def __init__(self, problem: Problem):
        self.p = problem
        self.mass0 = problem.solver.mass()
        self.size0 = None
        self.last_cl = None
        self.last_t = None
        self.outflow = 0.0  # ∫ boundary flux dt of the accepted steps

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
            if self.last_cl is not None and s.t > self.last_t:
                row["v_cl"] = (z_cl - self.last_cl) / (s.t - self.last_t)
            else:
                row["v_cl"] = float("nan")
            self.last_cl, self.last_t = z_cl, s.t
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
                iso = obs.isoline_points(s)
                xc, yc, rad = obs.fit_circle(np.vstack([iso, iso * [-1.0, 1.0]]))
                row["cap_radius"] = rad
                row["cap_angle_deg"] = math.degrees(math.acos(max(-1.0, min(1.0, -yc / rad))))
                row["cap_radius_expected"] = obs.cap_radius_planar(
                    2.0 * body.size, math.radians(s.coeffs.contact_angle_deg))
        return {k: (float(v) if not isinstance(v, int) else v) for k, v in row.items()}


def run(scene: Scene, rundir, comm: MPI.Comm = MPI.COMM_WORLD, restart: bool = False,
        case: FluidCase | None = None, mesh_and_tags=None) -> dict:
    """Run a rigid-wall fluid scene to its end time; returns (and writes) the summary.

    With `restart` the accepted state of the last checkpoint (same number of ranks) is restored
    and metrics.csv is appended to.
    """
    started = time.perf_counter()
    problem = build_problem(scene, comm, case, mesh_and_tags)
    solver = problem.solver
    t_cfg = scene.time
    ctrl = StepController(dt=t_cfg.dt_over_tau, dt_min=t_cfg.dt_min_over_tau,
                          dt_max=t_cfg.dt_max_over_tau, adaptive=t_cfg.adaptive)
    observer = Observer(problem)
    resumed = restart and read_checkpoint(solver, observer, rundir)
    if resumed:
        ctrl.dt = getattr(observer, "next_dt", float(solver.dt.value))
        LOG.info("fluid: restarted from the checkpoint at t = %.6g", solver.t)
    metrics = rundir.metrics(resume=resumed)
    writers = field_writers(solver, rundir, scene.output.fields_every > 0)
    if not resumed:
        metrics.append({**observer.row(), "wall_time": 0.0, "rejected": 0})
        write_fields(writers, solver, 0.0)
    end = t_cfg.end_time_over_tau
    status, message, rejected_total, steps = "completed", "", 0, 0
    bounds = [1.0, -1.0]
    max_drift = 0.0
    try:
        while solver.t < end - 1e-12 * end:
            if rundir.stop_requested():
                status = "stopped"
                break
            if time.perf_counter() - started > t_cfg.wall_time_limit:
                status = "wall_time_limit"
                break
            dt = min(ctrl.dt, end - solver.t)
            rejected = 0
            t0 = time.perf_counter()
            while True:
                try:
                    report = solver.solve(dt)
                    dc = max_phase_change(solver)
                    if ctrl.accept(dc):
                        break
                    reason = f"|Δc| = {dc:.3f} > {ctrl.dc_reject}"
                except SolverError as exc:
                    reason = str(exc)
                    if not t_cfg.adaptive:
                        raise
                rejected += 1
                try:
                    dt = ctrl.reject()
                except ValueError as exc:
                    raise SolverError(f"fluid: step rejected ({reason}); {exc}") from None
                LOG.info("fluid: step rejected (%s), retry with dt = %.3e", reason, dt)
            observer.accepted(dt)
            solver.advance()
            steps += 1
            rejected_total += rejected
            ctrl.next_dt(dc, report.iterations)
            row = {**observer.row(), "wall_time": time.perf_counter() - t0, "rejected": rejected}
            metrics.append(row)
            bounds = [min(bounds[0], row["c_min"]), max(bounds[1], row["c_max"])]
            max_drift = max(max_drift, abs(row["mass_drift"]))
            LOG.info("fluid step %d: t = %.4g, dt = %.3g, it %d, %s", steps, solver.t, dt,
                     report.iterations, _short(row))
            if scene.output.fields_every and steps % scene.output.fields_every == 0:
                write_fields(writers, solver, solver.t)
            if scene.output.checkpoint_every and steps % scene.output.checkpoint_every == 0:
                write_checkpoint(solver, rundir, observer, ctrl.dt)
    except SolverError as exc:
        status, message = "failed", str(exc)
        write_checkpoint(solver, rundir, observer, ctrl.dt)
        LOG.error("fluid run failed: %s (checkpoint written)", exc)
    finally:
        for w in writers:
            w.close()
        metrics.close()
    final = observer.row()
    groups = derived_groups(scene)
    summary = {
        "status": status, "message": message, "setup": problem.case.setup,
        "steps": steps, "rejected_steps": rejected_total, "t_end_over_tau": solver.t,
        "mass_drift_max": max_drift, "c_min": bounds[0], "c_max": bounds[1],
        "final": final, "case": asdict(problem.case),
        "coefficients": asdict(problem.coeffs),
        "scales": {"ell_m": groups.ell, "tau_s": groups.tau, "v_ell_m_per_s": groups.v_ell},
        "dofs": solver.W.dofmap.index_map.size_global * solver.W.dofmap.index_map_bs,
        "ranks": comm.size, "wall_time_s": time.perf_counter() - started,
    }
    if status in ("stopped", "wall_time_limit"):
        write_checkpoint(solver, rundir, observer, ctrl.dt)
    if scene.output.figures:
        _figures(rundir, problem)
    rundir.write_summary(summary)
    if status == "failed":
        raise SolverError(message)
    return summary


def max_phase_change(solver: FluidSolver) -> float:
    idx = solver.maps[0][: solver.V_c.dofmap.index_map.size_local]
    local = np.abs(solver.x.x.array[idx] - solver.x_old.x.array[idx])
    return solver.comm.allreduce(float(local.max()) if local.size else 0.0, op=MPI.MAX)


def _short(row: dict) -> str:
    keys = ("z_cl", "phi_iso_deg", "rise_velocity", "circularity", "cap_angle_deg", "mass_drift")
    return ", ".join(f"{k} = {row[k]:.5g}" for k in keys if k in row)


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


def write_checkpoint(solver: FluidSolver, rundir, observer: Observer | None = None,
                     next_dt: float | None = None) -> None:
    """The accepted state per rank (npz; a restart needs the same number of ranks)."""
    state = solver.save_state()
    if observer is not None:
        state.update(observer_mass0=observer.mass0, observer_outflow=observer.outflow)
    if next_dt is not None:
        state["next_dt"] = next_dt
    path = rundir.checkpoint_dir / f"fluid_rank{solver.comm.rank}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, ranks=solver.comm.size, **{k: np.asarray(v) for k, v in state.items()})


def read_checkpoint(solver: FluidSolver, observer: Observer, rundir) -> bool:
    """Restore the state written by `write_checkpoint`; False (on all ranks) if there is none."""
    path = rundir.checkpoint_dir / f"fluid_rank{solver.comm.rank}.npz"
    found = solver.comm.allreduce(int(path.is_file()), op=MPI.MIN) == 1
    if not found:
        return False
    data = dict(np.load(path))
    if int(data.pop("ranks")) != solver.comm.size:
        raise SolverError(f"fluid: the checkpoint in {rundir.checkpoint_dir} was written on a "
                          f"different number of ranks; restart with that number")
    observer.mass0 = float(data.pop("observer_mass0", observer.mass0))
    observer.outflow = float(data.pop("observer_outflow", 0.0))
    if "next_dt" in data:
        observer.next_dt = float(data.pop("next_dt"))
    state = {k: (v.item() if v.ndim == 0 else v) for k, v in data.items()}
    state["step"] = int(state["step"])
    if state["x_old"].shape != solver.x_old.x.array.shape:
        raise SolverError(f"fluid: the checkpoint in {rundir.checkpoint_dir} belongs to another "
                          f"mesh ({state['x_old'].size} local dofs, this run has "
                          f"{solver.x_old.x.array.size}): were mesh or geometry keys changed?")
    solver.restore_state(state)
    return True


def _figures(rundir, problem: Problem) -> None:
    """Time series of the main observables and the final phase field (rank 0 draws)."""
    solver = problem.solver
    c = solver.field("c", "old")
    coords = c.function_space.tabulate_dof_coordinates()[:, :2]
    n = c.function_space.dofmap.index_map.size_local
    pts = solver.comm.gather(coords[:n], root=0)
    vals = solver.comm.gather(c.x.array[:n], root=0)
    if solver.comm.rank != 0:
        return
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
